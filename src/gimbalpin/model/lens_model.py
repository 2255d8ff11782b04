"""A camera's lens model as data: its name, camera matrix, coefficients and image, validated.

The data part of a lens (:class:`LensModel`), on the model floor so that the rig's description
and the calibration files (:mod:`gimbalpin.model.calibration`) can hold one; the projection
maths (pixels, Jacobians, undistortion) is :mod:`gimbalpin.motion.lens`, whose docstring gives
the models' formulas (OpenCV's ``projectPoints`` and ``fisheye::projectPoints``) and which
re-exports :class:`LensModel` and :data:`MODELS`. What lives here beside the fields is what
says where a model is valid: its valid radius (:attr:`LensModel.rmax`), the first radius where
the radial map stops rising (:func:`pinhole_max_radius`, :func:`fisheye_max_angle`).

Pixels are (u, v) [px] from the top-left corner, u to the right, v down; the camera matrix is
K = [[fx, skew, cx], [0, fy, cy], [0, 0, 1]] for every model (u = fx x_d + skew y_d + cx).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.polynomial import Polynomial

from ..checks.costs import MAX_IMAGE_SIDE
from ..errors import InvalidInputError
from .camera import Intrinsics

__all__ = ["COEFFICIENT_NAMES", "MODELS", "LensModel", "fisheye_max_angle",
           "pinhole_max_radius"]

#: The model names and the numbers of coefficients each takes.
MODELS: dict[str, tuple[int, ...]] = {
    "pinhole": (0,), "plumb_bob": (4, 5), "rational": (8,), "equidistant": (4,),
}
_PINHOLE_FAMILY = ("pinhole", "plumb_bob", "rational")


def _short(x: Any) -> str:
    text = repr(x)
    return text if len(text) < 60 else text[:60] + "..."


def _real(x: Any, field: str, expected: str) -> float:
    try:
        ok = (not isinstance(x, bool | np.bool_) and isinstance(x, numbers.Real)
              and math.isfinite(float(x)))
    except OverflowError:
        ok = False
    if not ok:
        raise InvalidInputError(field, expected, _short(x))
    return float(x)


@dataclass(frozen=True, kw_only=True)
class LensModel:
    """A camera's lens model (formulas: :mod:`gimbalpin.motion.lens`), validated when made.

    Attributes:
        name: one of :data:`MODELS` (``pinhole``, ``plumb_bob``, ``rational``,
            ``equidistant``).
        fx, fy: focal lengths [px] (> 0); cx, cy: principal point [px].
        skew: K[0, 1] [px] (0 by default): u = fx x_d + skew y_d + cx for every model.
        coefficients: the distortion coefficients in OpenCV's order (tuple of floats):
            () for pinhole; (k1, k2, p1, p2, k3) for plumb_bob (4 given: k3 = 0);
            (k1, k2, p1, p2, k3, k4, k5, k6) for rational; (k1, k2, k3, k4) for equidistant.
        width, height: the image [px] (positive ints, at most MAX_IMAGE_SIDE).

    Raises:
        InvalidInputError: naming the field (``camera.model``, ``camera.coefficients``,
            ``camera.fx``, ...) and what it must be.
    """

    name: str
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    coefficients: tuple[float, ...] = ()
    skew: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or self.name not in MODELS:
            raise InvalidInputError("camera.model", "one of " + ", ".join(MODELS) + " (Kalibr's "
                                    "radtan is plumb_bob; OpenCV's fisheye, Kalibr's "
                                    "equidistant)", _short(self.name))
        for field in ("fx", "fy", "cx", "cy", "skew"):
            object.__setattr__(self, field, _real(getattr(self, field), f"camera.{field}",
                                                  "a finite number [px]"))
        for field in ("fx", "fy"):
            if not getattr(self, field) > 0:
                raise InvalidInputError(f"camera.{field}", "a positive focal length [px]",
                                        repr(getattr(self, field)))
        for field in ("width", "height"):
            x = getattr(self, field)
            if (isinstance(x, bool | np.bool_) or not isinstance(x, numbers.Integral) or x <= 0
                    or x > MAX_IMAGE_SIDE):
                raise InvalidInputError(f"camera.{field}", "a positive whole number of pixels, "
                                        f"at most {MAX_IMAGE_SIDE}", _short(x))
            object.__setattr__(self, field, int(x))
        counts = MODELS[self.name]
        c = () if self.coefficients is None else self.coefficients
        try:
            c = None if isinstance(c, str | bytes) else tuple(c)
        except TypeError:
            c = None
        if c is None:
            raise InvalidInputError("camera.coefficients", f"a list of {_counts(counts)} "
                                    f"numbers for the {self.name} model",
                                    _short(self.coefficients))
        if len(c) not in counts:
            raise InvalidInputError("camera.coefficients", f"{_counts(counts)} numbers for the "
                                    f"{self.name} model ({_ORDER[self.name]})",
                                    f"{len(c)}: {_short(c)}")
        c = tuple(_real(v, f"camera.coefficients[{i}]", "a finite number")
                  for i, v in enumerate(c))
        if self.name == "plumb_bob" and len(c) == 4:
            c = c + (0.0,)
        object.__setattr__(self, "coefficients", c)

    @classmethod
    def from_intrinsics(cls, intrinsics: Intrinsics) -> LensModel:
        """The ``pinhole`` model of gimbalpin's :class:`~gimbalpin.model.camera.Intrinsics`."""
        k = intrinsics
        return cls(name="pinhole", fx=k.fx, fy=k.fy, cx=k.cx, cy=k.cy, width=k.width,
                   height=k.height)

    @property
    def K(self) -> np.ndarray:
        """The 3x3 camera matrix [[fx, skew, cx], [0, fy, cy], [0, 0, 1]] [px]."""
        return np.array([[self.fx, self.skew, self.cx], [0.0, self.fy, self.cy],
                         [0.0, 0.0, 1.0]])

    @property
    def alpha(self) -> float:
        """OpenCV fisheye's skew coefficient, skew / fx (u = fx (x' + alpha y') + cx)."""
        return self.skew / self.fx

    @property
    def fisheye(self) -> bool:
        """True for the ``equidistant`` model (its validity is an angle: :attr:`rmax`)."""
        return self.name == "equidistant"

    @cached_property
    def _k8(self) -> tuple[float, ...]:
        """(k1, k2, p1, p2, k3, k4, k5, k6) of the pinhole family (zeros where unused)."""
        return (tuple(self.coefficients) + (0.0,) * 8)[:8]

    @cached_property
    def _radii(self) -> tuple[float, float]:
        if self.fisheye:
            t = fisheye_max_angle(self.coefficients)
            k1, k2, k3, k4 = self.coefficients  # theta_d(theta_max), the fisheye's formula
            return t, t * float(Polynomial([1.0, k1, k2, k3, k4])(t * t))
        if self.name == "pinhole":
            return math.inf, math.inf
        return pinhole_max_radius(self._k8)

    @property
    def rmax(self) -> float:
        """The valid radius, where the model's radial map stops rising (computed once).

        Pinhole family: the undistorted normalized radius sqrt(x'^2 + y'^2) (tan of the angle
        off the axis) where d(r R(r^2))/dr first reaches 0 or the rational denominator its
        pole; inf for ``pinhole`` and where neither happens. ``equidistant``: the angle
        theta_max [rad] from the optical axis, pi or the first angle where
        d(theta_d)/d(theta) = 1 + 3 k1 theta^2 + 5 k2 theta^4 + 7 k3 theta^6 + 9 k4 theta^8
        reaches 0.
        """
        return self._radii[0]

    @property
    def rdmax(self) -> float:
        """The distorted normalized radius the radial map reaches at :attr:`rmax`.

        Inf at a pole; theta_d(theta_max) for the fisheye: the edge of the pixels that
        undistort (exactly so without tangential terms).
        """
        return self._radii[1]

    @property
    def max_angle(self) -> float:
        """The largest angle off the optical axis the model images [rad] (atan(rmax), or rmax)."""
        return self.rmax if self.fisheye else math.atan(self.rmax)


