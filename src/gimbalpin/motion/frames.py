"""The motion of one rig frame F, the same attributes for one state and for N states.

A twist is [linear (m/s); angular (rad/s)], shape (6,) for one state and (N, 6) for N
(Pinocchio's order; Drake and MuJoCo put angular first), in one of three reference frames
(:data:`gimbalpin.conventions.TWIST_REFERENCES`, the one table):

* ``"local"`` (``pin.LOCAL``): velocity of F's origin and angular velocity of F, both in F's
  axes: ``twist_local`` = [v_f_f; omega_f_f].
* ``"world_aligned"`` (``pin.LOCAL_WORLD_ALIGNED``): the same two vectors in world axes:
  ``twist_world_aligned`` = [v_f_w; omega_f_w] = [d/dt p_f_w; omega_f_w].
* ``"spatial"`` (``pin.WORLD``): the spatial twist in world axes. Its angular part is
  omega_f_w, but its linear part is the velocity of the body point passing through the **world
  origin**, v_f_w + p_f_w x omega_f_w, **not** the velocity of F's origin.

The bare word ``"world"`` is refused (it would mean ``spatial`` to Pinocchio and
``world_aligned`` to a reader).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..conventions import TWIST_REFERENCES
from ..errors import InvalidInputError

__all__ = ["REFERENCE_FRAMES", "TwistViews", "reference_frame", "reference_name"]

#: Name -> Pinocchio enum, from :data:`gimbalpin.conventions.TWIST_REFERENCES`.
REFERENCE_FRAMES = {name: getattr(pin.ReferenceFrame, enum)
                    for name, (enum, _) in TWIST_REFERENCES.items()}
_NAME_OF = {enum: name for name, enum in REFERENCE_FRAMES.items()}


def reference_name(reference: str | pin.ReferenceFrame) -> str:
    """``"local"``, ``"world_aligned"`` or ``"spatial"`` for a name or a Pinocchio enum.

    Raises:
        InvalidInputError: an unknown name, or the ambiguous ``"world"``.
    """
    if isinstance(reference, pin.ReferenceFrame):
        return _NAME_OF[reference]
    key = str(reference).lower()
    if key == "world":
        raise InvalidInputError(
            "reference", "'world_aligned' (the frame origin's velocity and the angular velocity "
            "in world axes, pin.LOCAL_WORLD_ALIGNED) or 'spatial' (pin.WORLD: the linear part is "
            "the velocity of the point at W's origin); 'world' is ambiguous", repr(reference))
    if key not in REFERENCE_FRAMES:
        raise InvalidInputError("reference", f"one of {list(REFERENCE_FRAMES)} (or a "
                                "pinocchio.ReferenceFrame)", repr(reference))
    return key


def reference_frame(reference: str | pin.ReferenceFrame) -> pin.ReferenceFrame:
    """The Pinocchio enum of a reference-frame name (see :func:`reference_name`)."""
    return REFERENCE_FRAMES[reference_name(reference)]


class TwistViews:
    """Views shared by the one-state and N-state frame motions.

    Subclasses provide ``twist_local``, ``twist_world_aligned`` and ``twist_spatial``, each
    (6,) or (N, 6) [m/s; rad/s].
    """

    twist_local: np.ndarray
    twist_world_aligned: np.ndarray
    twist_spatial: np.ndarray

    def twist(self, reference: str | pin.ReferenceFrame = "local") -> np.ndarray:
        """The twist [linear; angular] in ``reference`` (module docstring)."""
        return getattr(self, "twist_" + reference_name(reference))

    @property
    def v_f_f(self) -> np.ndarray:
        """Velocity of F's origin relative to W, expressed in F [m/s], (3,) or (N, 3)."""
        return self.twist_local[..., :3]

    @property
    def omega_f_f(self) -> np.ndarray:
        """Angular velocity of F relative to W, expressed in F [rad/s], (3,) or (N, 3)."""
        return self.twist_local[..., 3:]

    @property
    def v_f_w(self) -> np.ndarray:
        """Velocity of F's origin relative to W, expressed in W [m/s], (3,) or (N, 3)."""
        return self.twist_world_aligned[..., :3]

    @property
    def omega_f_w(self) -> np.ndarray:
        """Angular velocity of F relative to W, expressed in W [rad/s], (3,) or (N, 3)."""
        return self.twist_world_aligned[..., 3:]
