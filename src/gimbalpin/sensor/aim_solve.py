"""The pointing solve: the two gimbal joint angles that put a world target on the optical axis.

With the body's pose given, the configuration core fixes S (levelled in follow and lock mode,
rigid on the body in none mode), and the optical frame O depends on the two gimbal joint angles
alone::

    W_M_O(theta_1, theta_2) = W_M_1 Rot(a_1, theta_1) M_12 Rot(a_2, theta_2) M_2O

(joint 1 the outer gimbal joint, nearer S: gimbal_yaw on every rig a config describes so far;
M_12 and M_2O the model's fixed placements, with mount offsets and rotations and held joints).
The target p_t_w is on the optical axis when its O coordinates P = R_wo^T (p_t_w - p_o_w) have
X = Y = 0 and Z > 0: two equations in the two angles, solved in two steps.

1. **Seed, closed form** (Paden and Kahan's subproblem 2). Ignoring the offsets between the
   joint axes and the optical centre, turning the optical axis z_O onto the target's direction
   u (both in W, at a reference configuration) is exp(w_1 d_1) exp(w_2 d_2) z_O = u, with w_1,
   w_2 the joints' world axes there and d the angle changes: c = exp(w_2 d_2) z_O =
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
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..backend import SCALAR
from ..configuration import LIMIT_TOL, solver_for
from ..conventions import STATE_FIELDS
from ..errors import InvalidInputError, JointLimitError, SingularityError
from ..state import State, StateBatch

if TYPE_CHECKING:
    from ..model.rig import Rig

__all__ = ["AIM_SINGULARITY_TOL", "NEWTON_MAX_STEP", "NEWTON_STEP_TOL", "GimbalChain",
           "Pointing", "cross_columns", "gimbal_chain", "solve_pointing"]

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


class GimbalChain:
    """What the pointing solve reads from a rig once (module docstring).

    Attributes:
        joint_names: URDF names of (gimbal_yaw, gimbal_pitch).
        limits: ((lower, upper) of the yaw joint, of the pitch joint) [rad], infinite when the
            rig does not enforce them.
        yaw_outer: the yaw joint is the outer one (nearer S).
        lock: lock mode (the yaw joint angle is the core's wrapped one, in [-pi, pi]).
        iv: (idx_v of the yaw joint, of the pitch joint).
    """

    def __init__(self, rig: Rig) -> None:
        model = rig.model
        self.model, self.data = model, model.createData()
        self.fid = rig.frame_ids["optical_frame"]
        self.solver = solver_for(rig)
        yaw, pitch = rig.joints["gimbal_yaw"], rig.joints["gimbal_pitch"]
        self.joint_names = (yaw.name, pitch.name)
        self.iv = (yaw.idx_v, pitch.idx_v)
        self.yaw_outer = yaw.joint_id in list(model.supports[pitch.joint_id])
        self.outer_jid = yaw.joint_id if self.yaw_outer else pitch.joint_id
        urdf = ((yaw.lower, yaw.upper), (pitch.lower, pitch.upper))
        self.mid = tuple(0.5 * (lo + hi) for lo, hi in urdf)  # a seed inside the limits
        self.limits = urdf if rig.settings.enforce_limits else ((-math.inf, math.inf),) * 2
        self.lock = self.solver.mode == "lock"

    def placement(self, base: tuple[Any, ...], theta: Any) -> tuple[np.ndarray, ...]:
        """(R_wo (3, 3), p_o_w (3,), J (6, 2)) at the gimbal joint angles ``theta``.

        ``base`` = (p_b_w, R_wb rows, stabilizer angles) from :meth:`base`; J holds the LOCAL
        frame Jacobian columns of O for the (yaw, pitch) joints ([v; omega] in O per rad/s).
        """
        R, p, J = self.frame_jacobian(base, theta)
        return R, p, J[:, self.iv]

    def frame_jacobian(self, base: tuple[Any, ...], theta: Any) -> tuple[np.ndarray, ...]:
        """(R_wo, p_o_w, J (6, nv)): O's pose and its whole LOCAL frame Jacobian (Pinocchio)."""
        p, R, s0, s1 = base
        q, _ = self.solver.pack(p, R, None, None, (s0, s1, float(theta[0]), float(theta[1])),
                                None)
        q_arr = np.array(q)
        pin.computeJointJacobians(self.model, self.data, q_arr)
        M = pin.updateFramePlacement(self.model, self.data, self.fid)
        J = pin.getFrameJacobian(self.model, self.data, self.fid, pin.LOCAL)
        return M.rotation.copy(), M.translation.copy(), J

    def base(self, state: State) -> tuple[Any, ...]:
        """The state's body pose and the core's stabilizer angles (gimbal angles ignored).

        Raises:
            SingularityError: at the stabilizer's singularity.
        """
        R = state.R_wb.tolist()
        angles = self.joints(state, R, self.state_yaw(state, self.mid[0]), self.mid[1], 0.0,
                             0.0)[0]
        return state.p_b_w.tolist(), R, angles[0], angles[1]

    def state_yaw(self, state: State, joint_yaw: float) -> float:
        """The state's gimbal_yaw putting the yaw joint at ``joint_yaw`` (the core's inverse)."""
        if not self.lock:
            return float(joint_yaw)
        batch = StateBatch.from_states([state])
        return float(self.solver.yaw_for_joint(batch, np.array([joint_yaw]))[0])

    def joints(self, state: State, R: Any, yaw: float, pitch: float, yaw_rate: float,
               pitch_rate: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The core's role-joint (angles, rates) for the state's body with these gimbal fields."""
        angles, rates, _ = self.solver.joints(R, state.omega_b_b.tolist(), yaw, pitch, yaw_rate,
                                              pitch_rate, state.lock_yaw, SCALAR, None)
        return angles, rates


_CHAINS: weakref.WeakKeyDictionary[Any, GimbalChain] = weakref.WeakKeyDictionary()


def gimbal_chain(rig: Rig) -> GimbalChain:
    """The rig's :class:`GimbalChain` (made on first use, kept while the rig lives)."""
    chain = _CHAINS.get(rig)
    if chain is None:
        chain = _CHAINS[rig] = GimbalChain(rig)
    return chain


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


def cross_columns(W: np.ndarray, P: np.ndarray) -> np.ndarray:
    """(3, k): each column of W (3, k) crossed with P (3,) (numpy's cross is slow on these)."""
    return np.array([W[1] * P[2] - W[2] * P[1], W[2] * P[0] - W[0] * P[2],
                     W[0] * P[1] - W[1] * P[0]])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _angle(w: np.ndarray, u: np.ndarray, v: np.ndarray) -> float:
    """Subproblem 1: the angle about the unit axis w turning u onto v (their projections)."""
    up, vp = u - w * (w @ u), v - w * (w @ v)
    return math.atan2(float(w @ _cross(up, vp)), float(up @ vp))


def _seeds(w1: np.ndarray, w2: np.ndarray, p: np.ndarray, q: np.ndarray
           ) -> list[tuple[float, float]]:
    """Subproblem 2: (d1, d2) with exp(w1 d1) exp(w2 d2) p = q (unit vectors, module docstring)."""
    c12 = float(w1 @ w2)
    den = c12 * c12 - 1.0
    alpha = (c12 * float(w2 @ p) - float(w1 @ q)) / den
    beta = (c12 * float(w1 @ q) - float(w2 @ p)) / den
    n = _cross(w1, w2)
    g2 = (1.0 - alpha * alpha - beta * beta - 2.0 * alpha * beta * c12) / float(n @ n)
    out = []
    for gamma in {math.sqrt(max(g2, 0.0)), -math.sqrt(max(g2, 0.0))}:
        c = alpha * w1 + beta * w2 + gamma * n
        out.append((_angle(w1, c, q), _angle(w2, p, c)))
    return out


def _newton(chain: GimbalChain, base: tuple[Any, ...], t: np.ndarray, theta: np.ndarray
            ) -> tuple[np.ndarray, float, int] | None:
    """Newton from ``theta``: (joint angles, Z of the target in O, iterations), or None."""
    theta = np.array(theta, dtype=float)
    last = math.inf
    for it in range(1, _MAX_ITER + 1):
        R, p, J = chain.placement(base, theta)
        P = R.T @ (t - p)
        A = -(J[:3] + cross_columns(J[3:], P))[:2]
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        if det == 0.0 or not math.isfinite(det):
            return None
        step = -np.linalg.solve(A, P[:2])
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
                   base: tuple[Any, ...] | None = None) -> Pointing:
    """The gimbal joint angles that put ``target_w`` on the optical axis (module docstring).

    Args:
        rig: the rig (its mode, limits and geometry).
        state: the body's pose (its gimbal angles and rates are ignored).
        target_w: (3,) the target in W [m].
        previous: the previous command's (yaw, pitch) *joint* angles [rad] along a track: the
            nearest candidate is taken; None: the upright image, then the smallest angles.
        clamp: a target out of the joints' reach gives the least-violating solution clamped to
            the limits (``reachable`` False) instead of an error.
        base: the state's :meth:`GimbalChain.base`, if the caller has it.

    Raises:
        SingularityError: the target straight along the outer (yaw) axis, or the stabilizer's
            singularity.
        JointLimitError: no solution within the joint limits (without ``clamp``).
        InvalidInputError: the target at the optical centre, or beyond the gimbal's reach
            (no angles put it on the axis, e.g. a mount tilting the axis out of the pitch
            plane).
    """
    chain = gimbal_chain(rig)
    base = chain.base(state) if base is None else base
    t = np.asarray(target_w, dtype=float)
    ref = np.array(chain.mid if previous is None else previous, dtype=float)
    R, p, J = chain.placement(base, ref)
    oMi = chain.data.oMi[chain.outer_jid]
    line = t - oMi.translation
    dist = float(np.linalg.norm(t - p))
    if dist < 1e-9 or np.linalg.norm(line) < 1e-9:
        raise InvalidInputError("target.position", "a point away from the camera's optical "
                                "centre and the gimbal's axes", f"{t.tolist()}")
    w_yaw, w_pitch = R @ J[3:, 0], R @ J[3:, 1]  # the joints' world axes (unit)
    w1, w2 = (w_yaw, w_pitch) if chain.yaw_outer else (w_pitch, w_yaw)
    sin_axis = float(np.linalg.norm(_cross(w1, line / np.linalg.norm(line))))
    if sin_axis < AIM_SINGULARITY_TOL:
        raise SingularityError(
            "the aim", sin_axis, AIM_SINGULARITY_TOL,
            "the target lies straight along the gimbal's yaw axis (e.g. straight below a level "
            "gimbal), where the yaw angle is undefined; move the target or the vehicle")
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
