"""A world point seen from a moving frame: eq. (14) and eq. (18), one kernel over any frame motion.

For a frame F with pose (R_wf, p_f_w) and world-axes twist (v_f_w, omega_f_w) (the velocity of
F's origin and F's angular velocity, both in W), and a world point i at p_i_w moving with
v_i_w (in W), with d = p_i_w - p_f_w::

    p_i_f    = R_wf^T d                                   (eq. (14))
    pdot_i_f = R_wf^T (v_i_w - v_f_w - omega_f_w x d)     (eq. (18), v_i_w = 0 in the note)

``pdot_i_f`` is the velocity of the point relative to F, expressed in F [m/s]. In F's own twist
(``pin.LOCAL``: v_f_f = R_wf^T v_f_w, omega_f_f = R_wf^T omega_f_w) it reads
``R_wf^T v_i_w - v_f_f - omega_f_f x p_i_f``, since ``R^T (w x d) = (R^T w) x (R^T d)``.

Any object with the four attributes of :class:`FrameLike` is a frame motion: one state's
:class:`~gimbalpin.motion.kinematics.FrameMotion` (R_wf (3, 3), vectors (3,)), N states'
:class:`~gimbalpin.motion.batch.BatchFrame` ((N, 3, 3), (N, 3)), or :class:`FrameAt` built from a
pose and a twist (a Jacobian's, say). The formula is written once, on components
(:func:`eq18`, :func:`eq14`: floats, numpy scalars or arrays, broadcast), and reached through:

* :func:`relative_velocity`, :func:`relative_position`: numpy over a frame motion (one state
  and M points, or N states and one point or one per state);
* :func:`soa_points`: N states stored "structure of arrays" (the batch path): the compiled
  pass where the accelerator runs (:func:`gimbalpin.motion._numba.batch_points`, the same
  operations in the same order: the same bits), else :func:`eq18` on the rows;
* :func:`velocity_map`: one state's eq. (18) as an affine map of d, for the one-pass kernels
  over many points (:mod:`gimbalpin.motion.points`).

The hot path (:class:`gimbalpin.motion.pipeline.Pipeline`) writes the LOCAL form above inline
on Python floats (one state, one point: a numpy call costs more than the whole formula); it is
the one specialisation, tested equal to :func:`relative_velocity`.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from .kernels import kernels

__all__ = ["FrameAt", "FrameLike", "eq14", "eq18", "relative_position", "relative_velocity",
           "soa_points", "velocity_map"]

_NONE = np.zeros(0)  # no velocities (static points) for the compiled pass


@runtime_checkable
class FrameLike(Protocol):
    """A frame F's motion: pose and world-axes twist, for one state or N (leading axis N).

    Attributes:
        R_wf: (3, 3) or (N, 3, 3) rotation F to W.
        p_f_w: (3,) or (N, 3) F's origin in W [m].
        omega_f_w: (3,) or (N, 3) F's angular velocity in W axes [rad/s].
        v_f_w: (3,) or (N, 3) the velocity of F's origin in W axes [m/s].
    """

    @property
    def R_wf(self) -> np.ndarray: ...  # noqa: D102
    @property
    def p_f_w(self) -> np.ndarray: ...  # noqa: D102
    @property
    def omega_f_w(self) -> np.ndarray: ...  # noqa: D102
    @property
    def v_f_w(self) -> np.ndarray: ...  # noqa: D102


class FrameAt(NamedTuple):
    """A :class:`FrameLike` from its four arrays (shapes and units as there)."""

    R_wf: np.ndarray
    p_f_w: np.ndarray
    omega_f_w: np.ndarray
    v_f_w: np.ndarray

    @classmethod
    def from_local(cls, R_wf: Any, p_f_w: Any, twist_local: Any) -> FrameAt:
        """From a LOCAL twist [v_f_f; omega_f_f] (6,) [m/s; rad/s] (a frame Jacobian's J v)."""
        R = np.asarray(R_wf, dtype=float)
        t = np.asarray(twist_local, dtype=float)
        return cls(R, np.asarray(p_f_w, dtype=float), R @ t[3:], R @ t[:3])


def eq14(R: Any, d: Any) -> tuple[Any, Any, Any]:
    """Components of R_wf^T d: ``R[i][k]`` = R_wf[i, k], ``d[i]`` = (p_i_w - p_f_w)_i [m]."""
    d0, d1, d2 = d
    return tuple(R[0][k] * d0 + R[1][k] * d1 + R[2][k] * d2 for k in range(3))


def eq18(R: Any, d: Any, w: Any, v: Any, u: Any = None) -> tuple[Any, Any, Any]:
    """Components of R_wf^T (u - v - w x d): eq. (18), the one written form (module docstring).

    Args:
        R: R_wf as ``R[i][k]`` (floats, or arrays broadcasting with the rest).
        d: (p_i_w - p_f_w) components [m].
        w: omega_f_w components [rad/s].
        v: v_f_w components [m/s].
        u: v_i_w components [m/s], or None for a static point.

    Returns:
        The three components of pdot_i_f [m/s], in F. The operations in the order of the
        compiled pass (``d x w``, minus v, plus u, then R^T): the same bits.
    """
    d0, d1, d2 = d
    r0 = d1 * w[2] - d2 * w[1]  # d x w = -(w x d)
    r1 = d2 * w[0] - d0 * w[2]
    r2 = d0 * w[1] - d1 * w[0]
    r0, r1, r2 = r0 - v[0], r1 - v[1], r2 - v[2]
    if u is not None:
        r0, r1, r2 = r0 + u[0], r1 + u[1], r2 + u[2]
    return eq14(R, (r0, r1, r2))


def _parts(frame: FrameLike, p_i_w: Any) -> tuple[Any, ...]:
    R = np.asarray(frame.R_wf, dtype=float)
    p = np.asarray(frame.p_f_w, dtype=float)
    P = np.asarray(p_i_w, dtype=float)
    Rc = [[R[..., i, k] for k in range(3)] for i in range(3)]
    return Rc, tuple(P[..., i] - p[..., i] for i in range(3))


def relative_position(frame: FrameLike, p_i_w: Any) -> np.ndarray:
    """p_i_f = R_wf^T (p_i_w - p_f_w) [m] (eq. (14)), numpy, broadcast.

    Args:
        frame: a :class:`FrameLike` of one state or N.
        p_i_w: (3,) or (M, 3) points in W [m] for one state; (3,) or (N, 3) for N states.

    Returns:
        (..., 3): the broadcast shape of the points and the frame's leading axes.
    """
    Rc, d = _parts(frame, p_i_w)
    return np.stack(np.broadcast_arrays(*eq14(Rc, d)), axis=-1)


def relative_velocity(frame: FrameLike, p_i_w: Any, v_i_w: Any = None) -> np.ndarray:
    """pdot_i_f = R_wf^T (v_i_w - v_f_w - omega_f_w x (p_i_w - p_f_w)) [m/s] (eq. (18)), numpy.

    Args:
        frame: a :class:`FrameLike` of one state or N.
        p_i_w: points in W [m], as for :func:`relative_position`.
        v_i_w: their velocities in W [m/s], broadcasting with ``p_i_w``; None: static.

    Returns:
        (..., 3) the points' velocities relative to F, in F's axes.
    """
    Rc, d = _parts(frame, p_i_w)
    w = np.asarray(frame.omega_f_w, dtype=float)
    v = np.asarray(frame.v_f_w, dtype=float)
    u = None if v_i_w is None else np.asarray(v_i_w, dtype=float)
    comps = eq18(Rc, d, [w[..., i] for i in range(3)], [v[..., i] for i in range(3)],
                 None if u is None else [u[..., i] for i in range(3)])
    return np.stack(np.broadcast_arrays(*comps), axis=-1)


def velocity_map(frame: FrameLike) -> tuple[np.ndarray, np.ndarray]:
    """One state's eq. (18) as an affine map of d: (M (3, 3), b (3,)).

    ``pdot_i_f = M d - b + R_wf^T v_i_w`` with ``M = -R_wf^T [omega_f_w]x = ([omega_f_w]x
    R_wf)^T`` and ``b = R_wf^T v_f_w`` (= v_f_f): what a one-pass kernel over many points
    applies (:mod:`gimbalpin.motion.points`). Tested equal to :func:`relative_velocity`.
    """
    R = np.asarray(frame.R_wf, dtype=float)
    w0, w1, w2 = np.asarray(frame.omega_f_w, dtype=float).tolist()
    S = np.array(((0.0, -w2, w1), (w2, 0.0, -w0), (-w1, w0, 0.0)))
    return np.dot(S, R).T, np.dot(np.asarray(frame.v_f_w, dtype=float), R)


def soa_points(RT: np.ndarray, p: np.ndarray, w: np.ndarray, v: np.ndarray, x: np.ndarray,
               u: np.ndarray | None, velocity: bool) -> tuple[np.ndarray, int]:
    """Eq. (14) or (18) for N states stored "structure of arrays", one point per state.

    Args:
        RT: (3, 3, N) with ``RT[k, i, n]`` = R_wf[n, i, k] (a BatchFrame's storage).
        p: (3, N) p_f_w [m].
        w: (3, N) omega_f_w [rad/s].
        v: (3, N) v_f_w [m/s].
        x: (3,) one point for every state or (N, 3) one per state, in W [m].
        u: None (static), (3,) or (N, 3) the points' velocities in W [m/s].
        velocity: eq. (18) if True, else eq. (14).

    Returns:
        ((N, 3) the points in F (``velocity``: their velocities relative to F, in F),
        a verdict: 0, else 1 | 2 where a position | velocity was not finite (the compiled
        pass checks in the same pass; the numpy code leaves the check to the caller: 0)).
    """
    n = p.shape[1]
    K = kernels(3 * n)
    if K is not None:
        out = np.empty((n, 3))
        arrays = [np.ascontiguousarray(a) for a in (RT, p, w, v)]
        flat_u = _NONE if u is None else np.ascontiguousarray(u).reshape(-1)
        bad = K.batch_points(*arrays, np.ascontiguousarray(x).reshape(-1), flat_u, velocity,
                             out.reshape(-1))
        return out, int(bad)
    X = x.reshape(3, 1) if x.ndim == 1 else x.T
    d = X - p
    Rc = [[RT[k][i] for k in range(3)] for i in range(3)]
    if velocity:
        U = None if u is None else (u.reshape(3, 1) if u.ndim == 1 else u.T)
        comps = eq18(Rc, d, w, v, U)
    else:
        comps = eq14(Rc, d)
    return np.stack(comps, axis=1), 0
