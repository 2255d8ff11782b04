"""The camera's pinhole intrinsics: part of the rig's description (its config's ``[camera]``).

One :class:`Intrinsics` object per rig (``rig.intrinsics``), used by the library's optics and
the command line alike; a config without ``[camera]`` gets :data:`DEFAULT_INTRINSICS`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..budgets import MAX_IMAGE_SIDE
from ..errors import InvalidInputError

__all__ = ["CAMERA_KEYS", "DEFAULT_INTRINSICS", "Intrinsics"]

#: The keys of a config's ``[camera]`` table.
CAMERA_KEYS = ("fx", "fy", "cx", "cy", "width", "height")


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics (no distortion).

    Attributes:
        fx, fy: focal lengths [px]; cx, cy: principal point [px] (floats; any real number,
            numpy's included, is taken); width, height: image [px] (ints; any integer type,
            numpy's included; at most :data:`gimbalpin.budgets.MAX_IMAGE_SIDE` each).
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy"):  # any real number type (numpy's too), as float
            x = getattr(self, name)
            try:
                ok = (not isinstance(x, bool | np.bool_) and isinstance(x, numbers.Real)
                      and math.isfinite(float(x)))
            except OverflowError:  # an integer beyond float range
                ok = False
            if not ok:
                raise InvalidInputError(f"camera.{name}", "a finite number [px]",
                                        repr(x) if len(repr(x)) < 40 else repr(x)[:40] + "...")
            object.__setattr__(self, name, float(x))
        if not (self.fx > 0 and self.fy > 0):
            raise InvalidInputError("camera.fx/fy", "positive focal lengths [px]",
                                    f"{self.fx}, {self.fy}")
        for name in ("width", "height"):  # any integer type (numpy's too), as int
            x = getattr(self, name)
            if isinstance(x, bool | np.bool_) or not isinstance(x, numbers.Integral) or x <= 0:
                raise InvalidInputError(f"camera.{name}", "a positive whole number of pixels",
                                        repr(x))
            if x > MAX_IMAGE_SIDE:
                raise InvalidInputError(f"camera.{name}", f"at most {MAX_IMAGE_SIDE} pixels "
                                        "(gimbalpin.budgets.MAX_IMAGE_SIDE: an image's arrays "
                                        "grow with it)", repr(x))
            object.__setattr__(self, name, int(x))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | Intrinsics | None) -> Intrinsics:
        """From a config's ``[camera]`` table (or ``velocity --json``'s ``intrinsics``).

        None gives :data:`DEFAULT_INTRINSICS`; an Intrinsics is itself.
        """
        if data is None:
            return DEFAULT_INTRINSICS
        if isinstance(data, Intrinsics):
            return data
        try:
            return cls(**{k: data[k] for k in CAMERA_KEYS})
        except KeyError as exc:
            raise InvalidInputError(f"camera.{exc.args[0]}", "fx, fy, cx, cy, width, height",
                                    "missing") from None

    def as_dict(self) -> dict[str, Any]:
        """The intrinsics as a config ``[camera]`` mapping."""
        return {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy,
                "width": self.width, "height": self.height}


#: When a rig config gives no intrinsics: a 1920x1080 image with an 84 deg horizontal field of
#: view (a typical gimbal camera's wide lens), principal point at the centre.
DEFAULT_INTRINSICS = Intrinsics(fx=960.0 / math.tan(math.radians(42.0)),
                                fy=960.0 / math.tan(math.radians(42.0)),
                                cx=960.0, cy=540.0, width=1920, height=1080)
