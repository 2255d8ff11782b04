"""Error ellipses of a horizontal (east, north) covariance: semi-axes, orientation, polygons.

For a 2x2 covariance C (east, north) [m^2] with eigenvalues l1 >= l2, the 1-sigma ellipse has
semi-axes sqrt(l1), sqrt(l2) [m] along the eigenvectors; the ellipse holding probability p of
a Gaussian scales them by sqrt(chi2_2(p)) = sqrt(-2 ln(1 - p)) (the chi-square quantile of 2
degrees of freedom in closed form): 2.4477 for 95 %. The orientation is the major axis's
azimuth, clockwise from north, in [0, 180) deg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["GroundEllipse", "chi2_2", "ellipse_of"]

#: The probability of the ellipse the outputs give beside the 1-sigma one.
LEVEL = 0.95


def chi2_2(p: float) -> float:
    """The chi-square quantile of 2 degrees of freedom: -2 ln(1 - p)."""
    return -2.0 * math.log1p(-p)


@dataclass(frozen=True)
class GroundEllipse:
    """A horizontal error ellipse about a point of W.

    Attributes:
        center: (2,) east, north [m] in W.
        covariance: (2, 2) its covariance [m^2] (east, north).
        semi_major, semi_minor: the 1-sigma semi-axes [m].
        azimuth_deg: the major axis's azimuth, clockwise from north (W's y), [0, 180) deg.
    """

    center: np.ndarray
    covariance: np.ndarray
    semi_major: float
    semi_minor: float
    azimuth_deg: float

    def scale(self, p: float = LEVEL) -> float:
        """The factor from the 1-sigma semi-axes to the ellipse of probability ``p``."""
        return math.sqrt(chi2_2(p))

    def polygon(self, p: float | None = None, n: int = 64) -> np.ndarray:
        """(n + 1, 2) east, north [m] of the ellipse (1 sigma, or probability ``p``).

        Closed and counter-clockwise (as GeoJSON wants its outer rings).
        """
        s = 1.0 if p is None else self.scale(p)
        t = np.linspace(0.0, 2.0 * math.pi, n + 1)
        t[-1] = 0.0
        az = math.radians(self.azimuth_deg)
        major = np.array([math.sin(az), math.cos(az)])  # east, north
        minor = np.array([-major[1], major[0]])  # 90 deg counter-clockwise of it
        return (self.center + s * (np.outer(np.cos(t) * self.semi_major, major)
                                   + np.outer(np.sin(t) * self.semi_minor, minor)))

    def contains(self, en: Any, p: float = LEVEL) -> np.ndarray:
        """Whether points (N, 2) (east, north) are inside the ellipse of probability ``p``."""
        d = np.atleast_2d(np.asarray(en, dtype=float)) - self.center
        m2 = np.einsum("ni,ij,nj->n", d, np.linalg.pinv(self.covariance), d)
        return m2 <= chi2_2(p)

    def to_dict(self) -> dict[str, Any]:
        """The semi-axes [m] (1 sigma and 95 %) and the azimuth [deg], for JSON."""
        s = self.scale()
        return {"semi_major_m": self.semi_major, "semi_minor_m": self.semi_minor,
                "azimuth_deg": self.azimuth_deg, "level": LEVEL,
                "semi_major_m_95": s * self.semi_major, "semi_minor_m_95": s * self.semi_minor}


def ellipse_of(center_en: Any, covariance_en: Any) -> GroundEllipse:
    """The :class:`GroundEllipse` of a (2, 2) east-north covariance [m^2] about a point."""
    C = np.asarray(covariance_en, dtype=float)
    C = 0.5 * (C + C.T)
    w, V = np.linalg.eigh(C)
    w = np.maximum(w, 0.0)
    e, n = V[:, 1]
    az = math.degrees(math.atan2(e, n)) % 180.0
    return GroundEllipse(np.asarray(center_en, dtype=float)[:2].copy(), C, math.sqrt(w[1]),
                         math.sqrt(w[0]), 0.0 if az >= 180.0 else az)
