"""First order against a Monte Carlo: where they agree, and where first order breaks down.

:func:`compare` puts the sample covariance beside the first-order one: their relative Frobenius
difference and the fraction of samples inside the first-order 95 % ellipse (95 % for a
Gaussian). Where they disagree beyond the sampling noise, or samples lost their value, first
order has broken down there (a grazing ray, a point near the image's edge of validity, a large
attitude error), and the comparison says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from .ellipse import chi2_2
from .propagate import Propagated, relative_frobenius
from .sampling import Samples

__all__ = ["MIN_SAMPLES", "Agreement", "chi2_quantile", "compare"]


@dataclass(frozen=True)
class Agreement:
    """First order against a Monte Carlo.

    Attributes:
        samples: the samples run; lost: those without a value.
        relative_difference: |Sigma_MC - Sigma_1|_F / |Sigma_1|_F.
        coverage: fraction of samples inside the first-order ellipse (ellipsoid) of
            probability ``level`` (of the first ``dims`` components).
        level: that probability (0.95).
        tolerance: the largest relative difference taken as agreement (5 % plus three times
            the sampling noise of a covariance, 3 sqrt(2 / n)).
        agrees: within the tolerance, coverage within 1 % (plus the sampling noise) of the
            level, and no sample lost.
        message: a sentence for the user.
    """

    samples: int
    lost: int
    relative_difference: float
    coverage: float
    level: float
    tolerance: float
    agrees: bool
    message: str
    covariance: np.ndarray
    mean: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """The comparison, for JSON."""
        return {"samples": self.samples, "lost": self.lost,
                "relative_difference": self.relative_difference, "coverage": self.coverage,
                "level": self.level, "tolerance": self.tolerance, "agrees": self.agrees,
                "message": self.message, "covariance": self.covariance.tolist(),
                "mean": self.mean.tolist()}


#: The fewest samples a comparison judges from.
MIN_SAMPLES = 100


def compare(first: Propagated, samples: Samples, dims: int | None = None,
            level: float = 0.95) -> Agreement:
    """First order ``first`` against ``samples`` (module docstring).

    ``dims``: the components of the coverage test (the first ``dims``; 2: a ground point's
    east and north; None: all). The coverage counts the samples inside the first-order
    ellipsoid of probability ``level`` in the span of its covariance: the chi-square quantile
    of as many degrees of freedom as the covariance's rank (a component first order gives no
    error, such as a 3-axis head's commanded roll, is left out of the count; a sample off that
    span shows in the covariances' difference). Fewer than :data:`MIN_SAMPLES` kept samples
    judge nothing (``agrees`` False, and the message says why).
    """
    n = len(samples.values)
    kept = samples.kept
    m = first.covariance.shape[0] if dims is None else dims
    cov = samples.covariance if len(kept) > 1 else np.zeros_like(first.covariance)
    rel = relative_frobenius(cov, first.covariance)
    w, V = np.linalg.eigh(first.covariance[:m, :m])
    span = w > 1e-12 * max(float(w.max()), 0.0) if w.size and w.max() > 0 else w > np.inf
    rank = int(np.sum(span))
    if rank and len(kept):
        z = (kept[:, :m] - first.value[:m]) @ V[:, span]
        m2 = np.sum(z * z / w[span], axis=1)
        coverage = float(np.mean(m2 <= chi2_quantile(rank, level)))
    else:
        coverage = level if len(kept) else 0.0
    k = max(len(kept), 1)
    tol = 0.05 + 3.0 * math.sqrt(2.0 / k)
    cov_ok = abs(coverage - level) <= 0.01 + 3.0 * math.sqrt(level * (1 - level) / k)
    lost = samples.lost
    enough = len(kept) >= MIN_SAMPLES
    agrees = enough and rel <= tol and cov_ok and lost == 0
    if agrees:
        msg = (f"first order agrees with {n} samples: covariance within {100 * rel:.2g} %, "
               f"{100 * coverage:.1f} % inside the {100 * level:g} % ellipse")
    elif not enough:
        msg = (f"too few samples to judge first order ({len(kept)} kept of {n}): take "
               f"{MIN_SAMPLES} or more")
    else:
        why = []
        if lost:
            why.append(f"{lost} of {n} samples lost their value (no pixel, no ground point or "
                       "no aim there)")
        if rel > tol:
            why.append(f"the covariances differ by {100 * rel:.3g} % (tolerance "
                       f"{100 * tol:.3g} %)")
        if not cov_ok:
            why.append(f"{100 * coverage:.1f} % of samples fall inside the "
                       f"{100 * level:g} % ellipse")
        msg = ("first order has broken down here (the errors too large for the function's "
               "curvature: a grazing ray, a singularity or the lens's edge near): "
               + "; ".join(why) + "; use the Monte Carlo covariance")
    return Agreement(n, lost, rel, coverage, level, tol, agrees, msg, cov,
                     samples.mean if len(kept) else np.full(first.value.shape, np.nan))


def chi2_quantile(dof: int, p: float) -> float:
    """The chi-square quantile of ``dof`` >= 1 degrees of freedom (bisection on its CDF).

    2 degrees: the closed form -2 ln(1 - p); others: the regularized lower incomplete gamma
    function P(dof / 2, x / 2) by its series.
    """
    if dof == 2:
        return chi2_2(p)
    if dof < 1:
        raise InvalidInputError("dims", "at least one component", repr(dof))
    a = 0.5 * dof

    def cdf(x: float) -> float:
        h = 0.5 * x
        if h <= 0.0:
            return 0.0
        term = total = 1.0 / a
        for j in range(1, 500):
            term *= h / (a + j)
            total += term
            if term < 1e-17 * total:
                break
        return math.exp(a * math.log(h) - h - math.lgamma(a)) * total

    lo, hi = 0.0, 10.0 * dof + 100.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cdf(mid) < p else (lo, mid)
    return 0.5 * (lo + hi)
