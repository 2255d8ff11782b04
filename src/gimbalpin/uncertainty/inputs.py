"""The inputs' errors: a covariance per input, in stated frames and units (README "How sure").

Every input a result depends on is a *block* of numbers (:data:`BLOCKS`, in this order), each
with its frame and unit:

=================  ===  ======================================================  ========
block              n    meaning (the state file's field), frame                 SI unit
=================  ===  ======================================================  ========
attitude           3    the body's attitude R_WB, a rotation vector delta on     rad
                        the tangent space ``attitude_frame`` says: ``"world"``
                        (left: R = exp([delta]x) R_WB, delta in W: about east,
                        north, up) or ``"body"`` (right: R = R_WB exp([delta]x),
                        delta in B: what an EKF's body-frame error states are)
position           3    p_B in W                                                m
velocity           3    v_B in W                                                m/s
body_rate          3    omega_B in B (the gyro)                                 rad/s
gimbal             2|3  the state's gimbal fields: yaw, pitch (, roll on a      rad
                        3-axis head), in the state file's meaning
gimbal_rate        2|3  their rates                                             rad/s
intrinsics         4|5  fx, fy, cx, cy (, skew) of the camera                   px
distortion         n    the lens's coefficients, OpenCV's order                 1
target             3    the target p_t in W                                     m
target_velocity    3    its velocity in W                                       m/s
ground_height      1    the ground plane's height H in W (locate)               m
pixel              2    the pixel (u, v) (locate)                               px
pixel_rate         2    its rate                                                px/s
=================  ===  ======================================================  ========

Errors of different blocks are independent (the error budget adds their contributions, which
therefore sum to the total covariance); within a block a full covariance may correlate them.
A block given as a standard deviation (one number for every component, or one per component)
has a diagonal covariance.

In a state file (:func:`errors_from_mapping`)::

    "uncertainty": {"attitude": {"std": [0.2, 0.2, 2.0], "units": "deg", "frame": "world"},
                    "position": {"std": 1.5, "units": "m"},
                    "gimbal": {"std": 0.1, "units": "deg"},
                    "intrinsics": {"covariance": [[4, 0, 0, 0], ...], "units": "px"},
                    "pixel": {"std": 1.0}}

``units`` (default the SI unit) scales a ``std`` and, squared, a ``covariance``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..checks.costs import MAX_UNCERTAINTY_STD
from ..checks.values import as_array, as_mapping, as_scalar, no_unknown_keys
from ..errors import InvalidInputError

__all__ = ["ATTITUDE_FRAMES", "BLOCKS", "UNITS", "InputErrors", "as_errors", "errors_from_mapping"]

#: The blocks: name -> (size or None where the rig or camera sets it, unit kind).
BLOCKS: dict[str, tuple[int | None, str]] = {
    "attitude": (3, "angle"), "position": (3, "length"), "velocity": (3, "speed"),
    "body_rate": (3, "rate"), "gimbal": (None, "angle"), "gimbal_rate": (None, "rate"),
    "intrinsics": (None, "px"), "distortion": (None, "1"), "target": (3, "length"),
    "target_velocity": (3, "speed"), "ground_height": (1, "length"), "pixel": (2, "px"),
    "pixel_rate": (2, "px/s"),
}
#: Units by kind: name -> factor to the SI unit (the first of each kind).
UNITS: dict[str, dict[str, float]] = {
    "angle": {"rad": 1.0, "deg": math.pi / 180.0, "mrad": 1e-3, "arcmin": math.pi / 10800.0},
    "rate": {"rad/s": 1.0, "deg/s": math.pi / 180.0, "mrad/s": 1e-3},
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "km": 1e3},
    "speed": {"m/s": 1.0, "cm/s": 1e-2, "km/h": 1.0 / 3.6},
    "px": {"px": 1.0}, "px/s": {"px/s": 1.0}, "1": {"1": 1.0},
}
#: The attitude's tangent spaces (module docstring).
ATTITUDE_FRAMES = ("world", "body")
#: Largest accepted standard deviation of each kind (beyond, first order means nothing and a
#: sampled attitude wraps): angles pi/2, lengths 1e5 m, pixels 1e5 px.
MAX_STD = MAX_UNCERTAINTY_STD


@dataclass(frozen=True, eq=False)
class InputErrors:
    """The covariance of each input block, in SI units (module docstring).

    Attributes:
        covariances: block name -> (n, n) covariance (symmetric, positive semi-definite).
        attitude_frame: ``"world"`` or ``"body"``: the attitude block's tangent space.

    Build one from standard deviations with :meth:`from_std`, from a state file's block with
    :func:`errors_from_mapping`.
    """

    covariances: dict[str, np.ndarray] = field(default_factory=dict)
    attitude_frame: str = "world"

    def __post_init__(self) -> None:
        if self.attitude_frame not in ATTITUDE_FRAMES:
            raise InvalidInputError("uncertainty.attitude.frame", f"one of {ATTITUDE_FRAMES}",
                                    repr(self.attitude_frame))
        checked = {}
        for name, cov in self.covariances.items():
            if name not in BLOCKS:
                raise InvalidInputError(f"uncertainty.{name}", f"one of {list(BLOCKS)}",
                                        repr(name))
            checked[name] = _checked_covariance(cov, f"uncertainty.{name}", BLOCKS[name][1])
        object.__setattr__(self, "covariances", {b: checked[b] for b in BLOCKS if b in checked})

    @classmethod
    def from_std(cls, attitude_frame: str = "world", **std: Any) -> InputErrors:
        """Diagonal covariances from standard deviations in SI units (a number or one each).

        A number is given to every component once the block's size is known (its size is
        then taken from :meth:`sized`); here it is stored as a (1, 1) variance.
        """
        covs = {}
        for name, s in std.items():
            s = np.atleast_1d(np.asarray(s, dtype=float))
            covs[name] = np.diag(s * s)
        return cls(covs, attitude_frame)

    def __contains__(self, name: str) -> bool:
        return name in self.covariances

    @property
    def blocks(self) -> tuple[str, ...]:
        """The blocks given, in :data:`BLOCKS` order."""
        return tuple(self.covariances)

    def sized(self, name: str, n: int) -> np.ndarray:
        """Block ``name``'s (n, n) covariance; a (1, 1) one (one std for all) is spread."""
        cov = self.covariances[name]
        if cov.shape == (n, n):
            return cov
        if cov.shape == (1, 1):
            return np.eye(n) * cov[0, 0]
        raise InvalidInputError(f"uncertainty.{name}", f"{n} values for this rig and camera "
                                f"(or one for all)", f"{cov.shape[0]}")

    def only(self, names: tuple[str, ...]) -> InputErrors:
        """The errors of these blocks alone (those given)."""
        return InputErrors({b: c for b, c in self.covariances.items() if b in names},
                           self.attitude_frame)

    def to_dict(self) -> dict[str, Any]:
        """The errors as a state file's ``uncertainty`` block (SI units, full covariances)."""
        out: dict[str, Any] = {b: {"covariance": c.tolist(), "units": _si(b)}
                               for b, c in self.covariances.items()}
        if "attitude" in out:
            out["attitude"]["frame"] = self.attitude_frame
        return out


