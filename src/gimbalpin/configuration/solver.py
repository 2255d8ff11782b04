"""The configuration core: states in, the rig's joint angles and rates (Pinocchio q, v) out.

One :class:`ConfigurationSolver` per rig (:func:`solver_for` keeps it, keyed by the rig) holds
what does not depend on the state: the levelling constants, the mode, the lock constants, the
limits and the q/v layout. For every state it gives the four role joints' angles and rates:

* ``follow`` (the note): the stabilizer levels S keeping the body's yaw
  (:mod:`.levelling`); the gimbal joints are the state's ``gimbal_yaw``, ``gimbal_pitch``.
* ``lock``: S levelled as in follow, and the gimbal yaw *joint* turned so that its link heads
  ``lock_yaw + gimbal_yaw`` in the world (``lock_yaw`` the state's, else the config's); its
  rate makes up S's own yaw rate, so the link turns at ``gimbal_yaw_rate`` in the world.
* ``none``: no stabilizer (its joints held at zero, S rigid on the body, as on an FPV drone).

Then the limits (the gimbal joints' URDF limits, when the rig enforces them) and the
singularity (a levelling margin or determinant below :data:`STABILIZER_SINGULARITY_TOL`) are
checked, and q, v are packed only where a path needs them::

    q = [p_b_w (3), quaternion x y z w of R_wb (4), joint values by joint index]  [m, -, rad]
    v = [R_wb^T v_b_w (3, B axes!), omega_b_b (3), joint rates]                  [m/s, rad/s]

(Pinocchio's free-flyer layout; joints the rig does not use keep their held values, rate 0.)

The same code serves one state (floats: the single-state paths) and N states (arrays: the batch
path); ``tests/test_configuration.py`` checks the two equal, and checks the rates against the
levelling constraint on Pinocchio's own Jacobian.
"""

from __future__ import annotations

import math
import weakref
from typing import TYPE_CHECKING, Any

import numpy as np

from ..backend import ARRAY, SCALAR, Backend
from ..conventions import STATE_FIELDS
from ..errors import JointLimitError, RigError, SingularityError
from ..state import State, StateBatch
from .levelling import Levelling
from .result import ROLES, Configuration, quaternion_xyzw

if TYPE_CHECKING:
    from ..model.rig import Rig

__all__ = [
    "LIMIT_TOL",
    "STABILIZER_SINGULARITY_TOL",
    "ROLES",
    "Configuration",
    "ConfigurationSolver",
    "configuration_qv",
    "configure",
    "solver_for",
]

#: Smallest accepted levelling margin and |det| of the rates' 2x2 system (both equal
#: |cos(pitch)| on the default rig): pitch within 5.7e-5 deg of +-90 deg is refused.
STABILIZER_SINGULARITY_TOL = 1e-6
#: A gimbal angle this far [rad] outside its limits still counts as inside (round-off).
LIMIT_TOL = 1e-12
_TWO_PI = 2.0 * math.pi
_ROLES = ROLES


