"""The batch path's frames: a frame's pose and twist for N states, stored or derived.

:class:`BatchFrame` holds what the compiled pass wrote (structure of arrays, world axes).
:class:`OffsetFrame` is a frame rigidly fixed to another one (the optical frame O on the camera
frame C): its arrays are derived from the other frame's on first access, so that the pass does
not write them. With the fixed placement (R_co, t_co) of O in C (t_co in C's axes [m]) and
r = R_wc t_co (world axes):

    R_wo = R_wc R_co,  p_o = p_c + r,  omega_o = omega_c,  v_o = v_c + omega_c x r.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from .frames import TwistViews

__all__ = ["BatchFrame", "OffsetFrame"]


class BatchFrame(TwistViews):
    """Pose and twist of one rig frame F for N states.

    :class:`~gimbalpin.motion.kinematics.FrameMotion`'s attributes with a leading axis N.

    Stored "structure of arrays" (``RT[k, i, n] = R_wf[n, i, k]``, vectors (3, N)); the
    attributes are views in the usual layout (the twists are computed when read).

    Attributes:
        R_wf: (N, 3, 3) rotation F to W.
        p_f_w: (N, 3) origin of F in W [m].
        omega_f_w: (N, 3) angular velocity of F in W axes [rad/s].
        v_f_w: (N, 3) velocity of F's origin in W axes [m/s].
        twist_local, twist_world_aligned, twist_spatial: (N, 6) (module
            :mod:`gimbalpin.motion.frames`).
    """

    def __init__(self, RT: np.ndarray, p: np.ndarray, omega: np.ndarray, v: np.ndarray) -> None:
        self.RT, self.p, self.omega, self.v = RT, p, omega, v

    def __len__(self) -> int:
        return int(self.p.shape[1])

    @property
    def R_wf(self) -> np.ndarray:
        """(N, 3, 3) rotation F to W (a view)."""
        return self.RT.transpose(2, 1, 0)

    @property
    def p_f_w(self) -> np.ndarray:
        """(N, 3) origin of F in W [m] (a view)."""
        return self.p.T

    @property
    def omega_f_w(self) -> np.ndarray:
        """(N, 3) angular velocity of F in W axes [rad/s] (a view)."""
        return self.omega.T

    @property
    def v_f_w(self) -> np.ndarray:
        """(N, 3) velocity of F's origin in W axes [m/s] (a view)."""
        return self.v.T

    @property
    def twist_world_aligned(self) -> np.ndarray:
        """(N, 6) [v_f_w; omega_f_w] (``pin.LOCAL_WORLD_ALIGNED``)."""
        return np.concatenate([self.v_f_w, self.omega_f_w], axis=1)

    @property
    def twist_local(self) -> np.ndarray:
        """(N, 6) [v_f_f; omega_f_f], both in F's axes (``pin.LOCAL``)."""
        v = np.einsum("nji,nj->ni", self.R_wf, self.v_f_w)
        w = np.einsum("nji,nj->ni", self.R_wf, self.omega_f_w)
        return np.concatenate([v, w], axis=1)

    @property
    def twist_spatial(self) -> np.ndarray:
        """(N, 6) spatial twist in W (``pin.WORLD``): [v_f_w + p_f_w x omega_f_w; omega_f_w]."""
        return np.concatenate([self.v_f_w + np.cross(self.p_f_w, self.omega_f_w),
                               self.omega_f_w], axis=1)


class OffsetFrame(BatchFrame):
    """A :class:`BatchFrame` fixed to another one, derived when first read (module docstring).

    Args:
        base: the frame it is fixed to (C), N states.
        R: (3, 3) its rotation in the base frame (R_co).
        t: (3,) its origin in the base frame, base axes [m] (t_co).

    Its arrays (``RT`` (3, 3, N), ``p``, ``omega``, ``v`` (3, N), world axes) are computed
    once, on first access, and are its own (not views of the base's).
    """

    def __init__(self, base: BatchFrame, R: np.ndarray, t: np.ndarray) -> None:  # noqa: D107
        self._base, self._R, self._t = base, R, t

    def __len__(self) -> int:
        return len(self._base)

    @cached_property
    def RT(self) -> np.ndarray:  # noqa: N802
        """(3, 3, N) ``RT[k, i, n]`` = R_wo[n, i, k]: column k of R_wc R_co."""
        B, R = self._base.RT, self._R
        return np.stack([B[0] * R[0, k] + B[1] * R[1, k] + B[2] * R[2, k] for k in range(3)])

    @cached_property
    def _r(self) -> np.ndarray | None:
        """(3, N) R_wc t_co in world axes [m], None where t_co is zero."""
        if not np.any(self._t):
            return None
        B, t = self._base.RT, self._t
        return B[0] * t[0] + B[1] * t[1] + B[2] * t[2]

    @cached_property
    def p(self) -> np.ndarray:
        """(3, N) origin of O in W [m]: p_c + R_wc t_co."""
        r = self._r
        return self._base.p.copy() if r is None else self._base.p + r

    @cached_property
    def omega(self) -> np.ndarray:
        """(3, N) angular velocity of O in W axes [rad/s]: that of C."""
        return self._base.omega.copy()

    @cached_property
    def v(self) -> np.ndarray:
        """(3, N) velocity of O's origin in W axes [m/s]: v_c + omega_c x (R_wc t_co)."""
        r, w = self._r, self._base.omega
        if r is None:
            return self._base.v.copy()
        return self._base.v + np.stack([w[1] * r[2] - w[2] * r[1], w[2] * r[0] - w[0] * r[2],
                                        w[0] * r[1] - w[1] * r[0]])
