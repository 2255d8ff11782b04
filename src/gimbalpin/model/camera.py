"""The camera's pinhole intrinsics: part of the rig's description (its config's ``[camera]``).

One :class:`Intrinsics` object per rig (``rig.intrinsics``), used by the library's optics and
the command line alike; a config without ``[camera]`` gets :data:`DEFAULT_INTRINSICS`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import InvalidInputError

__all__ = ["CAMERA_KEYS", "DEFAULT_INTRINSICS", "Intrinsics"]

#: The keys of a config's ``[camera]`` table.
CAMERA_KEYS = ("fx", "fy", "cx", "cy", "width", "height")


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics (no distortion).

    Attributes:
        fx, fy: focal lengths [px]; cx, cy: principal point [px]; width, height: image [px].
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy"):
            x = getattr(self, name)
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                raise InvalidInputError(f"camera.{name}", "a finite number [px]", repr(x))
        if not (self.fx > 0 and self.fy > 0):
            raise InvalidInputError("camera.fx/fy", "positive focal lengths [px]",
                                    f"{self.fx}, {self.fy}")
        for name in ("width", "height"):
            x = getattr(self, name)
            if isinstance(x, bool) or not isinstance(x, int) or x <= 0:
                raise InvalidInputError(f"camera.{name}", "a positive whole number of pixels",
                                        repr(x))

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
