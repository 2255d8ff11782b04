"""The levelling solve: the stabilizer's joint angles and rates that keep S level.

This is the one home of the solve (:mod:`gimbalpin.configuration.solver` calls it for every
path). It is written once, as straight-line arithmetic on vector components, and runs on
floats for one state (:data:`~gimbalpin.numerics.SCALAR`) and on (N,) arrays for N states
(:data:`~gimbalpin.numerics.ARRAY`); the chain's constants come from :mod:`gimbalpin.model.chain`
(R_WS = R_WB A1 Rot(a1, q1) A2 Rot(a2, q2) A3).

* **Angles** (general rigs). Levelling, z_S = z_W, reads Rot(b, q2) u = Rot(a1, -q1) w with
  b = A2 a2, u = A2 A3 e_z and w = A1^T R_WB^T e_z: a vector c on two cones, one about a1 and
  one about b (Paden and Kahan's subproblem 2), with up to two solutions. The one taken is the
  one whose S x axis is nearest the horizontal projection of the body's forward direction (the
  "body's yaw"); the *margin*, half the gap between the two solutions' alignment with it,
  measures how far the attitude is from the mechanism's flip, where S's yaw is undefined.
* **Angles** (the note's chain: roll about x, then pitch about y, no rotated placements).
  The two-cone solution reduces to eq. (3), ``stabilizer_roll = -roll`` and
  ``stabilizer_pitch = -pitch``, whose cosines and sines are ratios of R_WB's entries: no
  trigonometry beyond two atan2 (a specialisation, tested equal to the general solve).
* **Rates.** The angular velocity of S in world axes is omega_B + a1_W qdot1 + a2_W qdot2
  (a1_W, a2_W the joint axes in world axes); levelling keeps its world-x and world-y parts zero:
  two linear equations in the two rates, solved in closed form. Their determinant is
  cos(pitch) on the note's rig.
* **Singularity.** A margin or a determinant below ``STABILIZER_SINGULARITY_TOL`` = 1e-6 is
  refused by the caller.

:meth:`Levelling.solve` returns a :class:`LevelSolution` (named fields, floats for one state or
(N,) arrays for N). The arithmetic is module-level functions of (constants, components,
``xp``), returning its fields as a plain tuple: :func:`level_note`, :func:`level_general`
(with :class:`LevelConstants`) and :func:`singular`, so that the batch path's compiled pass
runs these same functions on one state's floats (:mod:`gimbalpin.motion._numba_batch`); keep
them straight-line arithmetic on components and calls of ``xp`` (no Python objects, no loops
over tuples of mixed types).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..model.chain import StabilizerGeometry
from ..numerics import Numerics
from ..vectors import dot
from .subproblems import angle_about, two_cones

__all__ = ["STABILIZER_SINGULARITY_TOL", "LevelConstants", "LevelSolution", "Levelling",
           "level_constants", "level_general", "level_note", "singular"]

#: Smallest accepted levelling margin and |det| of the rates' 2x2 system (both equal
#: |cos(pitch)| on the default rig): pitch within 5.7e-5 deg of +-90 deg is refused.
STABILIZER_SINGULARITY_TOL = 1e-6
#: A named tuple of a tuple of its fields, in one C call.
_named = tuple.__new__


class LevelSolution(NamedTuple):
    """The levelling solution of one state (floats) or N states ((N,) arrays).

    Attributes:
        q_outer, q_inner: the outer (nearer B) and inner stabilizer joints' angles [rad].
        cos_outer, sin_outer, cos_inner, sin_inner: their cosines and sines.
        rate_outer, rate_inner: their rates [rad/s] (zero for a zero body rate).
        margin: the levelling margin (distance from the mechanism's flip).
        det: the determinant of the rates' 2x2 system (cos(pitch) on the note's rig).
        x_s_x, x_s_y: S's (horizontal) x axis in W.
        omega_s_z: S's angular velocity about W's z [rad/s] (its only component).
    """

    q_outer: Any
    q_inner: Any
    cos_outer: Any
    sin_outer: Any
    cos_inner: Any
    sin_inner: Any
    rate_outer: Any
    rate_inner: Any
    margin: Any
    det: Any
    x_s_x: Any
    x_s_y: Any
    omega_s_z: Any


def _f(v: Any) -> tuple[float, ...]:
    return tuple(float(x) for x in np.asarray(v, dtype=float).reshape(-1))


class LevelConstants(NamedTuple):
    """One chain's constants of the general solve (module docstring), as tuples of floats.

    Attributes:
        a, b, u: the outer axis, the inner axis b = A2 a2 and u = A2 A3 e_z (3-tuples).
        bu: b . u.
        n: a x b.
        A1, A1T, A2: the placements, row-major 9-tuples.
        x_s_b: S's x axis in B at the zero angles.
        P, K, Q: Rot(a2, q) A3 e_x = P cos q + K sin q + Q.
        Pb, Kb, Qb: A1 Rot(a1, q) b = Pb cos q + Kb sin q + Qb (the inner axis in B).
        a1_b: A1 a1, the outer axis in B.
    """

    a: tuple[float, ...]
    b: tuple[float, ...]
    u: tuple[float, ...]
    bu: float
    n: tuple[float, ...]
    A1: tuple[float, ...]
    A1T: tuple[float, ...]
    A2: tuple[float, ...]
    x_s_b: tuple[float, ...]
    P: tuple[float, ...]
    K: tuple[float, ...]
    Q: tuple[float, ...]
    Pb: tuple[float, ...]
    Kb: tuple[float, ...]
    Qb: tuple[float, ...]
    a1_b: tuple[float, ...]


def level_constants(g: StabilizerGeometry) -> LevelConstants:
    """The :class:`LevelConstants` of a stabilizer chain."""
    a, b, u = g.a1, g.b, g.u
    # Rot(a2, q) A3 e_x = P cos q + K sin q + Q (Rodrigues with a constant vector)
    x3 = g.A3[:, 0]
    a2 = g.a2
    par = a2 * float(a2 @ x3)
    # A1 Rot(a1, q) b = Pb cos q + Kb sin q + Qb: the inner axis in B
    par_b = a * float(a @ b)
    return LevelConstants(_f(a), _f(b), _f(u), float(b @ u), _f(np.cross(a, b)), _f(g.A1),
                          _f(g.A1.T), _f(g.A2), _f(g.x_s_b), _f(x3 - par), _f(np.cross(a2, x3)),
                          _f(par), _f(g.A1 @ (b - par_b)), _f(g.A1 @ np.cross(a, b)),
                          _f(g.A1 @ par_b), _f(g.A1 @ a))


def singular(margin: Any, det: Any, xp: Numerics) -> tuple[Any, Any]:
    """(margin too small, determinant too small): below :data:`STABILIZER_SINGULARITY_TOL`."""
    return (xp.abs(margin) < STABILIZER_SINGULARITY_TOL,
            xp.abs(det) < STABILIZER_SINGULARITY_TOL)


def level_note(R: Any, omega_w: Any, xp: Numerics) -> tuple[Any, ...]:
    """Eq. (3) on the note's chain (the specialisation).

    Args:
        R: R_WB as rows of components (``R[i][j]``, floats or (N,) arrays).
        omega_w: the body's angular velocity in W [rad/s], components.
        xp: the numerics of R's components.

    Returns:
        :class:`LevelSolution`'s fields in its order, a plain tuple (:meth:`Levelling.solve`
        names them: a named tuple's class call costs as much as this arithmetic on floats).
    """
    (r00, _, _), (r10, _, _), (r20, r21, r22) = R
    cp = xp.sqrt(r21 * r21 + r22 * r22)  # cos(pitch) >= 0
    h = xp.sqrt(r00 * r00 + r10 * r10)  # |horizontal heading| = cos(pitch) too
    cp_safe = xp.where(cp == 0.0, 1.0, cp)
    h_safe = xp.where(h == 0.0, 1.0, h)
    cr, sr = r22 / cp_safe, r21 / cp_safe  # cos, sin of the body roll
    c_y, s_y = r00 / h_safe, r10 / h_safe  # cos, sin of the body yaw
    # levelling: [a1_W a2_W]_xy rates = -omega_xy, a1_W = R e_x, a2_W = Rz(yaw) e_y
    bx, by = -omega_w[0], -omega_w[1]
    rate_roll = (c_y * bx + s_y * by) / h_safe
    rate_pitch = (r00 * by - r10 * bx) / h_safe
    return (-xp.atan2(r21, r22), -xp.atan2(-r20, cp), cr, -sr, cp, r20, rate_roll, rate_pitch,
            h, h, c_y, s_y, omega_w[2] + r20 * rate_roll)


def _branch(k: LevelConstants, gam: Any, c0: Any, w: Any, R: Any, f0: Any, f1: Any,
            xp: Numerics) -> tuple[Any, ...]:
    """One of the two cone intersections c = c0 + gam n: its angles and S's heading score."""
    n0, n1, n2 = k.n
    c = (c0[0] + gam * n0, c0[1] + gam * n1, c0[2] + gam * n2)
    q2, cq2, sq2 = angle_about(k.b, k.u, c, xp)  # q2: about b, taking u to c
    q1, cq1, sq1 = angle_about(k.a, w, c, xp)  # q1: minus the angle about a, w to c
    q1, sq1 = -q1, -sq1
    a0, a1, a2 = k.a
    # S's x axis: R A1 Rot(a, q1) A2 Rot(a2, q2) A3 e_x
    (p0, p1, p2), (k0, k1, k2), (s0, s1, s2) = k.P, k.K, k.Q
    v0, v1, v2 = p0 * cq2 + k0 * sq2 + s0, p1 * cq2 + k1 * sq2 + s1, p2 * cq2 + k2 * sq2 + s2
    m = k.A2
    v0, v1, v2 = (m[0] * v0 + m[1] * v1 + m[2] * v2, m[3] * v0 + m[4] * v1 + m[5] * v2,
                  m[6] * v0 + m[7] * v1 + m[8] * v2)
    kv = (a0 * v0 + a1 * v1 + a2 * v2) * (1.0 - cq1)
    v0, v1, v2 = (cq1 * v0 + sq1 * (a1 * v2 - a2 * v1) + a0 * kv,
                  cq1 * v1 + sq1 * (a2 * v0 - a0 * v2) + a1 * kv,
                  cq1 * v2 + sq1 * (a0 * v1 - a1 * v0) + a2 * kv)
    m = k.A1
    v0, v1, v2 = (m[0] * v0 + m[1] * v1 + m[2] * v2, m[3] * v0 + m[4] * v1 + m[5] * v2,
                  m[6] * v0 + m[7] * v1 + m[8] * v2)
    (r00, r01, r02), (r10, r11, r12), _ = R
    X, Y = r00 * v0 + r01 * v1 + r02 * v2, r10 * v0 + r11 * v1 + r12 * v2
    return X * f0 + Y * f1, q1, q2, cq1, sq1, cq2, sq2, X, Y


