"""Aim: the gimbal angles and rates that put a world target on the optical axis and keep it there.

:func:`aim` answers in the state file's meaning for the rig's mode (follow and none: the
angles relative to S; lock: the yaw measured from the held heading), so that its answer pasted
into a state file (or ``state.replace(...)``) reproduces the aim through every path.

* **Angles**: :mod:`.aim_solve` (exact: a closed-form seed polished by Newton on Pinocchio's
  frame Jacobian of O), then lock mode's yaw from the joint angle by the core's inverse
  (:meth:`~gimbalpin.configuration.ConfigurationSolver.state_yaw`). The stabilizer is solved
  once per aim (:func:`~gimbalpin.sensor.aim_solve.base_of`); every later step reuses it.
* **Rates**: the target's velocity relative to O, in O (``point_velocity(motion, target,
  target_velocity, frame="optical")``), is affine in the two state rates: Pdot = Pdot_0 + A s,
  where Pdot_0 is its value at the aimed angles with zero gimbal rates (O's twist there is
  Pinocchio's LOCAL frame Jacobian of O times the core's v), and A = -[v_k + w_k x P]_k D: the
  Jacobian's columns [v_k; w_k] for the two joints times D, the joint rates per unit state
  rate (the core's ``rate_gain``: the identity, except lock mode's yaw joint). Zeroing Pdot's
  two components across the axis (X, Y) is two linear equations in s; the target's image is
  then still (xdot = Xdot / Z = 0 on the axis). Their conditioning |det A| / Z^2 is the sine of the
  angle between the yaw axis and the line of sight on an ideal gimbal; below
  :data:`AIM_SINGULARITY_TOL` the aim is refused.
* **Verification**: the aimed state's (q, v), packed by the core from the same solve, goes
  through the reference path's kinematics
  (:func:`gimbalpin.motion.kinematics.reference_motion`: ``forwardKinematics`` and
  ``getFrameVelocity``, sharing neither the Jacobian nor Newton); the target's off-axis
  distance and cross-axis velocity are reported (``axis_error``, ``cross_axis_velocity``,
  each scaled by max(1, |.|)) and an aim beyond :data:`AIM_TOL` = 1e-9 raises :class:`AimError` (a
bug, never expected).
Frames: the target's position and velocity are in W [m, m/s]; the angles [rad] and rates
[rad/s] are the gimbal's (state file's ``gimbal`` block).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..checks.costs import MAX_TARGET_DISTANCE
from ..checks.results import ensure_finite
from ..checks.values import as_vector
from ..errors import AimError, InvalidInputError, SingularityError
from ..motion.kinematics import CameraMotion, _checked, reference_motion
from ..motion.points import point_position, point_velocity
from ..motion.soa import cross, solve2
from ..numerics import SCALAR
from ..state import State
from .aim_solve import AIM_SINGULARITY_TOL, Base, base_of, solve_pointing

if TYPE_CHECKING:
    from ..motion.engine import Rig

__all__ = ["AIM_SINGULARITY_TOL", "AIM_TOL", "AimError", "AimResult", "aim"]

#: The aimed target must be on the axis, and its velocity along it, to this (scaled).
AIM_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class AimResult:
    """An aim (module docstring).

    Attributes:
        state: the given state with the aimed gimbal fields (state-file meaning for the mode).
        motion: the reference path's :class:`~gimbalpin.motion.kinematics.CameraMotion` there.
        target_w: (3,) the target in W [m]; target_velocity_w: (3,) its velocity in W [m/s].
        joint_yaw, joint_pitch: the gimbal joints' angles [rad] (= the state's, except lock
            mode's yaw); joint_yaw_rate, joint_pitch_rate: their rates [rad/s].
        reachable: False only for ``aim(..., clamp=True)`` beyond the limits: the angles are
            then clamped to them and the rates zero.
        alternative: the other solution's (yaw, pitch) joint angles within the limits, or None.
        range: the target's depth Z in O [m].
        axis_error: |(X, Y)| of the target in O over max(1, |P|) (reference path).
        cross_axis_velocity: |(Xdot, Ydot)| of its velocity in O over max(1, |Pdot|).
        conditioning: |det A| / Z^2 of the rates' 2x2 system (module docstring).
        iterations: Newton iterations of the angles.
    """

    state: State
    motion: CameraMotion
    target_w: np.ndarray
    target_velocity_w: np.ndarray
    joint_yaw: float
    joint_pitch: float
    joint_yaw_rate: float
    joint_pitch_rate: float
    reachable: bool
    alternative: tuple[float, float] | None
    range: float
    axis_error: float
    cross_axis_velocity: float
    conditioning: float
    iterations: int

    @property
    def gimbal_yaw(self) -> float:
        """The state file's gimbal.yaw [rad] (lock mode: from the held heading)."""
        return self.state.gimbal_yaw

    @property
    def gimbal_pitch(self) -> float:
        """The state file's gimbal.pitch [rad]."""
        return self.state.gimbal_pitch

    @property
    def gimbal_yaw_rate(self) -> float:
        """The state file's gimbal.yaw_rate [rad/s]."""
        return self.state.gimbal_yaw_rate

    @property
    def gimbal_pitch_rate(self) -> float:
        """The state file's gimbal.pitch_rate [rad/s]."""
        return self.state.gimbal_pitch_rate

    def gimbal_dict(self) -> dict[str, float]:
        """The state file's ``gimbal`` block of the aim (with ``lock_yaw`` if the state had it)."""
        out = {"yaw": self.gimbal_yaw, "pitch": self.gimbal_pitch,
               "yaw_rate": self.gimbal_yaw_rate, "pitch_rate": self.gimbal_pitch_rate}
        if self.state.lock_yaw is not None:
            out["lock_yaw"] = self.state.lock_yaw
        return out