_ORDER = {"pinhole": "none", "plumb_bob": "k1, k2, p1, p2[, k3]",
          "rational": "k1, k2, p1, p2, k3, k4, k5, k6", "equidistant": "k1, k2, k3, k4"}


def _counts(counts: tuple[int, ...]) -> str:
    return " or ".join(str(n) for n in counts)


#: The names of each model's coefficients, in OpenCV's order (plumb_bob's k3 is 0 when 4 given).
COEFFICIENT_NAMES: dict[str, tuple[str, ...]] = {
    "pinhole": (), "plumb_bob": ("k1", "k2", "p1", "p2", "k3"),
    "rational": ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"),
    "equidistant": ("k1", "k2", "k3", "k4"),
}


# ------------------------------------------------------------------------- the valid radius

def _smallest_positive_root(p: Polynomial) -> float:
    """The smallest s > 0 where the polynomial p (p(0) > 0) changes sign, or inf."""
    p = p.trim()
    if p.degree() < 1:
        return math.inf
    best = math.inf
    for z in p.roots():
        s = float(z.real)
        if s <= 0 or abs(z.imag) > 1e-7 * max(1.0, abs(s)):
            continue
        for _ in range(8):  # polish the eigenvalue estimate on the polynomial itself
            d = float(p.deriv()(s))
            if d == 0:
                break
            s -= float(p(s)) / d
        lo, hi = s * (1 - 1e-9), s * (1 + 1e-9)
        if s > 0 and p(lo) > 0 >= p(hi):  # a real crossing, not a touch
            best = min(best, s)
    return best


def pinhole_max_radius(k: tuple[float, ...]) -> tuple[float, float]:
    """The valid radius of the pinhole family's radial map, and its image: (rmax, rdmax).

    rmax: the undistorted radius r = |(x, y)| where the radial map r -> r R(r^2) stops rising;
    rdmax: the distorted radius rmax R(rmax^2) it reaches there.

    rmax is the first r > 0 where d(r R)/dr = R + 2 r^2 R' reaches 0 (times D^2: the
    polynomial N D + 2 s (N' D - N D') in s = r^2), or where the denominator D(r^2) reaches 0
    (the rational model's pole, where rdmax is inf), whichever is first; inf when neither
    happens. k: the 8 coefficients (k1, k2, p1, p2, k3, k4, k5, k6).
    """
    k1, k2, _, _, k3, k4, k5, k6 = k
    N = Polynomial([1.0, k1, k2, k3])
    D = Polynomial([1.0, k4, k5, k6])
    s = Polynomial([0.0, 1.0])
    fold = _smallest_positive_root(N * D + 2.0 * s * (N.deriv() * D - N * D.deriv()))
    pole = _smallest_positive_root(D)
    if pole <= fold:
        return math.sqrt(pole), math.inf
    if math.isinf(fold):
        return math.inf, math.inf
    return math.sqrt(fold), math.sqrt(fold) * float(N(fold) / D(fold))


def fisheye_max_angle(k: tuple[float, ...]) -> float:
    """theta_max: pi, or the first angle below pi where d(theta_d)/d(theta) reaches 0 [rad]."""
    k1, k2, k3, k4 = k
    s = _smallest_positive_root(Polynomial([1.0, 3 * k1, 5 * k2, 7 * k3, 9 * k4]))
    return min(math.pi, math.sqrt(s))