def level_general(k: LevelConstants, R: Any, omega_w: Any, xp: Numerics) -> tuple[Any, ...]:
    """The two-cone solve on any chain that can level S (arguments, returns: :func:`level_note`)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    m = k.A1T
    w0 = m[0] * r20 + m[1] * r21 + m[2] * r22  # world up in the outer joint's frame
    w1 = m[3] * r20 + m[4] * r21 + m[5] * r22
    w2 = m[6] * r20 + m[7] * r21 + m[8] * r22
    w = (w0, w1, w2)
    # levelling: c on the cone about a (a . c = a . w) and about b (b . c = b . u)
    c0, _, gamma2 = two_cones(k.a, k.b, dot(k.a, w), k.bu)
    reach = gamma2 >= -1e-9
    gamma = xp.sqrt(xp.where(gamma2 > 0.0, gamma2, 0.0))
    x0, x1, x2 = k.x_s_b
    f0, f1 = r00 * x0 + r01 * x1 + r02 * x2, r10 * x0 + r11 * x1 + r12 * x2
    p = _branch(k, gamma, c0, w, R, f0, f1, xp)
    q = _branch(k, -gamma, c0, w, R, f0, f1, xp)
    first = p[0] >= q[0]
    q1, q2 = xp.where(first, p[1], q[1]), xp.where(first, p[2], q[2])
    cq1, sq1 = xp.where(first, p[3], q[3]), xp.where(first, p[4], q[4])
    cq2, sq2 = xp.where(first, p[5], q[5]), xp.where(first, p[6], q[6])
    X, Y = xp.where(first, p[7], q[7]), xp.where(first, p[8], q[8])
    margin = xp.where(reach, 0.5 * xp.abs(p[0] - q[0]), 0.0)
    # rates: the joints' world axes, a1_W = R A1 a1 and a2_W = R A1 Rot(a1, q1) b
    e0, e1, e2 = k.a1_b
    A0, A1_, A2_ = (r00 * e0 + r01 * e1 + r02 * e2, r10 * e0 + r11 * e1 + r12 * e2,
                    r20 * e0 + r21 * e1 + r22 * e2)
    (p0, p1, p2), (k0, k1, k2), (s0, s1, s2) = k.Pb, k.Kb, k.Qb
    v0, v1, v2 = p0 * cq1 + k0 * sq1 + s0, p1 * cq1 + k1 * sq1 + s1, p2 * cq1 + k2 * sq1 + s2
    B0, B1, B2 = (r00 * v0 + r01 * v1 + r02 * v2, r10 * v0 + r11 * v1 + r12 * v2,
                  r20 * v0 + r21 * v1 + r22 * v2)
    det = A0 * B1 - A1_ * B0
    det_safe = xp.where(det == 0.0, 1.0, det)
    bx, by = -omega_w[0], -omega_w[1]
    rate1 = (B1 * bx - B0 * by) / det_safe
    rate2 = (A0 * by - A1_ * bx) / det_safe
    return (q1, q2, cq1, sq1, cq2, sq2, rate1, rate2, margin, det, X, Y,
            omega_w[2] + A2_ * rate1 + B2 * rate2)


class Levelling:
    """The levelling solve for one rig's stabilizer chain (module docstring).

    Args:
        geometry: the chain's constants (:func:`gimbalpin.model.chain.stabilizer_geometry`).
    """

    def __init__(self, geometry: StabilizerGeometry) -> None:
        self.geometry = geometry
        self.note_order = geometry.note_order
        #: The general solve's constants (:class:`LevelConstants`).
        self.constants = level_constants(geometry)

    def solve(self, R: Any, omega_w: Any, xp: Numerics) -> LevelSolution:
        """The levelling solution (module docstring; arguments: :func:`level_note`)."""
        if self.note_order:
            return _named(LevelSolution, level_note(R, omega_w, xp))
        return _named(LevelSolution, level_general(self.constants, R, omega_w, xp))

    def flip_margin(self, R: Any, xp: Numerics) -> Any:
        """The margin alone (module docstring), for samplers that keep away from the flip."""
        return self.solve(R, (0.0, 0.0, 0.0), xp).margin
