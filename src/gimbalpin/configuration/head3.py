"""A 3-axis head's solve: the camera attitude a state commands -> the three joint angles, rates.

The one home of this solve (:mod:`.head_solver` calls it for every path; the batch path's
compiled pass compiles these same functions: :mod:`gimbalpin.motion._numba_head`), written like
:mod:`.levelling`: straight-line arithmetic on vector components, floats for one state
(:data:`~gimbalpin.numerics.SCALAR`) or (N,) arrays for N (:data:`~gimbalpin.numerics.ARRAY`).
The chain's constants come from :mod:`gimbalpin.model.head`:
R_WC = R_WB A1 Rot(a1, q1) A2 Rot(a2, q2) A3 Rot(a3, q3) A4, joint 1 the outer one.

* **The commanded attitude** (README, "Frames and conventions"): R_WC = Rz(psi) Ry(theta)
  Rx(phi), theta the state's ``gimbal_pitch`` (positive tilts the optical axis, C's x, down),
  phi its ``gimbal_roll`` (about the optical axis; 0 keeps C's y, and so the image's x axis,
  horizontal: the horizon level) and psi the camera's heading: the body's heading (the
  horizontal projection of its x axis) + ``gimbal_yaw`` in follow mode, the held heading
  (``lock_yaw``) + ``gimbal_yaw`` in lock mode. Its angular velocity in W is
  psi' e_z + theta' Rz(psi) e_y + phi' Rz(psi) Ry(theta) e_x.
* **Angles** (any axes; closed form, no iteration). M = A1^T R_WB^T R_WC A4^T is
  Rot(a1, q1) A2 Rot(a2, q2) A3 Rot(a3, q3). The inner axis is fixed by q3, so
  Rot(a1, q1) Rot(b, q2) u = t with b = A2 a2, u = A2 A3 a3, t = M a3: the vector
  c = Rot(b, q2) u lies on a cone about a1 and one about b (Paden and Kahan's subproblem 2,
  :func:`~.subproblems.two_cones`, two solutions), then q2, q1 and q3 are subproblem 1
  (:func:`~.subproblems.angle_about`). The solution taken is the one whose middle joint is
  nearer zero (a head's roll, or pitch, within +-90 deg). On orthogonal axes with A1 = A2 =
  A3 = I this is the Euler-angle decomposition of M in the head's order.
* **Rates.** omega_C = omega_B + a1_W q1' + a2_W q2' + a3_W q3' (the joint axes in W), three
  linear equations solved by Cramer's rule. Their determinant a1 . (a2 x a3) is cos(q2) on an
  orthogonal head.
* **Gimbal lock.** The outer and inner axes line up (|a1 x t| = 0: on a yaw-roll-pitch head
  the roll joint at +-90 deg): the outer and inner joints' split is undefined. A measure
  (|a1 x t|, or |det|) below :data:`HEAD_LOCK_TOL` = 1e-6 is refused by the caller, as is a body
  heading undefined in follow mode (the body's x axis vertical, |horizontal part| below it).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ..model.head import HeadGeometry
from ..numerics import Numerics
from ..vectors import dot
from .subproblems import angle_about, two_cones

__all__ = ["HEAD_LOCK_TOL", "HeadConstants", "HeadSolution", "head_constants", "refused",
           "solve_head", "target_attitude"]

#: Smallest accepted |a1 x t| (gimbal lock), |det| of the rates' system and |horizontal part
#: of the body's x axis| (follow mode's heading): the middle joint of an orthogonal head
#: within 5.7e-5 deg of +-90 deg is refused.
HEAD_LOCK_TOL = 1e-6


class HeadConstants(NamedTuple):
    """One head's constants (module docstring), as tuples of floats.

    Attributes:
        a, b, u: the outer axis a1, b = A2 a2 and u = A2 A3 a3 (3-tuples, joint 1's frame).
        bu: b . u.
        A1T: A1 transposed, row-major 9-tuple; A2T, A3T: likewise.
        A4T: A4 transposed.
        a2, a3: the middle and inner axes in their own frames.
        e3: a unit vector orthogonal to a3 (q3's subproblem 1).
        euler: ``"zxy"`` or ``"zyx"`` where A2 = A3 = I and the axes are z, x, y (yaw-roll-pitch)
            or z, y, x (yaw-pitch-roll): the angles are then M's Euler angles in that order
            (the specialisation, tested equal to the general solve); else ``""``.
        plain: A1 = A4 = I (M = R_WB^T R_WC).
    """

    a: tuple[float, ...]
    b: tuple[float, ...]
    u: tuple[float, ...]
    bu: float
    A1T: tuple[float, ...]
    A2T: tuple[float, ...]
    A3T: tuple[float, ...]
    A4T: tuple[float, ...]
    a2: tuple[float, ...]
    a3: tuple[float, ...]
    e3: tuple[float, ...]
    euler: str = ""
    plain: bool = False


class HeadSolution(NamedTuple):
    """The head's joints of one state (floats) or N states ((N,) arrays), outer joint first.

    Attributes:
        q: (q1, q2, q3) joint angles [rad], in the chain's order (HeadGeometry.order).
        rates: their rates [rad/s].
        lock: |a1 x t|, the distance from gimbal lock (module docstring).
        det: the determinant of the rates' system.
        heading: |the body x axis' horizontal part| (follow mode's heading measure; 1 in lock).
        reach: false where the two cones do not meet (an attitude these axes cannot reach).
    """

    q: tuple[Any, Any, Any]
    rates: tuple[Any, Any, Any]
    lock: Any
    det: Any
    heading: Any
    reach: Any


def _f(v: Any) -> tuple[float, ...]:
    return tuple(float(x) for x in np.asarray(v, dtype=float).reshape(-1))


def head_constants(g: HeadGeometry) -> HeadConstants:
    """The :class:`HeadConstants` of a head's chain."""
    a3 = np.asarray(g.a3, dtype=float)
    e3 = np.cross(a3, [1.0, 0.0, 0.0])
    if np.linalg.norm(e3) < 0.5:
        e3 = np.cross(a3, [0.0, 1.0, 0.0])
    b, u = g.A2 @ g.a2, g.A2 @ g.A3 @ a3
    eye = np.eye(3)
    axes = np.array([g.a1, g.a2, a3])
    euler = ""
    if np.array_equal(g.A2, eye) and np.array_equal(g.A3, eye):
        euler = ("zxy" if np.array_equal(axes, eye[[2, 0, 1]]) else
                 "zyx" if np.array_equal(axes, eye[[2, 1, 0]]) else "")
    plain = bool(np.array_equal(g.A1, eye) and np.array_equal(g.A4, eye))
    return HeadConstants(_f(g.a1), _f(b), _f(u), float(b @ u), _f(g.A1.T), _f(g.A2.T),
                         _f(g.A3.T), _f(g.A4.T), _f(g.a2), _f(a3), _f(e3 / np.linalg.norm(e3)),
                         euler, plain)


def _mv(m: Any, v: Any) -> tuple[Any, Any, Any]:
    """A row-major 9-tuple times a 3-vector of components."""
    return (m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
            m[6] * v[0] + m[7] * v[1] + m[8] * v[2])


def _mrv(m: Any, v: Any) -> tuple[Any, Any, Any]:
    """3 rows times a 3-vector."""
    (m0, m1, m2), (m3, m4, m5), (m6, m7, m8) = m
    return (m0 * v[0] + m1 * v[1] + m2 * v[2], m3 * v[0] + m4 * v[1] + m5 * v[2],
            m6 * v[0] + m7 * v[1] + m8 * v[2])


def _mtv(m: Any, v: Any) -> tuple[Any, Any, Any]:
    """3 rows transposed, times a 3-vector."""
    (m0, m1, m2), (m3, m4, m5), (m6, m7, m8) = m
    return (m0 * v[0] + m3 * v[1] + m6 * v[2], m1 * v[0] + m4 * v[1] + m7 * v[2],
            m2 * v[0] + m5 * v[1] + m8 * v[2])


def _rot(w: Any, c: Any, s: Any, v: Any) -> tuple[Any, Any, Any]:
    """Rot(w, q) v by Rodrigues (c, s = cos q, sin q)."""
    w0, w1, w2 = w
    v0, v1, v2 = v
    k = (w0 * v0 + w1 * v1 + w2 * v2) * (1.0 - c)
    return (c * v0 + s * (w1 * v2 - w2 * v1) + w0 * k, c * v1 + s * (w2 * v0 - w0 * v2) + w1 * k,
            c * v2 + s * (w0 * v1 - w1 * v0) + w2 * k)


def _cross(p: Any, q: Any) -> tuple[Any, Any, Any]:
    return (p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0])


