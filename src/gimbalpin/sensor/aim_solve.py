"""The pointing solve: the two gimbal joint angles that put a world target on the optical axis.

With the body's pose given, the configuration core fixes S (levelled in follow and lock mode,
rigid on the body in none mode), and the optical frame O depends on the two gimbal joint angles
alone::

    W_M_O(theta_1, theta_2) = W_M_1 Rot(a_1, theta_1) M_12 Rot(a_2, theta_2) M_2O

(joint 1 the outer gimbal joint, nearer S: gimbal_yaw on every rig a config describes so far;
M_12 and M_2O the model's fixed placements, with mount offsets and rotations and held joints).
The target p_t_w is on the optical axis when its O coordinates P = R_wo^T (p_t_w - p_o_w) have
X = Y = 0 and Z > 0: two equations in the two angles, solved in two steps.

1. **Seed, closed form** (Paden and Kahan's subproblem 2,
   :mod:`gimbalpin.configuration.subproblems`, the stabilizer's too). Ignoring the offsets
   between the joint axes and the optical centre, turning the optical axis z_O onto the target's
   direction u (both in W, at a reference configuration) is exp(w_1 d_1) exp(w_2 d_2) z_O = u, with
   w_1, w_2 the joints' world axes there and d the angle changes: c = exp(w_2 d_2) z_O =
   exp(-w_1 d_1) u lies on a cone about each axis, c = alpha w_1 + beta w_2 + gamma (w_1 x w_2)
   with gamma = +-sqrt(...): the gimbal's two ways to a target, (alpha, beta) and
   (alpha +- pi, pi - beta) on a yaw-pitch gimbal.
2. **Newton on the exact equations**, from each seed (and from the previous command along a
   track): theta <- theta - A^-1 (X, Y), where A is the 2x2 of dP_xy/dtheta from Pinocchio's
   frame Jacobian of O (a joint k with LOCAL column [v_k; w_k] gives dP/dtheta_k =
   -(v_k + w_k x P)), each step limited to :data:`NEWTON_MAX_STEP`, until a step is below
   :data:`NEWTON_STEP_TOL` (or, below 1e-10 rad, stops shrinking: round-off where A is
   ill-conditioned). Convergence is quadratic (the seed's error is of the order of the
   offsets over the range). Measured on the general rigs of the tests in every mode, 2592 aims
   at targets 1-100 m away: 1 iteration (2 in 3% of them) where the optical centre is on the
   gimbal's axes (the seed is then exact), 3-9 with the tests' mount offset and rotation; the
   target then on the axis within 1e-12 (relative), by the reference path.

Solutions behind the camera (Z <= 0) are dropped; each solution's 2 pi representatives within
the joint limits are candidates (lock mode: only the joint angle in [-pi, pi], as the core wraps
it). A single aim prefers the upright image (|pitch joint| <= 90 deg), then the smallest angles;
along a track, the candidate nearest the previous command (so passing over the target pitches
through the nadir instead of flipping the yaw, where the limits allow it).

**Singularity**: a target straight along the outer (yaw) axis leaves the yaw undefined. The
measure is sin of the angle between that axis and the line from its origin to the target, and
at the solution |det A| / Z^2 (the same number on an ideal gimbal); below
:data:`AIM_SINGULARITY_TOL` = 1e-6 (5.7e-5 deg) a :class:`~gimbalpin.errors.SingularityError`
is raised. Near it the angles are exact and the rates large but finite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..configuration import LIMIT_TOL
from ..configuration.levelling import LevelSolution
from ..configuration.subproblems import angle_about, two_cones
from ..conventions import STATE_FIELDS
from ..errors import InvalidInputError, JointLimitError, SingularityError
from ..motion.gimbal import GimbalChain
from ..motion.soa import cross, solve2
from ..numerics import SCALAR
from ..state import State

if TYPE_CHECKING:
    from ..motion.engine import Rig

__all__ = ["AIM_SINGULARITY_TOL", "NEWTON_MAX_STEP", "NEWTON_STEP_TOL", "Base", "Pointing",
           "base_of", "placement", "solve_pointing"]

#: Smallest accepted sin(angle between the outer (yaw) axis and the target's direction).
AIM_SINGULARITY_TOL = 1e-6
#: Newton stops when a step is below this [rad].
NEWTON_STEP_TOL = 1e-14
#: Largest Newton step [rad] (each joint).
NEWTON_MAX_STEP = 0.5
_MAX_ITER = 40
_STALL = 1e-10  # [rad]: a step this small that stops shrinking is round-off
_TWO_PI = 2.0 * math.pi
_UPRIGHT = 0.5 * math.pi + 1e-12


@dataclass(frozen=True)
class Base:
    """What the aim needs of the body at one state, solved once (one levelling per attitude).

    Attributes:
        p_b_w: (x, y, z) the body's position in W [m].
        R_wb: R_WB as rows of floats.
        level: the stabilizer's levelling solution (None in ``none`` mode).
        stabilizer: the stabilizer joints' (roll, pitch) angles [rad].
        lock_yaw: the state's held heading (None: the config's).
    """

    p_b_w: tuple[float, float, float]
    R_wb: Any
    level: LevelSolution | None
    stabilizer: tuple[float, float]
    lock_yaw: float | None


def base_of(rig: Rig, state: State) -> Base:
    """The state's :class:`Base`: the body pose and the core's stabilizer (gimbal ignored).

    Raises:
        SingularityError: at the stabilizer's singularity (``kind="stabilizer"``).
    """
    solver = rig.engine.solver
    R = state.R_wb.tolist()
    lev = solver.level(R, state.omega_b_b.tolist(), SCALAR)
    j = solver.gimbal(lev, 0.0, 0.0, 0.0, 0.0, state.lock_yaw, SCALAR, limits="ignore")
    return Base(tuple(state.p_b_w.tolist()), R, lev, (j.angles[0], j.angles[1]),
                state.lock_yaw)


def placement(chain: GimbalChain, base: Base, theta: Any) -> tuple[np.ndarray, ...]:
    """(R_wo, p_o_w, J (6, 2)): O at the gimbal joint angles ``theta``, the gimbal's columns."""
    R, p, J = chain.frame_jacobian(base.p_b_w, base.R_wb, base.stabilizer, theta)
    return R, p, J[:, chain.iv]


