"""The comparison's bookkeeping: the worst difference per quantity and pair, and the report."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["TOL_FD", "TOL_REMARK1", "TOL_ROUTES", "CheckReport", "ComparisonRow"]

#: route vs route, scaled by max(1, |x|).
TOL_ROUTES = 1e-12
#: route vs finite differences.
TOL_FD = 1e-7
#: Remark 1's skew-symmetry residual of the closed form's bracket matrix.
TOL_REMARK1 = 1e-12


@dataclass
class ComparisonRow:
    """The worst difference of one quantity between two routes over all scenarios."""

    quantity: str
    a: str
    b: str
    tolerance: float
    worst_abs: float = 0.0
    worst_rel: float = 0.0
    worst_scaled: float = 0.0
    worst_index: int = -1

    @property
    def passed(self) -> bool:
        """True when every scenario's difference is within tolerance."""
        return self.worst_scaled <= self.tolerance

    def update(self, index: int, a: np.ndarray, b: np.ndarray) -> None:
        """Fold one scenario's values into the row (b is the reference)."""
        diff = float(np.max(np.abs(np.asarray(a) - np.asarray(b))))
        mag = float(np.max(np.abs(b)))
        rel = diff / mag if mag > 0 else (0.0 if diff == 0 else math.inf)
        scaled = diff / max(1.0, mag)
        self.worst_abs = max(self.worst_abs, diff)
        self.worst_rel = max(self.worst_rel, rel)
        if scaled > self.worst_scaled or self.worst_index < 0:
            self.worst_scaled = max(self.worst_scaled, scaled)
            self.worst_index = index

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "quantity": self.quantity, "a": self.a, "b": self.b, "tolerance": self.tolerance,
            "worst_abs": self.worst_abs, "worst_rel": self.worst_rel,
            "worst_scaled": self.worst_scaled, "worst_index": self.worst_index,
            "passed": self.passed,
        }


@dataclass
class CheckReport:
    """The result of :func:`run_check`."""

    samples: int
    seed: int
    routes: list[str]
    skipped_routes: dict[str, str]
    rows: list[ComparisonRow] = field(default_factory=list)
    remark1_worst: float | None = None
    mode: str = "follow"

    @property
    def passed(self) -> bool:
        """True when every comparison and the Remark-1 residual are within tolerance."""
        ok = all(r.passed for r in self.rows)
        if self.remark1_worst is not None:
            ok = ok and self.remark1_worst <= TOL_REMARK1
        return ok

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "mode": self.mode, "samples": self.samples, "seed": self.seed, "routes": self.routes,
            "skipped_routes": self.skipped_routes,
            "comparisons": [r.to_dict() for r in self.rows],
            "remark1_residual": {"worst": self.remark1_worst, "tolerance": TOL_REMARK1,
                                 "passed": self.remark1_worst is None
                                 or self.remark1_worst <= TOL_REMARK1},
            "passed": self.passed,
        }

    def format_table(self) -> str:
        """A table for a terminal."""
        head = f"{'quantity':<10} {'comparison':<38} {'worst abs':>10} {'worst rel':>10} " \
               f"{'tolerance':>9}  ok"
        lines = [head, "-" * len(head)]
        for r in self.rows:
            lines.append(
                f"{r.quantity:<10} {r.a + ' vs ' + r.b:<38} {r.worst_abs:>10.2e} "
                f"{r.worst_rel:>10.2e} {r.tolerance:>9.0e}  {'ok' if r.passed else 'FAIL'}"
            )
        if self.remark1_worst is not None:
            ok = self.remark1_worst <= TOL_REMARK1
            lines.append(
                f"{'Remark 1':<10} {'closed_form bracket: max|A + A^T|':<38} "
                f"{self.remark1_worst:>10.2e} {'':>10} {TOL_REMARK1:>9.0e}  "
                f"{'ok' if ok else 'FAIL'}"
            )
        for name, why in self.skipped_routes.items():
            lines.append(f"route {name!r} skipped: {why}")
        lines.append(
            "tolerance: |a - b|_inf <= tol * max(1, |b|_inf); 'worst rel' = |a - b| / |b|"
        )
        return "\n".join(lines)