def target_attitude(R: Any, omega_b_b: Any, yaw: Any, pitch: Any, roll: Any, yaw_rate: Any,
                    pitch_rate: Any, roll_rate: Any, held: Any, xp: Numerics
                    ) -> tuple[Any, Any, Any]:
    """(R_WC rows, omega_C in W, heading measure) of the commanded camera attitude.

    Args:
        R: R_WB as rows of components.
        omega_b_b: the body rate in B [rad/s], components.
        yaw: the state's gimbal_yaw [rad].
        pitch: its gimbal_pitch [rad].
        roll: its gimbal_roll [rad].
        yaw_rate: the rate of yaw [rad/s].
        pitch_rate: the rate of pitch [rad/s].
        roll_rate: the rate of roll [rad/s].
        held: None in follow mode (psi from the body's heading), else the held heading [rad].
        xp: the numerics.
    """
    cos, sin = xp.cos, xp.sin
    cy, sy, ct, st, cr, sr = cos(yaw), sin(yaw), cos(pitch), sin(pitch), cos(roll), sin(roll)
    (r00, r01, r02), (r10, r11, r12), _ = R
    if held is None:  # follow: psi = the body's heading + yaw
        h = xp.sqrt(r00 * r00 + r10 * r10)
        hs = xp.where(h == 0.0, 1.0, h)
        ch, sh = r00 / hs, r10 / hs
        wx, wy, wz = omega_b_b
        d00, d10 = r01 * wz - r02 * wy, r11 * wz - r12 * wy  # d/dt of r00, r10
        psi_rate = (r00 * d10 - r10 * d00) / (hs * hs) + yaw_rate
    else:
        h = 1.0
        ch, sh = cos(held), sin(held)
        psi_rate = yaw_rate
    cp, sp = ch * cy - sh * sy, sh * cy + ch * sy
    Rc = ((cp * ct, cp * st * sr - sp * cr, cp * st * cr + sp * sr),
          (sp * ct, sp * st * sr + cp * cr, sp * st * cr - cp * sr),
          (-st, ct * sr, ct * cr))
    w = (-sp * pitch_rate + cp * ct * roll_rate, cp * pitch_rate + sp * ct * roll_rate,
         psi_rate - st * roll_rate)
    return Rc, w, h