class ConfigurationSolver:
    """What the configuration of one rig needs, read once (module docstring).

    Args:
        rig: the rig (its model, roles, settings and stabilizer chain are read; no reference
            to the rig is kept).

    Raises:
        RigError: lock mode on a rig whose gimbal yaw joint does not ride directly on S about
            S's z axis.
    """

    def __init__(self, rig: Rig) -> None:
        settings = rig.settings
        self.mode = settings.stabilizer_mode
        self.lock_yaw = float(settings.lock_yaw)
        self.nq, self.nv = rig.model.nq, rig.model.nv
        self.q0 = rig.neutral
        self.q0.setflags(write=False)
        self.idx_q = {r: rig.joints[r].idx_q for r in _ROLES}
        self.idx_v = {r: rig.joints[r].idx_v for r in _ROLES}
        self.iq = tuple(self.idx_q[r] for r in _ROLES)
        self.iv = tuple(self.idx_v[r] for r in _ROLES)
        self.q0_list = self.q0.tolist()
        self.joint_names = {r: rig.joints[r].name for r in _ROLES}
        self.limits = ({r: (rig.joints[r].lower, rig.joints[r].upper)
                        for r in ("gimbal_yaw", "gimbal_pitch")}
                       if settings.enforce_limits else None)
        g = rig.stabilizer
        self.order = g.order
        self.levelling = Levelling(g)
        self.note_order = g.note_order
        self.outer_is_roll = g.outer == "stabilizer_roll"
        self.lock_sign, self.lock_h0 = 1.0, 0.0
        if self.mode == "lock":
            axis = g.yaw_axis_s
            if not g.yaw_on_s or abs(abs(axis[2]) - 1.0) > 1e-9:
                raise RigError(
                    f"lock mode needs the gimbal yaw joint {rig.joints['gimbal_yaw'].name!r} "
                    "directly on the stabilizer, turning about S's z axis; this rig's is not")
            self.lock_sign = 1.0 if axis[2] > 0 else -1.0
            self.lock_h0 = math.atan2(g.yaw_x_s[1], g.yaw_x_s[0])

    # ------------------------------------------------------------------ the solve
    def joints(self, R: Any, omega_b_b: Any, yaw: Any, pitch: Any, yaw_rate: Any,
               pitch_rate: Any, lock_yaw: Any, xp: Backend, offset: int | None
               ) -> tuple[tuple[Any, ...], tuple[Any, ...], tuple[Any, ...]]:
        """Angles, rates and cos/sin of the stabilizer joints, in :data:`ROLES` order.

        Args:
            R: R_WB as rows of components (floats for one state, (N,) arrays for N).
            omega_b_b: the body rate in B, components.
            yaw: the state's gimbal_yaw [rad] (the joint's angle except in lock mode).
            pitch: the state's gimbal_pitch [rad].
            yaw_rate: gimbal_yaw_rate [rad/s].
            pitch_rate: gimbal_pitch_rate [rad/s].
            lock_yaw: the held heading [rad] (None: the config's).
            xp: the backend (:data:`~gimbalpin.backend.SCALAR` or
                :data:`~gimbalpin.backend.ARRAY`).
            offset: None for one state (errors name ``gimbal.yaw``), else the index of the first
                state of these arrays in their batch (errors name ``gimbal.yaw[i]``).

        Returns:
            (angles, rates, (cos, sin) of stabilizer_roll, (cos, sin) of stabilizer_pitch):
            angles and rates are 4-tuples in :data:`ROLES` order [rad, rad/s].

        Raises:
            SingularityError: at the stabilizer's singularity.
            JointLimitError: a gimbal joint outside its limits (when enforced).
        """
        if self.mode == "none":
            angles = (0.0, 0.0, yaw, pitch)
            rates = (0.0, 0.0, yaw_rate, pitch_rate)
            trig: tuple[Any, ...] = ((1.0, 0.0), (1.0, 0.0))
        else:
            (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
            wx, wy, wz = omega_b_b
            omega_w = (r00 * wx + r01 * wy + r02 * wz, r10 * wx + r11 * wy + r12 * wz,
                       r20 * wx + r21 * wy + r22 * wz)
            (q_o, q_i, c_o, s_o, c_i, s_i, rate_o, rate_i, margin, det, xs_x, xs_y,
             omega_s_z) = self.levelling.solve(R, omega_w, xp)
            self._check_singular(margin, det, xp, offset)
            if self.mode == "lock":
                held = self.lock_yaw if lock_yaw is None else lock_yaw
                heading = xp.atan2(xs_y, xs_x) + self.lock_h0
                target = self.lock_sign * (held + yaw - heading)
                joint_yaw = target - _TWO_PI * xp.rint(target / _TWO_PI)
                joint_rate = self.lock_sign * (yaw_rate - omega_s_z)
            else:
                joint_yaw, joint_rate = yaw, yaw_rate
            if self.outer_is_roll:
                angles = (q_o, q_i, joint_yaw, pitch)
                rates = (rate_o, rate_i, joint_rate, pitch_rate)
                trig = ((c_o, s_o), (c_i, s_i))
            else:
                angles = (q_i, q_o, joint_yaw, pitch)
                rates = (rate_i, rate_o, joint_rate, pitch_rate)
                trig = ((c_i, s_i), (c_o, s_o))
        if self.limits is not None:
            self._check_limits(angles, yaw, lock_yaw, xp, offset)
        return angles, rates, trig

    def _check_singular(self, margin: Any, det: Any, xp: Backend, offset: int | None) -> None:
        for measure, what in ((margin, "levelling"), (det, "levelling constraint")):
            i = xp.first_true(xp.abs(measure) < STABILIZER_SINGULARITY_TOL)
            if i is not None:
                value = float(measure if offset is None else measure[i])
                where = "" if offset is None else f" (state {offset + i})"
                raise SingularityError(
                    f"the stabilizer's {what}{where}", abs(value), STABILIZER_SINGULARITY_TOL,
                    f"S's yaw is undefined at this attitude ({self.order} stabilizer: pitch at "
                    "+-90 deg for the note's roll-pitch order, where the body's x axis is "
                    "vertical, or the mechanism is at its flip); perturb the attitude")

    def _check_limits(self, angles: tuple[Any, ...], yaw: Any, lock_yaw: Any, xp: Backend,
                      offset: int | None) -> None:
        assert self.limits is not None
        for k, role in ((2, "gimbal_yaw"), (3, "gimbal_pitch")):
            lo, hi = self.limits[role]
            value = angles[k]
            i = xp.first_true((value < lo - LIMIT_TOL) | (value > hi + LIMIT_TOL))
            if i is None:
                continue

            def pick(a: Any, i: int = i) -> Any:
                return a if offset is None else a[i]

            fld = STATE_FIELDS[role] + ("" if offset is None else f"[{offset + i}]")
            note = ""
            if role == "gimbal_yaw" and self.mode == "lock":
                held = self.lock_yaw if lock_yaw is None else pick(lock_yaw)
                note = (f": in lock mode the yaw joint would have to turn to this angle to head "
                        f"the camera at lock_yaw + gimbal.yaw = {held + float(pick(yaw)):.6g} "
                        "rad in the world")
            raise JointLimitError(fld, self.joint_names[role], float(pick(value)), lo, hi, note)

    # ------------------------------------------------------------------ one state
    def solve_state(self, state: State) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(angles, rates) of the role joints for one state, in :data:`ROLES` order.

        The scalar form: floats, no numpy call per operation.
        """
        angles, rates, _ = self.joints(
            state.R_wb.tolist(), state.omega_b_b.tolist(), state.gimbal_yaw, state.gimbal_pitch,
            state.gimbal_yaw_rate, state.gimbal_pitch_rate, state.lock_yaw, SCALAR, None)
        return angles, rates

    def pack(self, p_b_w: Any, R: Any, v_b_w: Any, omega_b_b: Any, angles: tuple[float, ...],
             rates: tuple[float, ...] | None) -> tuple[list[float], list[float] | None]:
        """Q and v of one state as lists (layout: module docstring), from floats.

        Args:
            p_b_w: (x, y, z) body position in W [m].
            R: R_WB as rows of floats.
            v_b_w: (x, y, z) body velocity in W [m/s] (unused without rates).
            omega_b_b: (x, y, z) body rate in B [rad/s] (unused without rates).
            angles: the role joints' angles as :meth:`joints` gives them.
            rates: their rates, or None for q only.
        """
        q = list(self.q0_list)
        q[0], q[1], q[2] = p_b_w
        q[3], q[4], q[5], q[6] = quaternion_xyzw(R)
        for k, i in enumerate(self.iq):
            q[i] = angles[k]
        if rates is None:
            return q, None
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
        ux, uy, uz = v_b_w
        v = [0.0] * self.nv
        v[0] = r00 * ux + r10 * uy + r20 * uz  # R_wb^T v_b_w: the free-flyer's linear
        v[1] = r01 * ux + r11 * uy + r21 * uz  # velocity is expressed in B
        v[2] = r02 * ux + r12 * uy + r22 * uz
        v[3], v[4], v[5] = omega_b_b
        for k, i in enumerate(self.iv):
            v[i] = rates[k]
        return q, v

    def qv(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """(q (nq,), v (nv,)) of one state (module docstring)."""
        angles, rates = self.solve_state(state)
        q, v = self.pack(state.p_b_w.tolist(), state.R_wb.tolist(), state.v_b_w.tolist(),
                         state.omega_b_b.tolist(), angles, rates)
        return np.array(q), np.array(v)

    def q_of(self, state: State) -> np.ndarray:
        """Q (nq,) of one state: the angles only (no rates are solved)."""
        angles, _, _ = self.joints(
            state.R_wb.tolist(), (0.0, 0.0, 0.0), state.gimbal_yaw, state.gimbal_pitch, 0.0,
            0.0, state.lock_yaw, SCALAR, None)
        q, _ = self.pack(state.p_b_w.tolist(), state.R_wb.tolist(), None, None, angles, None)
        return np.array(q)

    # ------------------------------------------------------------------ N states
    def block(self, states: StateBatch, offset: int = 0
              ) -> tuple[tuple[Any, ...], tuple[Any, ...], tuple[Any, ...]]:
        """:meth:`joints` of N states (arrays; a joint held at zero may be the float 0.0)."""
        Rt = np.ascontiguousarray(states.R_wb.transpose(1, 2, 0))  # Rt[i][j] = R_ij over N
        R = ((Rt[0, 0], Rt[0, 1], Rt[0, 2]), (Rt[1, 0], Rt[1, 1], Rt[1, 2]),
             (Rt[2, 0], Rt[2, 1], Rt[2, 2]))
        w = states.omega_b_b
        return self.joints(R, (w[:, 0], w[:, 1], w[:, 2]), states.gimbal_yaw,
                           states.gimbal_pitch, states.gimbal_yaw_rate, states.gimbal_pitch_rate,
                           states.lock_yaw, ARRAY, offset)

    def solve(self, states: StateBatch) -> Configuration:
        """The :class:`Configuration` of N states (vectorised)."""
        angles, rates, _ = self.block(states)
        n = len(states)
        full = {r: np.broadcast_to(np.asarray(a, dtype=float), (n,)) for r, a in zip(ROLES, angles,
                                                                                  strict=True)}
        rfull = {r: np.broadcast_to(np.asarray(a, dtype=float), (n,)) for r, a in zip(ROLES, rates,
                                                                                   strict=True)}
        return Configuration(states, full, rfull, self)

    def yaw_for_joint(self, states: StateBatch, joint_yaw: np.ndarray) -> np.ndarray:
        """The state gimbal_yaw (N,) at which the yaw joint is at ``joint_yaw``.

        Lock mode's inverse (the identity in the other modes); samplers use it to stay within
        the joint's limits.
        """
        if self.mode != "lock":
            return np.asarray(joint_yaw, dtype=float)
        Rt = np.ascontiguousarray(states.R_wb.transpose(1, 2, 0))
        R = tuple(tuple(Rt[i, j] for j in range(3)) for i in range(3))
        lev = self.levelling.solve(R, (0.0, 0.0, 0.0), ARRAY)
        heading = np.arctan2(lev[11], lev[10]) + self.lock_h0
        held = self.lock_yaw if states.lock_yaw is None else states.lock_yaw
        alpha = self.lock_sign * np.asarray(joint_yaw) + heading - held
        return alpha - _TWO_PI * np.rint(alpha / _TWO_PI)

    def flip_margin(self, R_wb: np.ndarray) -> np.ndarray:
        """(N,) levelling margins of attitudes (N, 3, 3) (:mod:`.levelling`); inf in none mode."""
        if self.mode == "none":
            return np.full(len(R_wb), np.inf)
        Rt = np.ascontiguousarray(np.asarray(R_wb).transpose(1, 2, 0))
        R = tuple(tuple(Rt[i, j] for j in range(3)) for i in range(3))
        return np.asarray(self.levelling.flip_margin(R, ARRAY))


_SOLVERS: weakref.WeakKeyDictionary[Any, ConfigurationSolver] = weakref.WeakKeyDictionary()


def solver_for(rig: Rig) -> ConfigurationSolver:
    """The rig's :class:`ConfigurationSolver` (made on first use and kept while the rig lives)."""
    solver = _SOLVERS.get(rig)
    if solver is None:
        solver = _SOLVERS[rig] = ConfigurationSolver(rig)
    return solver


def configure(rig: Rig, states: State | StateBatch) -> Configuration:
    """The role joints' angles and rates for one state or N states (a batch of one for a State)."""
    batch = StateBatch.from_states([states]) if isinstance(states, State) else states
    return solver_for(rig).solve(batch)


def configuration_qv(rig: Rig, state: State) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio (q (nq,), v (nv,)) of one state (module docstring)."""
    return solver_for(rig).qv(state)