def aim(rig: Rig, state: State, target_w: Any, target_velocity_w: Any = None, *,
        previous: AimResult | tuple[float, float] | None = None,
        clamp: bool = False) -> AimResult:
    """The gimbal angles and rates that hold a world target on the optical axis (module doc).

    Args:
        rig: the rig (any config; its stabilizer mode, lock heading and limits are respected).
        state: the body's pose and velocity (W_p_B, R_WB, W_v_B, B_omega_B) and, in lock mode,
            the held heading; its gimbal angles and rates are ignored.
        target_w: (3,) the target W_p_t [m].
        target_velocity_w: (3,) its velocity relative to W, in W [m/s]; None: static.
        previous: along a track, the previous aim (or its (yaw, pitch) *joint* angles [rad]):
            the solution nearest it is taken; None: the upright image (|pitch| <= 90 deg).
        clamp: beyond the joint limits, clamp (``reachable`` False, rates zero) instead of
            raising.

    Returns:
        An :class:`AimResult`: ``result.state`` is ``state`` with the aimed gimbal fields.

    Raises:
        SingularityError: the target straight along the yaw axis (threshold
            :data:`AIM_SINGULARITY_TOL`, ``kind="aim"``), or the stabilizer's singularity
            (``kind="stabilizer"``).
        JointLimitError: the target out of the joints' reach (without ``clamp``).
        InvalidInputError: a malformed target, previous aim or state, or a target the gimbal
            cannot turn its axis onto.
    """
    _checked(rig, state)
    t = as_vector(target_w, "target.position")
    v = np.zeros(3) if target_velocity_w is None else as_vector(target_velocity_w,
                                                                "target.velocity")
    if not math.hypot(*(a - b for a, b in zip(t.tolist(), state.p_b_w.tolist(),
                                              strict=True))) <= MAX_TARGET_DISTANCE:  # issue 22
        raise InvalidInputError("target.position", f"a target within {MAX_TARGET_DISTANCE:g} m "
                                "of the body (gimbalpin.checks.costs)", f"{t.tolist()}")
    prev = _previous(previous)
    solver = rig.engine.solver
    base = base_of(rig, state)  # the one levelling solve of this aim
    pointing = solve_pointing(rig, state, t, prev, clamp, base)
    yaw = float(solver.state_yaw(base.level, pointing.joint_yaw, base.lock_yaw, SCALAR))
    rates, cond = ((0.0, 0.0), math.nan)
    if pointing.reachable:
        rates, cond = _rates(rig, base, state, (pointing.joint_yaw, pointing.joint_pitch), t, v)
        ensure_finite({"gimbal.yaw_rate": rates[0], "gimbal.pitch_rate": rates[1]},  # issue 22
                      {"target.velocity": v, "body.linear_velocity": state.v_b_w,
                       "body.angular_velocity": state.omega_b_b}, "the aim's rates")
    final = state.replace(gimbal_yaw=yaw, gimbal_pitch=pointing.joint_pitch,
                          gimbal_yaw_rate=rates[0], gimbal_pitch_rate=rates[1])
    joints = solver.gimbal(base.level, yaw, pointing.joint_pitch, rates[0], rates[1],
                           base.lock_yaw, SCALAR, limits="ignore" if clamp else None)
    q, qd = solver.pack(base.p_b_w, base.R_wb, final.v_b_w.tolist(),
                        final.omega_b_b.tolist(), joints.angles, joints.rates)
    m = reference_motion(rig, np.array(q), np.array(qd))  # the verification
    P = point_position(m, t, "optical")
    Pd = point_velocity(m, t, v, "optical")
    axis_error = math.hypot(P[0], P[1]) / max(1.0, float(np.linalg.norm(P)))
    cross = math.hypot(Pd[0], Pd[1]) / max(1.0, float(np.linalg.norm(Pd)))
    if pointing.reachable and not (axis_error <= AIM_TOL and cross <= AIM_TOL and P[2] > 0):
        raise AimError(f"the aim at {t.tolist()} failed its verification through "
                       f"camera_motion: off-axis {axis_error:.3g}, cross-axis velocity "
                       f"{cross:.3g} (tolerance {AIM_TOL:g}); please report it")
    joint_rates = joints.rates
    return AimResult(
        state=final, motion=m, target_w=t, target_velocity_w=v,
        joint_yaw=pointing.joint_yaw, joint_pitch=pointing.joint_pitch,
        joint_yaw_rate=float(joint_rates[2]), joint_pitch_rate=float(joint_rates[3]),
        reachable=pointing.reachable, alternative=pointing.alternative, range=float(P[2]),
        axis_error=axis_error, cross_axis_velocity=cross, conditioning=cond,
        iterations=pointing.iterations)