def _branch(k: HeadConstants, c: Any, t: Any, M: Any, xp: Numerics) -> tuple[Any, ...]:
    """One cone intersection c: (q1, q2, q3, cos, sin of q1) of the module docstring."""
    q2, c2, s2 = angle_about(k.b, k.u, c, xp)
    q1, c1, s1 = angle_about(k.a, c, t, xp)
    # q3: Rot(a3, q3) e3 = A3^T Rot(a2, -q2) A2^T Rot(a1, -q1) M e3
    v = _rot(k.a, c1, -s1, _mrv(M, k.e3))
    v = _mv(k.A3T, _rot(k.a2, c2, -s2, _mv(k.A2T, v)))
    q3, _, _ = angle_about(k.a3, k.e3, v, xp)
    return q1, q2, q3, c1, s1


def _m(k: HeadConstants, R: Any, Rc: Any) -> tuple[tuple[Any, ...], ...]:
    """M = A1^T R_WB^T R_WC A4^T as rows (module docstring)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    (c00, c01, c02), (c10, c11, c12), (c20, c21, c22) = Rc
    X = ((r00 * c00 + r10 * c10 + r20 * c20, r00 * c01 + r10 * c11 + r20 * c21,
          r00 * c02 + r10 * c12 + r20 * c22),
         (r01 * c00 + r11 * c10 + r21 * c20, r01 * c01 + r11 * c11 + r21 * c21,
          r01 * c02 + r11 * c12 + r21 * c22),
         (r02 * c00 + r12 * c10 + r22 * c20, r02 * c01 + r12 * c11 + r22 * c21,
          r02 * c02 + r12 * c12 + r22 * c22))
    if k.plain:
        return X
    # the columns of Y = A1^T X, then M = Y A4^T row by row
    (x00, x01, x02), (x10, x11, x12), (x20, x21, x22) = X
    y0, y1, y2 = (_mv(k.A1T, (x00, x10, x20)), _mv(k.A1T, (x01, x11, x21)),
                  _mv(k.A1T, (x02, x12, x22)))
    return (_row(y0[0], y1[0], y2[0], k.A4T), _row(y0[1], y1[1], y2[1], k.A4T),
            _row(y0[2], y1[2], y2[2], k.A4T))


def _row(x0: Any, x1: Any, x2: Any, m: Any) -> tuple[Any, Any, Any]:
    """The row vector (x0, x1, x2) times a row-major 9-tuple."""
    return (x0 * m[0] + x1 * m[3] + x2 * m[6], x0 * m[1] + x1 * m[4] + x2 * m[7],
            x0 * m[2] + x1 * m[5] + x2 * m[8])


def solve_head(k: HeadConstants, R: Any, omega_b_b: Any, Rc: Any, omega_c_w: Any,
               xp: Numerics) -> HeadSolution:
    """The joints holding the camera at R_WC = ``Rc`` turning at ``omega_c_w`` (in W).

    Args:
        k: the head's constants.
        R: R_WB as rows of components.
        omega_b_b: the body rate in B [rad/s].
        Rc: R_WC as rows (:func:`target_attitude`).
        omega_c_w: the camera's angular velocity in W [rad/s].
        xp: the numerics.

    Returns:
        A :class:`HeadSolution` (``heading`` 1: the caller sets it).
    """
    M = _m(k, R, Rc)
    if k.euler:
        (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = M
        if k.euler == "zxy":  # M = Rz(q1) Rx(q2) Ry(q3); t = M e_y
            cb = xp.sqrt(m01 * m01 + m11 * m11)
            q1, q2, q3 = xp.atan2(-m01, m11), xp.atan2(m21, cb), xp.atan2(-m20, m22)
            c1, s1, t = m11 / xp.where(cb == 0.0, 1.0, cb), -m01 / xp.where(cb == 0.0, 1.0,
                                                                          cb), (m01, m11, m21)
        else:  # "zyx": M = Rz(q1) Ry(q2) Rx(q3); t = M e_x
            cb = xp.sqrt(m00 * m00 + m10 * m10)
            q1, q2, q3 = xp.atan2(m10, m00), xp.atan2(-m20, cb), xp.atan2(m21, m22)
            c1, s1, t = m00 / xp.where(cb == 0.0, 1.0, cb), m10 / xp.where(cb == 0.0, 1.0,
                                                                         cb), (m00, m10, m20)
        gamma2 = 0.0
    else:
        t = _mrv(M, k.a3)
        c0, n, gamma2 = two_cones(k.a, k.b, dot(k.a, t), k.bu)
        gamma = xp.sqrt(xp.where(gamma2 > 0.0, gamma2, 0.0))
        p = _branch(k, (c0[0] + gamma * n[0], c0[1] + gamma * n[1], c0[2] + gamma * n[2]), t,
                    M, xp)
        q = _branch(k, (c0[0] - gamma * n[0], c0[1] - gamma * n[1], c0[2] - gamma * n[2]), t,
                    M, xp)
        first = xp.abs(p[1]) <= xp.abs(q[1])
        q1, q2, q3 = xp.where(first, p[0], q[0]), xp.where(first, p[1], q[1]), xp.where(
            first, p[2], q[2])
        c1, s1 = xp.where(first, p[3], q[3]), xp.where(first, p[4], q[4])
    # rates, in joint 1's parent frame: a1, a2 = Rot(a1, q1) b, a3 = t; Cramer's rule on
    # [a1 a2 a3] rates = A1^T (R^T omega_C - omega_B)
    e0, e1, e2 = _mtv(R, omega_c_w)
    wx, wy, wz = omega_b_b
    h0, h1, h2 = e0 - wx, e1 - wy, e2 - wz
    if not k.plain:
        h0, h1, h2 = _mv(k.A1T, (h0, h1, h2))
    a0, a1, a2 = k.a
    b0, b1, b2 = _rot(k.a, c1, s1, k.b)
    t0, t1, t2 = t
    x0, x1, x2 = b1 * t2 - b2 * t1, b2 * t0 - b0 * t2, b0 * t1 - b1 * t0  # a2 x a3
    det = a0 * x0 + a1 * x1 + a2 * x2
    ds = xp.where(det == 0.0, 1.0, det)
    y0, y1, y2 = h1 * t2 - h2 * t1, h2 * t0 - h0 * t2, h0 * t1 - h1 * t0  # rhs x a3
    z0, z1, z2 = b1 * h2 - b2 * h1, b2 * h0 - b0 * h2, b0 * h1 - b1 * h0  # a2 x rhs
    rates = ((h0 * x0 + h1 * x1 + h2 * x2) / ds, (a0 * y0 + a1 * y1 + a2 * y2) / ds,
             (a0 * z0 + a1 * z1 + a2 * z2) / ds)
    l0, l1, l2 = a1 * t2 - a2 * t1, a2 * t0 - a0 * t2, a0 * t1 - a1 * t0  # a1 x t
    lock = xp.sqrt(l0 * l0 + l1 * l1 + l2 * l2)
    return HeadSolution((q1, q2, q3), rates, lock, det, 1.0, gamma2 >= -1e-9)


def refused(sol: HeadSolution, heading: Any, given: Any, xp: Numerics) -> Any:
    """True where a state's solve is refused (module docstring, "Gimbal lock").

    |lock| or |det| below :data:`HEAD_LOCK_TOL`, a heading measure below it, or an attitude
    out of reach; never where ``given`` (the state's gimbal fields are the joints' own).
    ``sol``: :func:`solve_head`'s; ``heading``: :func:`target_attitude`'s measure.
    """
    bad = ((xp.abs(sol.lock) < HEAD_LOCK_TOL) | (xp.abs(sol.det) < HEAD_LOCK_TOL)
           | (heading < HEAD_LOCK_TOL))
    return xp.where(given, False, xp.where(sol.reach, bad, True))
