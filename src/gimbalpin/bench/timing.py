"""Timing and agreement helpers of the benchmark suite (no case lives here)."""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from ..errors import BenchError

__all__ = ["BenchError", "check_equal", "machine", "pair", "ratio_row", "time_per_call"]


def machine() -> dict[str, Any]:
    """What this machine is (for the report)."""
    info: dict[str, Any] = {
        "python": platform.python_version(), "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
        "numpy": np.__version__, "pinocchio": pin.__version__,
    }
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:  # pragma: no cover - not Linux
        pass
    return info


def time_per_call(fn: Callable[[], Any], inner: int) -> float:
    """Mean seconds per call of ``fn`` over ``inner`` calls."""
    t0 = time.perf_counter()
    for _ in range(inner):
        fn()
    return (time.perf_counter() - t0) / inner


def pair(candidate: Callable[[], Any], baseline: Callable[[], Any], inner: int,
          repeats: int) -> tuple[float, float]:
    """Median seconds per call of candidate and baseline, timed alternately."""
    candidate()
    baseline()
    c, b = [], []
    for _ in range(repeats):
        c.append(time_per_call(candidate, inner))
        b.append(time_per_call(baseline, inner))
    return statistics.median(c), statistics.median(b)


def ratio_row(case: str, key: str, what: str, candidate_s: float, baseline_s: float,
              target: float | None = None, **extra: Any) -> dict[str, Any]:
    """One row of the report: a candidate's time against its baseline's, in one run.

    Args:
        case: the case letter.
        key: the row's stable name (``--compare`` matches on it).
        what: the words of the report.
        candidate_s: seconds per call of the candidate.
        baseline_s: seconds per call of its baseline.
        target: the ratio the candidate must stay at or under, or None (not a target row).
        extra: more columns (``n``, ``accelerator``, ``blas``, ...).
    """
    row = {"case": case, "key": key, "what": what, **extra, "candidate_us": candidate_s * 1e6,
           "baseline_us": baseline_s * 1e6, "ratio": candidate_s / baseline_s}
    if target is not None:
        row["target"] = target
    return row


def check_equal(name: str, a: np.ndarray, b: np.ndarray, tol: float = 1e-12) -> None:
    """Raise BenchError unless |a - b|_inf <= tol * max(1, |b|_inf)."""
    scale = max(1.0, float(np.max(np.abs(b))))
    diff = float(np.max(np.abs(np.asarray(a) - np.asarray(b))))
    if not diff <= tol * scale:
        raise BenchError(f"{name}: the benchmarked path disagrees with the reference by {diff:.3g}")