@dataclass(frozen=True)
class Pointing:
    """The solve's answer: joint angles [rad] (not the state file's, in lock mode).

    Attributes:
        joint_yaw, joint_pitch: the chosen gimbal joint angles [rad].
        reachable: within the joint limits (False only with ``clamp``: then clamped to them).
        alternative: the other solution's joint angles within the limits, or None.
        iterations: Newton iterations of the chosen solution.
    """

    joint_yaw: float
    joint_pitch: float
    reachable: bool
    alternative: tuple[float, float] | None
    iterations: int


def _seeds(w1: np.ndarray, w2: np.ndarray, p: np.ndarray, q: np.ndarray
           ) -> list[tuple[float, float]]:
    """Subproblem 2: (d1, d2) with exp(w1 d1) exp(w2 d2) p = q (unit vectors, module docstring).

    c = exp(w2 d2) p = exp(-w1 d1) q lies on the cone about w1 through q and about w2 through
    p; each c gives d1 (subproblem 1 about w1, c onto q) and d2 (about w2, p onto c).
    """
    a, b = tuple(w1.tolist()), tuple(w2.tolist())
    pp, qq = tuple(p.tolist()), tuple(q.tolist())
    c0, n, g2 = two_cones(a, b, float(w1 @ q), float(w2 @ p))
    out = []
    for gamma in {math.sqrt(max(g2, 0.0)), -math.sqrt(max(g2, 0.0))}:
        c = (c0[0] + gamma * n[0], c0[1] + gamma * n[1], c0[2] + gamma * n[2])
        out.append((angle_about(a, c, qq, SCALAR)[0], angle_about(b, pp, c, SCALAR)[0]))
    return out


