"""The configuration core of a 3-axis head: states in, the head's joints (Pinocchio q, v) out.

The configuration core knows two kinds of head (``rig.head``): the note's stabilizer with a
2-axis gimbal (:class:`~.solver.ConfigurationSolver`) and a 3-axis head (this
:class:`HeadSolver`, with the same methods for the paths: :meth:`~HeadSolver.qv`,
:meth:`~HeadSolver.q_of`, :meth:`~HeadSolver.solve`, :meth:`~HeadSolver.pack`).
:func:`solver_for` gives a rig's. For every state:

* ``gimbal_joints`` false (the default): the gimbal fields are the camera's attitude
  (:mod:`.head3`: pitch and roll in the earth frame, yaw from the body's heading in ``follow``
  mode or from ``lock_yaw`` in ``lock`` mode), from which the three joints and their rates are
  solved; gimbal lock, an undefined heading or an unreachable attitude is a
  :class:`~gimbalpin.errors.SingularityError` (tolerance :data:`~.head3.HEAD_LOCK_TOL`).
* ``gimbal_joints`` true: ``gimbal_yaw``, ``gimbal_roll``, ``gimbal_pitch`` and their rates are
  the joints' own (the head's encoders).

Then the URDF limits of all three joints (policies as :mod:`.limits`). q and v are packed as
:mod:`.solver` says (the free-flyer's layout, held joints at their values, rate 0).
"""

from __future__ import annotations

from operator import itemgetter
from typing import TYPE_CHECKING, Any

import numpy as np

from ..conventions import HEAD3_ROLES, STATE_FIELDS
from ..errors import JointLimitError, RigError, SingularityError
from ..numerics import ARRAY, SCALAR, Numerics
from ..state import State, StateBatch
from .head3 import HEAD_LOCK_TOL, HeadSolution, head_constants, refused, solve_head, target_attitude
from .head_fields import TWO_AXIS_ONLY
from .limits import LIMIT_TOL, beyond, clip_flag, pick
from .lock import held_heading
from .packing import joint_layout, pack_arrays
from .result import JointSolution
from .solver import ConfigurationSolver, RoleJoints, _picker, _rows

if TYPE_CHECKING:
    from ..model.rig import RigModel

__all__ = ["TWO_AXIS_ONLY", "HeadSolver", "solver_for"]


_named = tuple.__new__
_ZERO3 = (0.0, 0.0, 0.0)


def solver_for(rig: RigModel) -> ConfigurationSolver | HeadSolver:
    """The configuration core of a rig: its kind of head's solver (module docstring)."""
    return HeadSolver(rig) if rig.head == "3-axis" else ConfigurationSolver(rig)