def _si(block: str) -> str:
    return next(iter(UNITS[BLOCKS[block][1]]))


def _checked_covariance(cov: Any, where: str, kind: str) -> np.ndarray:
    try:
        c = np.array(cov, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(where, "a square covariance of numbers",
                                type(cov).__name__) from None
    if c.ndim != 2 or c.shape[0] != c.shape[1] or c.shape[0] == 0:
        raise InvalidInputError(where, "a square covariance", f"shape {c.shape}")
    if not np.all(np.isfinite(c)):
        raise InvalidInputError(where, "finite covariances", "a NaN or infinity")
    top = float(np.max(np.abs(c)))
    if top > MAX_STD[kind] ** 2:
        raise InvalidInputError(where, f"standard deviations up to {MAX_STD[kind]:g} "
                                f"{next(iter(UNITS[kind]))}", f"a variance of {top:.6g}")
    if not np.allclose(c, c.T, rtol=1e-9, atol=1e-300):
        raise InvalidInputError(where, "a symmetric covariance", "an asymmetric matrix")
    c = 0.5 * (c + c.T)
    scale = float(np.max(np.abs(np.diag(c)))) if c.size else 0.0
    if np.any(np.diag(c) < 0) or np.linalg.eigvalsh(c)[0] < -1e-12 * max(scale, 1e-300):
        raise InvalidInputError(where, "a positive semi-definite covariance (variances >= 0)",
                                "a negative eigenvalue")
    if math.sqrt(scale) > MAX_STD[kind]:
        raise InvalidInputError(where, f"standard deviations up to {MAX_STD[kind]:g} "
                                f"{next(iter(UNITS[kind]))}", f"{math.sqrt(scale):.6g}")
    c.flags.writeable = False
    return c


def errors_from_mapping(data: Any, where: str = "uncertainty") -> InputErrors:
    """An :class:`InputErrors` from a state file's ``uncertainty`` block (module docstring).

    Raises:
        InvalidInputError: an unknown block or key, a unit of another kind, a negative or
            non-finite std, a covariance that is not symmetric positive semi-definite; each
            names its field (``uncertainty.attitude.units``).
    """
    if not isinstance(data, Mapping):
        raise InvalidInputError(where, "an object of blocks (attitude, position, ...)",
                                type(data).__name__)
    no_unknown_keys(data, where, frozenset(BLOCKS))
    covs: dict[str, np.ndarray] = {}
    frame = "world"
    for name, block in data.items():
        here = f"{where}.{name}"
        block = as_mapping(data, name, where=where)
        no_unknown_keys(block, here, frozenset({"std", "covariance", "units", "frame"}))
        kind = BLOCKS[name][1]
        units = block.get("units", _si(name))
        if not isinstance(units, str) or units not in UNITS[kind]:
            raise InvalidInputError(f"{here}.units", f"one of {list(UNITS[kind])}",
                                    repr(units))
        factor = UNITS[kind][units]
        if "frame" in block:
            if name != "attitude":
                raise InvalidInputError(f"{here}.frame", "no frame (only the attitude has "
                                        "one)", repr(block["frame"]))
            frame = block["frame"]
            if frame not in ATTITUDE_FRAMES:
                raise InvalidInputError(f"{here}.frame", f"one of {ATTITUDE_FRAMES}",
                                        repr(frame))
        if ("std" in block) == ("covariance" in block):
            raise InvalidInputError(here, "exactly one of 'std' and 'covariance'",
                                    ", ".join(sorted(set(block) & {"std", "covariance"}))
                                    or "neither")
        if "std" in block:
            s = block["std"]
            std = np.atleast_1d(as_scalar(s, f"{here}.std") if not isinstance(s, list | tuple)
                                else as_array(s, f"{here}.std", ()))
            if np.any(std < 0):
                raise InvalidInputError(f"{here}.std", "standard deviations >= 0",
                                        f"{float(np.min(std)):g}")
            if np.any(std * factor > MAX_STD[kind]):
                raise InvalidInputError(f"{here}.std", f"standard deviations up to "
                                        f"{MAX_STD[kind]:g} {_si(name)}",
                                        f"{float(np.max(std)):g} {units}")
            covs[name] = np.diag((std * factor) ** 2)
        else:
            rows = block["covariance"]
            if not isinstance(rows, list | tuple) or not rows:
                raise InvalidInputError(f"{here}.covariance", "a square matrix (rows of "
                                        "numbers)", type(rows).__name__)
            m = len(rows)
            c = as_array(rows, f"{here}.covariance", (m,))
            if np.any(np.abs(c) * factor * factor > MAX_STD[kind] ** 2):
                raise InvalidInputError(f"{here}.covariance", f"standard deviations up to "
                                        f"{MAX_STD[kind]:g} {_si(name)}",
                                        f"a variance of {float(np.max(np.abs(c))):g} {units}^2")
            covs[name] = c * factor * factor
    return InputErrors(covs, frame)


def as_errors(errors: Any) -> InputErrors:
    """``errors`` as :class:`InputErrors`.

    One itself, a state file's block (a mapping), or None (no errors).

    Raises:
        InvalidInputError: anything else, or a malformed block.
    """
    if errors is None:
        return InputErrors()
    if isinstance(errors, InputErrors):
        return errors
    if isinstance(errors, Mapping):
        return errors_from_mapping(errors)
    raise InvalidInputError("errors", "an InputErrors or a state file's uncertainty block (a "
                            "mapping of blocks)", type(errors).__name__)
