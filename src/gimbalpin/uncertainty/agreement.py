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

__all__ = ["Agreement", "compare"]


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


def compare(first: Propagated, samples: Samples, dims: int | None = None,
            level: float = 0.95) -> Agreement:
    """First order ``first`` against ``samples`` (module docstring).

    ``dims``: the components of the coverage test (2: a ground point's east and north; None:
    all). The coverage uses the chi-square quantile of ``dims`` degrees of freedom (2: the
    closed form; 1 and 3 by the regularized gamma function's closed forms).
    """
    n = len(samples.values)
    kept = samples.kept
    m = first.covariance.shape[0] if dims is None else dims
    cov = samples.covariance
    rel = relative_frobenius(cov, first.covariance)
    C = first.covariance[:m, :m]
    d = kept[:, :m] - first.value[:m]
    m2 = np.einsum("ni,ij,nj->n", d, np.linalg.pinv(C), d)
    coverage = float(np.mean(m2 <= _chi2(m, level))) if len(kept) else 0.0
    noise = 3.0 * math.sqrt(2.0 / max(len(kept), 1))
    tol = 0.05 + noise
    cov_ok = abs(coverage - level) <= 0.01 + 3.0 * math.sqrt(level * (1 - level) / max(len(kept),
                                                                                         1))
    lost = samples.lost
    agrees = rel <= tol and cov_ok and lost == 0
    if agrees:
        msg = (f"first order agrees with {n} samples: covariance within {100 * rel:.2g} %, "
               f"{100 * coverage:.1f} % inside the {100 * level:g} % ellipse")
    else:
        why = []
        if lost:
            why.append(f"{lost} of {n} samples lost their value (behind the camera, beyond "
                       "the lens or missing the ground)")
        if rel > tol:
            why.append(f"the covariances differ by {100 * rel:.3g} % (tolerance "
                       f"{100 * tol:.3g} %)")
        if not cov_ok:
            why.append(f"{100 * coverage:.1f} % of samples fall inside the "
                       f"{100 * level:g} % ellipse")
        msg = ("first order has broken down here (a grazing ray, the lens's edge, large "
               "errors): " + "; ".join(why) + "; use the Monte Carlo covariance")
    return Agreement(n, lost, rel, coverage, level, tol, agrees, msg, cov,
                     samples.mean if len(kept) else np.full(first.value.shape, np.nan))


def _chi2(m: int, p: float) -> float:
    """The chi-square quantile of m = 1, 2, 3 degrees of freedom (bisection on the CDF)."""
    if m == 2:
        return chi2_2(p)

    def cdf(x: float) -> float:
        if m == 1:
            return math.erf(math.sqrt(x / 2.0))
        return math.erf(math.sqrt(x / 2.0)) - math.sqrt(2.0 * x / math.pi) * math.exp(-x / 2.0)

    if m not in (1, 3):
        raise InvalidInputError("dims", "1, 2 or 3 components", repr(m))
    lo, hi = 0.0, 100.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cdf(mid) < p else (lo, mid)
    return 0.5 * (lo + hi)