def _newton(chain: GimbalChain, base: Base, t: np.ndarray, theta: np.ndarray
            ) -> tuple[np.ndarray, float, int] | None:
    """Newton from ``theta``: (joint angles, Z of the target in O, iterations), or None."""
    theta = np.array(theta, dtype=float)
    last = math.inf
    for it in range(1, _MAX_ITER + 1):
        R, p, J = placement(chain, base, theta)
        P = R.T @ (t - p)
        A = -(J[:3] + cross(J[3:], P))[:2]
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        if det == 0.0 or not math.isfinite(det):
            return None
        step = -np.array(solve2(A, P[:2]))
        size = float(np.max(np.abs(step)))
        if size > NEWTON_MAX_STEP:
            step *= NEWTON_MAX_STEP / size
        theta += step
        # done: a step below the tolerance, or one that no longer shrinks at round-off level
        # (an ill-conditioned A floors the step above NEWTON_STEP_TOL)
        if size <= NEWTON_STEP_TOL or (size < _STALL and size > 0.5 * last):
            return theta, float(P[2]), it
        last = size
    return None


def _shifts(x: float, lo: float, hi: float, near: float) -> list[float]:
    """The 2 pi shifts of x within [lo, hi], else the one nearest inside (or nearest ``near``)."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return [x - _TWO_PI * round((x - near) / _TWO_PI)]
    first, last = math.ceil((lo - LIMIT_TOL - x) / _TWO_PI), math.floor((hi + LIMIT_TOL - x)
                                                                        / _TWO_PI)
    if first <= last:
        return [x + _TWO_PI * k for k in range(first, last + 1)]
    below, above = x + _TWO_PI * last, x + _TWO_PI * first  # on each side of the range
    return [below if lo - below < above - hi else above]


def _representatives(chain: GimbalChain, sol: np.ndarray, previous: tuple[float, float] | None
                     ) -> list[tuple[float, float]]:
    """The solution's 2 pi shifts worth comparing (lock mode: the yaw joint in [-pi, pi])."""
    near = (0.0, 0.0) if previous is None else previous
    y = float(sol[0])
    if chain.lock:
        yaws = [y - _TWO_PI * round(y / _TWO_PI)]
    else:
        yaws = _shifts(y, *chain.limits[0], near[0])
    pitches = _shifts(float(sol[1]), *chain.limits[1], near[1])
    return [(a, b) for a in yaws for b in pitches]


def _excess(chain: GimbalChain, c: tuple[float, float]) -> float:
    return sum(max(0.0, lo - x, x - hi) for x, (lo, hi) in zip(c, chain.limits, strict=True))


def _preference(c: tuple[float, float], previous: tuple[float, float] | None) -> tuple[Any, ...]:
    if previous is not None:
        return (math.hypot(c[0] - previous[0], c[1] - previous[1]),)
    return (abs(c[1]) > _UPRIGHT, abs(c[0]) + abs(c[1]))