def _previous(previous: Any) -> tuple[float, float] | None:
    """The previous command's (yaw, pitch) joint angles, or None; refusing what is neither."""
    if previous is None:
        return None
    if isinstance(previous, AimResult):
        return previous.joint_yaw, previous.joint_pitch
    try:
        a = as_vector(previous, "previous", 2)
    except InvalidInputError:
        raise InvalidInputError("previous", "an AimResult or the (yaw, pitch) joint angles "
                                "[rad] of the previous command", repr(previous)) from None
    return float(a[0]), float(a[1])


def _rates(rig: Rig, base: Base, state: State, joints: tuple[float, float], t: np.ndarray,
           v: np.ndarray) -> tuple[tuple[float, float], float]:
    """The state rates zeroing the target's cross-axis velocity in O (module docstring).

    O's twist at zero gimbal rates is Pinocchio's LOCAL frame Jacobian times the core's v
    (the body's motion and the stabilizer's rates, lock mode's yaw joint rate included); the
    joint rates per unit state rate are the core's ``rate_gain``. The result is then verified
    by :func:`aim` through the reference path, which shares neither.
    """
    solver, chain = rig.engine.solver, rig.engine.gimbal
    R_wo, p_o, J = chain.frame_jacobian(base.p_b_w, base.R_wb, base.stabilizer, joints)
    P = R_wo.T @ (t - p_o)
    yaw = solver.state_yaw(base.level, joints[0], base.lock_yaw, SCALAR)
    j0 = solver.gimbal(base.level, yaw, joints[1], 0.0, 0.0, base.lock_yaw, SCALAR,
                       limits="ignore")
    _, v0 = solver.pack(base.p_b_w, base.R_wb, state.v_b_w.tolist(), state.omega_b_b.tolist(),
                        j0.angles, j0.rates)
    twist = J @ np.array(v0)  # [v; omega] of O in O, gimbal rates zero
    Pd0 = R_wo.T @ v - twist[:3] - cross(twist[3:], P)
    Jg = J[:, chain.iv]
    A = -(Jg[:3] + cross(Jg[3:], P))[:2] * np.array(solver.rate_gain)  # dPdot_xy / d(state rates)
    cond = abs(A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) / float(P[2] * P[2])
    if cond < AIM_SINGULARITY_TOL:
        raise SingularityError(
            "the aim's rates", cond, AIM_SINGULARITY_TOL,
            "the target lies (almost) straight along the gimbal's yaw axis, where the yaw is "
            "undefined; move the target or the vehicle", kind="aim")
    return solve2(A, -Pd0[:2]), cond