class HeadSolver:
    """What the configuration of one 3-axis rig needs, read once (module docstring).

    Attributes:
        roles: the joint roles in the order the solver gives them (:data:`HEAD3_ROLES`: yaw,
            roll, pitch, whatever the chain's order).
        order: the chain's order, outer first (e.g. ``"yaw-roll-pitch"``).
        limits: role -> (lower, upper) [rad], the URDF's.
        policy: the rig's limit policy.
    """

    roles = HEAD3_ROLES

    def __init__(self, rig: RigModel) -> None:
        settings = rig.settings
        g = rig.head3
        assert g is not None
        joint_layout(self, rig, HEAD3_ROLES)
        q0 = self.q0.tolist()
        self._q_fill, self._q_pick = _picker(self.iq, q0[7:], 7)
        self._v_fill, self._v_pick = _picker(self.iv, [0.0] * (self.nv - 6), 6)
        self.joint_names = {r: rig.joints[r].name for r in HEAD3_ROLES}
        self.limits = {r: (rig.joints[r].lower, rig.joints[r].upper) for r in HEAD3_ROLES}
        self.policy = "raise" if settings.enforce_limits else "ignore"
        self._bounds = tuple((lo - LIMIT_TOL, hi + LIMIT_TOL) for lo, hi in self.limits.values())
        self.order = g.label
        #: Position in HEAD3_ROLES of the chain's joints, outer first.
        self._chain = tuple(HEAD3_ROLES.index(r) for r in g.order)
        #: The chain's (outer, middle, inner) values -> the HEAD3_ROLES order: the position
        #: in the chain of each role's joint.
        self.chain_index = tuple(g.order.index(r) for r in HEAD3_ROLES)
        self._pick = itemgetter(*self.chain_index)
        self.constants = head_constants(g)

    def __repr__(self) -> str:
        return f"HeadSolver({self.order}, mode={self.mode!r})"

    _policy = ConfigurationSolver._policy

    # ------------------------------------------------------------------ the solve
    def joints(self, R: Any, omega_b_b: Any, yaw: Any, roll: Any, pitch: Any, yaw_rate: Any,
               roll_rate: Any, pitch_rate: Any, lock_yaw: Any, given: Any, xp: Numerics,
               offset: int | None = None, limits: str | None = None) -> RoleJoints:
        """The head's joints (yaw, roll, pitch roles) of one state (floats) or N ((N,) arrays).

        Args:
            R: R_WB as rows of components.
            omega_b_b: the body rate in B [rad/s], components.
            yaw: the state's gimbal fields [rad] and their rates [rad/s], in the roles'
                order (:func:`.head3.target_attitude` takes them as yaw, pitch, roll).
            roll: see ``yaw``.
            pitch: see ``yaw``.
            yaw_rate: see ``yaw``.
            roll_rate: see ``yaw``.
            pitch_rate: see ``yaw``.
            lock_yaw: the state's held heading [rad] (None or NaN: the config's).
            given: the state's gimbal_joints (the fields are the joints' own).
            xp: the numerics.
            offset: None for one state, else the batch index of the arrays' first state.
            limits: the limit policy (None: the rig's).

        Raises:
            SingularityError: gimbal lock, an undefined heading or an unreachable attitude.
            JointLimitError: a joint outside its URDF limits (policy ``"raise"``).
        """
        fields = (yaw, roll, pitch)
        field_rates = (yaw_rate, roll_rate, pitch_rate)
        if xp is SCALAR and given:
            angles, rates = fields, field_rates
        else:
            held = None if self.mode == "follow" else (
                self.lock_yaw if lock_yaw is None else held_heading(self.lock_yaw, lock_yaw, xp))
            Rc, w, h = target_attitude(R, omega_b_b, yaw, pitch, roll, yaw_rate, pitch_rate,
                                       roll_rate, held, xp)
            sol = solve_head(self.constants, R, omega_b_b, Rc, w, xp)
            if xp is not SCALAR or not (sol.lock >= HEAD_LOCK_TOL and h >= HEAD_LOCK_TOL
                                        and abs(sol.det) >= HEAD_LOCK_TOL and sol.reach):
                self._check_singular(sol, h, given, xp, offset)
            pick3 = self._pick
            angles_, rates_ = pick3(sol.q), pick3(sol.rates)
            if xp is SCALAR:
                angles, rates = angles_, rates_
            else:
                angles = tuple(xp.where(given, f, a) for f, a in zip(fields, angles_,
                                                                       strict=True))
                rates = tuple(xp.where(given, f, a) for f, a in zip(field_rates, rates_,
                                                                      strict=True))
        policy = self.policy if limits is None else self._policy(limits)
        clamped: tuple[Any, ...] = (False, False, False)
        if policy == "raise":
            (l0, h0), (l1, h1), (l2, h2) = self._bounds
            if xp is not SCALAR or not (l0 <= angles[0] <= h0 and l1 <= angles[1] <= h1
                                        and l2 <= angles[2] <= h2):
                self._check_limits(angles, given, xp, offset)
        elif policy == "clamp":
            out = [clip_flag(a, *self.limits[r], xp) for a, r in zip(angles, HEAD3_ROLES,
                                                                      strict=True)]
            angles, clamped = tuple(o[0] for o in out), tuple(o[1] for o in out)
        return _named(RoleJoints, (angles, rates, (), clamped))

    def _check_singular(self, sol: HeadSolution, heading: Any, given: Any, xp: Numerics,
                        offset: int | None) -> None:
        i = xp.first_true(refused(sol, heading, given, xp))
        if i is None:
            return
        lock, det, reach = sol.lock, sol.det, sol.reach
        at = None if offset is None else i
        index = None if offset is None else offset + i
        if not bool(pick(reach, at)):
            raise SingularityError(
                f"the {self.order} head's attitude", 0.0, HEAD_LOCK_TOL,
                "these joint axes cannot hold the commanded camera attitude (the two cones of "
                "the solve do not meet); command another attitude", index=index, kind="head")
        if float(pick(heading, at)) < HEAD_LOCK_TOL:
            raise SingularityError(
                "the body's heading (follow mode's yaw reference)", float(pick(heading, at)),
                HEAD_LOCK_TOL, "the body's x axis is vertical, so the camera's yaw from the "
                "vehicle's heading is undefined; perturb the attitude or use lock mode",
                index=index, kind="head")
        measure = min(abs(float(pick(lock, at))), abs(float(pick(det, at))))
        outer, middle, inner = (self.joint_names[HEAD3_ROLES[k]] for k in self._chain)
        raise SingularityError(
            f"the {self.order} head (gimbal lock)", measure, HEAD_LOCK_TOL,
            f"joint {middle!r} is at +-90 deg, where the axes of {outer!r} and {inner!r} "
            "line up and their split of the camera's yaw is undefined; command another "
            "attitude", index=index, kind="gimbal_lock")

    def _check_limits(self, angles: tuple[Any, ...], given: Any, xp: Numerics,
                      offset: int | None) -> None:
        for a, role in zip(angles, HEAD3_ROLES, strict=True):
            lo, hi = self.limits[role]
            i = xp.first_true(beyond(a, lo, hi))
            if i is None:
                continue
            at = None if offset is None else i
            note = "" if bool(pick(given, at)) else (
                f": the angle joint {self.joint_names[role]!r} would need to hold the commanded "
                "camera attitude at this body attitude")
            raise JointLimitError(STATE_FIELDS[role], self.joint_names[role],
                                  float(pick(a, at)), lo, hi, note,
                                  index=None if offset is None else offset + i)

    # the 2-axis solver's split solve (stabilizer, then gimbal), which a head does not have
    def _two_axis_only(self, *_: Any, **__: Any) -> Any:
        raise RigError(TWO_AXIS_ONLY)

    level = gimbal = state_yaw = yaw_for_joint = level_batch = flip_margin = _two_axis_only

    @property
    def rate_gain(self) -> tuple[float, float]:
        """Not on a 3-axis head (:data:`TWO_AXIS_ONLY`)."""
        raise RigError(TWO_AXIS_ONLY)

    def lock_margin(self, state: State) -> float:
        """Distance of a state's commanded attitude from gimbal lock (unchecked).

        min(|a1 x t|, |det|) (:mod:`.head3`), for samplers that keep away from it; 1 for a
        state that gives the encoders' angles.
        """
        if state.gimbal_joints:
            return 1.0
        R, w = state.R_wb.tolist(), state.omega_b_b.tolist()
        held = None if self.mode == "follow" else (
            self.lock_yaw if state.lock_yaw is None else state.lock_yaw)
        Rc, om, _ = target_attitude(R, w, state.gimbal_yaw, state.gimbal_pitch,
                                    state.gimbal_roll, 0.0, 0.0, 0.0, held, SCALAR)
        sol = solve_head(self.constants, R, w, Rc, om, SCALAR)
        return min(float(sol.lock), abs(float(sol.det)))

    # ------------------------------------------------------------------ one state
    def solve_state(self, state: State, limits: str | None = None) -> RoleJoints:
        """The head's joints of one state (floats)."""
        return self.joints(state.R_wb.tolist(), state.omega_b_b.tolist(), state.gimbal_yaw,
                           state.gimbal_roll, state.gimbal_pitch, state.gimbal_yaw_rate,
                           state.gimbal_roll_rate, state.gimbal_pitch_rate, state.lock_yaw,
                           state.gimbal_joints, SCALAR, None, limits)

    def pack(self, p_b_w: Any, R: Any, v_b_w: Any, omega_b_b: Any, angles: tuple[float, ...],
             rates: tuple[float, ...] | None) -> tuple[list[float], list[float] | None]:
        """Q and v of one state as lists (:meth:`ConfigurationSolver.pack`, 3 head joints)."""
        return ConfigurationSolver.pack(self, p_b_w, R, v_b_w, omega_b_b,  # type: ignore[arg-type]
                                        angles, rates)

    #: (q (nq,), v (nv,)) of one state: the 2-axis solver's packing of this solver's solve.
    qv = ConfigurationSolver.qv

    def q_of(self, state: State, limits: str | None = None) -> np.ndarray:
        """Q (nq,) of one state (the angles do not depend on the rates)."""
        return self.qv(state, limits)[0]

    # ------------------------------------------------------------------ N states
    def block(self, states: StateBatch, offset: int = 0, limits: str | None = None
              ) -> RoleJoints:
        """:meth:`joints` of N states (arrays)."""
        w = states.omega_b_b
        return self.joints(_rows(states.R_wb), (w[:, 0], w[:, 1], w[:, 2]), states.gimbal_yaw,
                           states.gimbal_roll, states.gimbal_pitch, states.gimbal_yaw_rate,
                           states.gimbal_roll_rate, states.gimbal_pitch_rate, states.lock_yaw,
                           states.gimbal_joints, ARRAY, offset, limits)

    def solve(self, states: StateBatch, limits: str | None = None) -> JointSolution:
        """The :class:`JointSolution` of N states (roles gimbal_yaw, gimbal_roll, gimbal_pitch)."""
        j = self.block(states, 0, limits)
        n = len(states)

        def full(values: tuple[Any, ...], dtype: type = float) -> dict[str, np.ndarray]:
            return {r: np.broadcast_to(np.asarray(a, dtype=dtype), (n,))
                    for r, a in zip(HEAD3_ROLES, values, strict=True)}

        return JointSolution(states, full(j.angles), full(j.rates), self,  # type: ignore[arg-type]
                             full(j.clamped, bool))

    def pack_arrays(self, states: StateBatch, angles: dict[str, np.ndarray],
                    rates: dict[str, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray | None]:
        """(Q (N, nq), V (N, nv) or None) of N states (:func:`.packing.pack_arrays`)."""
        return pack_arrays(self, HEAD3_ROLES, states, angles, rates)