def solve_pointing(rig: Rig, state: State, target_w: np.ndarray,
                   previous: tuple[float, float] | None = None, clamp: bool = False,
                   base: Base | None = None) -> Pointing:
    """The gimbal joint angles that put ``target_w`` on the optical axis (module docstring).

    Args:
        rig: the rig (its mode, limits and geometry).
        state: the body's pose (its gimbal angles and rates are ignored).
        target_w: (3,) the target in W [m].
        previous: the previous command's (yaw, pitch) *joint* angles [rad] along a track: the
            nearest candidate is taken; None: the upright image, then the smallest angles.
        clamp: a target out of the joints' reach gives the least-violating solution clamped to
            the limits (``reachable`` False) instead of an error.
        base: the state's :func:`base_of`, if the caller has it.

    Raises:
        SingularityError: the target straight along the outer (yaw) axis, or the stabilizer's
            singularity.
        JointLimitError: no solution within the joint limits (without ``clamp``).
        InvalidInputError: the target at the optical centre, or beyond the gimbal's reach
            (no angles put it on the axis, e.g. a mount tilting the axis out of the pitch
            plane).
    """
    chain = rig.engine.gimbal
    base = base_of(rig, state) if base is None else base
    t = np.asarray(target_w, dtype=float)
    ref = np.array(chain.mid if previous is None else previous, dtype=float)
    R, p, J = placement(chain, base, ref)
    line = t - chain.outer_origin()
    dist = float(np.linalg.norm(t - p))
    if dist < 1e-9 or np.linalg.norm(line) < 1e-9:
        raise InvalidInputError("target.position", "a point away from the camera's optical "
                                "centre and the gimbal's axes", f"{t.tolist()}")
    w_yaw, w_pitch = R @ J[3:, 0], R @ J[3:, 1]  # the joints' world axes (unit)
    w1, w2 = (w_yaw, w_pitch) if chain.yaw_outer else (w_pitch, w_yaw)
    sin_axis = float(np.linalg.norm(cross(w1, line / np.linalg.norm(line))))
    if sin_axis < AIM_SINGULARITY_TOL:
        raise SingularityError(
            "the aim", sin_axis, AIM_SINGULARITY_TOL,
            "the target lies straight along the gimbal's yaw axis (e.g. straight below a level "
            "gimbal), where the yaw angle is undefined; move the target or the vehicle",
            kind="aim")
    starts = [ref] if previous is not None else []
    for d1, d2 in _seeds(w1, w2, R[:, 2], (t - p) / dist):
        d = (d1, d2) if chain.yaw_outer else (d2, d1)
        starts.append(ref + np.array(d))
    solutions: list[tuple[np.ndarray, int]] = []
    for start in starts:
        found = _newton(chain, base, t, start)
        if found is None or found[1] <= 0.0:
            continue
        sol, _, it = found
        if not any(np.all(np.abs(np.remainder(sol - s + math.pi, _TWO_PI) - math.pi) < 1e-9)
                   for s, _ in solutions):
            solutions.append((sol, it))
    if not solutions:
        raise InvalidInputError("target.position", "a point the gimbal's two axes can turn the "
                                "optical axis onto", f"{t.tolist()} (no joint angles put it on "
                                "the axis in front of the camera)")
    cands = [(c, k, it) for k, (s, it) in enumerate(solutions)
             for c in _representatives(chain, s, previous)]
    inside = [x for x in cands if _excess(chain, x[0]) <= LIMIT_TOL]
    if inside:
        best = min(inside, key=lambda x: _preference(x[0], previous))
        reachable = True
    else:
        best = min(cands, key=lambda x: (_excess(chain, x[0]), _preference(x[0], previous)))
        if not clamp:
            _refuse(chain, best[0], t, solutions)
        reachable = False
    others = [x for x in inside if x[1] != best[1]]
    alt = min(others, key=lambda x: _preference(x[0], previous))[0] if others else None
    angles = best[0]
    if not reachable:
        angles = tuple(min(max(x, lo), hi) for x, (lo, hi) in zip(angles, chain.limits,
                                                                   strict=True))
    return Pointing(float(angles[0]), float(angles[1]), reachable, alt, best[2])


def _refuse(chain: GimbalChain, c: tuple[float, float], t: np.ndarray,
            solutions: list[tuple[np.ndarray, int]]) -> None:
    """Raise the JointLimitError of the least-violating candidate ``c``."""
    k = 0 if _excess(chain, (c[0], chain.mid[1])) > 0 else 1
    role = ("gimbal_yaw", "gimbal_pitch")[k]
    lo, hi = chain.limits[k]
    shown = ", ".join(f"({s[0]:.4g}, {s[1]:.4g})" for s, _ in solutions)
    note = (f": aiming at {np.round(t, 4).tolist()} needs the joints' (yaw, pitch) at one of "
            f"{shown} rad (or 2 pi away), none within the limits; the target is out of the "
            "gimbal's reach from this state")
    raise JointLimitError(STATE_FIELDS[role], chain.joint_names[k], c[k], lo, hi, note)
