"""The batch path: N states at once, vectorised over N, for any rig the configs accept.

The configuration core (:mod:`gimbalpin.configuration`, vectorised) gives the role joints'
angles and rates; this module walks the rig's chain with numpy operations on arrays of length
N (no Python loop over states), from the Pinocchio model's own joint placements, axes and frame
placements (nothing specific to the default rig), in blocks of :data:`BLOCK` states that stay in
cache. It agrees with the reference path (:func:`gimbalpin.motion.kinematics.camera_motion`) to
round-off (``tests/test_batch.py`` and ``gimbalpin check``: 1e-12).

How (world axes; a rotation kept as its three columns, each a (3, N) array):

1. Poses: walk the joints from the body in model order; a fixed placement rotates the columns
   by a constant matrix and moves the origin; a revolute joint about a coordinate axis turns two
   columns by its angle (a general axis uses Rodrigues' formula); held joints are constants.
2. Twists of a frame F: omega_F = omega_B + sum_k a_k qdot_k and
   v_F = v_B + omega_B x (p_F - p_B) + sum_k (a_k qdot_k) x (p_F - p_k) over the revolute joints
   k that carry F (a_k the world axis, p_k the joint origin).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..checks.values import as_points, check_finite_points, raise_non_finite_points
from ..configuration import ConfigurationSolver, HeadSolver, JointSolution
from ..configuration.head_fields import head_fields_refused
from ..errors import InvalidInputError
from ..model.camera import Intrinsics
from ..state import StateBatch
from .batch_frames import BatchFrame, OffsetFrame
from .batch_kernel import ChainArrays, run_batch, run_head
from .kernels import kernels
from .relative import eq14, eq18
from .soa import Cols, apply_const, cross, rotate, vec_const

if TYPE_CHECKING:
    from ..model.rig import RigModel
    from .engine import Rig

__all__ = ["BLOCK", "BatchChain", "BatchFrame", "BatchMotion", "batch_motion"]

_ROLES = ("stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch")
_FRAMES = {"stabilizer": "stabilizer_frame", "camera": "camera_frame", "optical": "optical_frame"}
#: States per block: arrays of this length stay in cache (measured: 8192 is ~1.6x faster
#: than one pass over 1e5 states, whose temporaries spill to memory).
BLOCK = 8192

@dataclass(frozen=True, eq=False)
class BatchMotion:
    """What the batch path computes for N states.

    :class:`~gimbalpin.motion.kinematics.CameraMotion`'s counterpart: the same frame names,
    each a :class:`BatchFrame`.

    Attributes:
        configuration: the role joints' angles and rates (:mod:`gimbalpin.configuration`;
            its ``clamped`` says which were clipped with the ``"clamp"`` limit policy).
        camera, optical, stabilizer: :class:`BatchFrame` of C, O, S (optical and stabilizer
            None unless asked for).
        p_i_c: (N, 3) the points given to :func:`batch_motion`, in C [m], else None.
        pdot_i_c: (N, 3) their velocity relative to C, in C [m/s], else None.
        intrinsics: the rig's camera (``rig.intrinsics``), the default of the optics.

    Points are also reached as for one state: ``gimbalpin.point_velocity(motion, p_i_w)``.
    """

    configuration: JointSolution
    camera: BatchFrame
    optical: BatchFrame | None = None
    stabilizer: BatchFrame | None = None
    p_i_c: np.ndarray | None = None
    pdot_i_c: np.ndarray | None = None
    intrinsics: Intrinsics | None = None

    def __len__(self) -> int:
        return len(self.configuration)

    def frame(self, which: str) -> BatchFrame:
        """The motion of ``"camera"``, ``"optical"`` or ``"stabilizer"``."""
        f = {"camera": self.camera, "optical": self.optical,
             "stabilizer": self.stabilizer}.get(which)
        if f is None:
            raise InvalidInputError("frame", "'camera', 'optical' or 'stabilizer' (computed: "
                                    "batch_motion computes all three)", repr(which))
        return f

    @property
    def stabilizer_angles(self) -> np.ndarray:
        """(N, 2) [stabilizer_roll, stabilizer_pitch] joint angles [rad]."""
        return self.configuration.stabilizer_angles

    @property
    def stabilizer_rates(self) -> np.ndarray:
        """(N, 2) their rates [rad/s]."""
        return self.configuration.stabilizer_rates


class BatchChain:
    """The rig's kinematic chain as vectorised numpy operations (module docstring).

    The rig's engine holds one (``rig.engine.chain``); :func:`batch_motion` runs it.

    Args:
        rig: the rig's model (its model and roles are read).
        solver: its configuration solver.
    """

    def __init__(self, rig: RigModel, solver: ConfigurationSolver | HeadSolver) -> None:
        model = rig.model
        self.solver = solver
        #: The role joints (a 3-axis head's three, or the stabilizer's and gimbal's four) and
        #: those the "clamp" policy reports.
        self.roles: tuple[str, ...] = getattr(solver, "roles", _ROLES)
        self._clamp_roles = self.roles if self.roles != _ROLES else ("gimbal_yaw", "gimbal_pitch")
        data = model.createData()  # only to read the held joints' placements, once
        pin.forwardKinematics(model, data, rig.neutral)
        role_of = {rig.joints[r].joint_id: r for r in self.roles}
        needed: set[int] = set()
        self._frames: dict[str, tuple[int, np.ndarray, np.ndarray]] = {}
        for name, role in _FRAMES.items():
            frame = model.frames[rig.frame_ids[role]]
            needed |= set(model.supports[frame.parentJoint])
            self._frames[name] = (frame.parentJoint, frame.placement.rotation.copy(),
                                  frame.placement.translation.copy())
        self._steps = []
        for j in sorted(needed - {0, 1}):
            if j in role_of:
                M = model.jointPlacements[j]
                axis = np.array(rig.joints[role_of[j]].axis)
                self._steps.append((j, model.parents[j], M.rotation.copy(),
                                    M.translation.copy(), role_of[j], axis))
            else:  # held: its parent-to-child placement at the held value is a constant
                M = data.liMi[j]
                self._steps.append((j, model.parents[j], M.rotation.copy(),
                                    M.translation.copy(), None, None))
        self._supports = {name: [role_of[j] for j in model.supports[pj] if j in role_of]
                          for name, (pj, _, _) in self._frames.items()}
        self._joint_of = {r: rig.joints[r].joint_id for r in self.roles}
        (jc, Rc, tc), (jo, Ro, to) = self._frames["camera"], self._frames["optical"]
        #: O's fixed placement in C (R_co, t_co in C [m]) when both hang on one joint: the
        #: compiled pass then derives O from C when it is read (:class:`OffsetFrame`).
        self._optical_in_c = (Rc.T @ Ro, Rc.T @ (to - tc)) if jc == jo else None
        self.intrinsics = rig.intrinsics
        #: The same chain as the compiled pass's arrays (:mod:`.batch_kernel`), its roles
        #: the solver's (a 3-axis head's pass: :func:`.batch_kernel.run_head`).
        self.arrays = ChainArrays.build(self._steps, self._frames, self._supports, self.roles)
        self._pass = run_batch if self.roles == _ROLES else run_head

    @property
    def optical_in_camera(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(R_co, t_co in C [m]): O's fixed placement in C where both hang on one joint, else None.

        A point's position in O is then R_co^T (p_i_c - t_co), its velocity relative to O
        R_co^T pdot_i_c (from :attr:`BatchMotion.p_i_c`, ``pdot_i_c``).
        """
        return self._optical_in_c

    def run(self, batch: StateBatch, p_i_w: Any = None, v_i_w: Any = None,
            frames: tuple[str, ...] = ("stabilizer", "camera", "optical"),
            limits: str | None = None) -> BatchMotion:
        """Frames S, C, O and (optionally) point velocities for N states.

        Args:
            batch: the states.
            p_i_w: None, one point (3,) for every state, or one per state (N, 3) [m], in W.
            v_i_w: None, (3,) or (N, 3) point velocity in W [m/s].
            frames: which of "stabilizer", "camera", "optical" to compute (the camera always).
            limits: the limit policy (None: the rig's; :mod:`gimbalpin.configuration.solver`).

        Raises:
            SingularityError: a state at the stabilizer's singularity (``error.index``: which).
            JointLimitError: a gimbal angle outside its limits with the ``"raise"`` policy
                (``error.index``: which; the field names it too: ``gimbal.pitch[6]``).
        """
        n = len(batch)
        K = kernels(3 * n)
        # the compiled pass checks one point per state for NaN and infinity in its own pass
        # (its results say where one may be: _raise_non_finite); numpy checks them here
        p_i_w, v_i_w = _point_inputs(p_i_w, v_i_w, n, own_check=K is None)
        names = ["camera"] + [f for f in ("stabilizer", "optical") if f in frames]
        if K is not None:  # the one compiled pass (module batch_kernel), eq. (18) in it
            if self._pass is run_batch:  # (the numpy walk's solver checks them)
                head_fields_refused(self.solver.mode, batch.gimbal_roll, batch.gimbal_roll_rate,
                                    batch.gimbal_joints)
            derive = "optical" in names and self._optical_in_c is not None
            passed = [f for f in names if not (derive and f == "optical")]
            bad, Q, QD, CL, arrays, pc, pv = self._pass(
                self.arrays, self.solver, batch, passed, self.solver._policy(limits), p_i_w,
                v_i_w)
            if bad != -1:  # a point not finite (first) or a state failing a check (then)
                _raise_non_finite(p_i_w, v_i_w, bad < -1 and -1 - bad)
            if bad < 0:
                out = {f: BatchFrame(*(a[i] for a in arrays)) for i, f in enumerate(passed)}
                if derive:  # O from C, when read: the pass writes less
                    out["optical"] = OffsetFrame(out["camera"], *self._optical_in_c)
                conf = JointSolution(batch, dict(zip(self.roles, Q, strict=True)),
                                     dict(zip(self.roles, QD, strict=True)), self.solver,
                                     dict(zip(self._clamp_roles, CL, strict=True)))
                return BatchMotion(configuration=conf, camera=out["camera"],
                                   optical=out.get("optical"), stabilizer=out.get("stabilizer"),
                                   p_i_c=pc, pdot_i_c=pv, intrinsics=self.intrinsics)
            # a state fails a check: the numpy code below raises its error (error.index)
        angles = {r: np.empty(n) for r in self.roles}
        rates = {r: np.empty(n) for r in self.roles}
        clamped = {r: np.zeros(n, dtype=bool) for r in self._clamp_roles}
        joints_out = (angles, rates, clamped)
        out = {f: BatchFrame(np.empty((3, 3, n)), np.empty((3, n)), np.empty((3, n)),
                             np.empty((3, n))) for f in names}
        pcols = None if p_i_w is None else (np.empty((3, n)), np.empty((3, n)))
        for start in range(0, n, BLOCK):
            sl = slice(start, start + BLOCK)

            def part(x: Any, sl: slice = sl) -> Any:
                return x[sl] if x is not None and np.ndim(x) == 2 else x

            self._run_block(batch[sl], part(p_i_w), part(v_i_w), names, start, sl, out,
                            joints_out, pcols, limits)
        pc, pv = (None, None) if pcols is None else (pcols[0].T, pcols[1].T)
        conf = JointSolution(batch, angles, rates, self.solver, clamped)
        return BatchMotion(configuration=conf, camera=out["camera"], optical=out.get("optical"),
                           stabilizer=out.get("stabilizer"), p_i_c=pc, pdot_i_c=pv,
                           intrinsics=self.intrinsics)

    def _store(self, joints: Any, sl: slice, joints_out: tuple[dict[str, np.ndarray], ...]
               ) -> None:
        """The block's role joints into the whole batch's arrays."""
        angles_out, rates_out, clamped_out = joints_out
        for role, c in zip(self._clamp_roles, joints.clamped, strict=True):
            clamped_out[role][sl] = c
        for r, a, w in zip(self.roles, joints.angles, joints.rates, strict=True):
            angles_out[r][sl] = a
            rates_out[r][sl] = w

    def _run_block(self, batch: StateBatch, p_i_w: Any, v_i_w: Any, names: list[str],
                   offset: int, sl: slice, out: dict[str, BatchFrame],
                   joints_out: tuple[dict[str, np.ndarray], ...],
                   pcols: tuple[np.ndarray, np.ndarray] | None, limits: str | None) -> None:
        """The numpy walk of one block (the reference and fallback; module docstring)."""
        joints = self.solver.block(batch, offset, limits)
        self._store(joints, sl, joints_out)
        angle = dict(zip(self.roles, joints.angles, strict=True))
        rate = dict(zip(self.roles, joints.rates, strict=True))
        trig = ({"stabilizer_roll": joints.trig[0], "stabilizer_pitch": joints.trig[1]}
                if joints.trig else {})
        Rt = np.ascontiguousarray(batch.R_wb.transpose(2, 1, 0))  # Rt[k] = column k, (3, N)
        Rc: Cols = (Rt[0], Rt[1], Rt[2])
        p_b = np.ascontiguousarray(batch.p_b_w.T)
        w_b = batch.omega_b_b.T
        omega_b = Rc[0] * w_b[0] + Rc[1] * w_b[1] + Rc[2] * w_b[2]  # R_wb omega_b_b, (3, N)
        state: dict[int, tuple[Cols, np.ndarray]] = {1: (Rc, p_b)}
        axis_w: dict[str, np.ndarray] = {}
        origin: dict[str, np.ndarray] = {}
        for j, parent, Rm, tm, role, axis in self._steps:
            cols, p = state[parent]
            if np.any(tm):
                p = p + vec_const(cols, tm)
            cols = apply_const(cols, Rm)
            if role is not None:
                axis_w[role] = vec_const(cols, axis)
                origin[role] = p
                c, s_ = trig[role] if role in trig else (np.cos(angle[role]),
                                                         np.sin(angle[role]))
                if not (np.ndim(c) == 0 and c == 1.0 and s_ == 0.0):  # a joint held at zero
                    cols = rotate(cols, axis, c, s_)
            state[j] = (cols, p)
        v_b = batch.v_b_w.T
        for name in names:
            pj, Rf, tf = self._frames[name]
            cols, p = state[pj]
            if np.any(tf):
                p = p + vec_const(cols, tf)
            cols = apply_const(cols, Rf)
            omega = omega_b.copy()
            v = v_b + cross(omega_b, p - p_b)
            for role in self._supports[name]:
                w_k = axis_w[role] * rate[role]
                omega += w_k
                v += cross(w_k, p - origin[role])
            f = out[name]
            for k in range(3):
                f.RT[k][:, sl] = cols[k]
            f.p[:, sl], f.omega[:, sl], f.v[:, sl] = p, omega, v
            if name == "camera" and pcols is not None:  # eq. (14), (18): module relative
                d = (p_i_w.T if p_i_w.ndim == 2 else p_i_w.reshape(3, 1)) - p
                u = None if v_i_w is None else (v_i_w.T if v_i_w.ndim == 2
                                                else v_i_w.reshape(3, 1))
                R = [[cols[k][i] for k in range(3)] for i in range(3)]
                for k, (x, y) in enumerate(zip(eq14(R, d), eq18(R, d, omega, v, u),
                                               strict=True)):
                    pcols[0][k, sl], pcols[1][k, sl] = x, y


def _points(value: Any, n: int, field: str, check: bool = True) -> np.ndarray:
    """(3,) or (n, 3) float points (``check``: finite; a single point always is checked)."""
    arr, single = as_points(value, field, check_finite=False)
    if single:
        check_finite_points(arr, field, True)
        return arr[0]
    if arr.shape != (n, 3):
        raise InvalidInputError(field, f"one point (3,) or one per state ({n}, 3)",
                                f"shape {arr.shape}")
    if check:
        check_finite_points(arr, field)
    return arr


def _point_inputs(p_i_w: Any, v_i_w: Any, n: int, own_check: bool
                  ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The points and velocities of :meth:`BatchChain.run`, checked in its order.

    The position's shape, its finiteness, the velocity's shape, its finiteness: with
    ``own_check`` False the finiteness of one point per state is left to the compiled pass
    (:func:`_raise_non_finite` after it), except where the velocity's shape is refused:
    a position that is not finite is then the error, as when checked first.
    """
    if p_i_w is not None:
        p_i_w = _points(p_i_w, n, "point.position", own_check)
    if v_i_w is not None:
        try:
            v_i_w = _points(v_i_w, n, "point.velocity", own_check)
        except InvalidInputError:
            _raise_non_finite(p_i_w, None, 1)
            raise
    return p_i_w, v_i_w


def _raise_non_finite(p_i_w: np.ndarray | None, v_i_w: np.ndarray | None,
                      flags: int | bool) -> None:
    """The error of the first point (then velocity) that is not finite, if any (else none).

    flags: bit 1 the compiled pass found a non-finite result of a position (bit 2 of a
    velocity); False (a state failed a check before the pass saw every point): both are
    checked. A non-finite result of finite inputs (an overflow) raises nothing, as before.
    """
    for bit, arr, field in ((1, p_i_w, "point.position"), (2, v_i_w, "point.velocity")):
        if arr is not None and arr.ndim == 2 and (flags is False or flags & bit):
            raise_non_finite_points(arr, field)


def batch_motion(rig: Rig, batch: StateBatch, p_i_w: Any = None, v_i_w: Any = None,
                 frames: tuple[str, ...] = ("stabilizer", "camera", "optical"), *,
                 limits: str | None = None) -> BatchMotion:
    """Poses and twists of S, C and O for N states (the batch path, module docstring).

    Args:
        rig: the rig.
        batch: the states.
        p_i_w: optional points in W [m]: one (3,) for every state or one per state (N, 3);
            their positions and velocities in C are then in the result (``p_i_c``,
            ``pdot_i_c``), computed in the same pass.
        v_i_w: their velocity in W [m/s], (3,) or (N, 3); None for static points.
        frames: the frames to compute besides the camera.
        limits: the limit policy: ``"raise"``, ``"clamp"`` (the clipped joints reported in
            ``motion.configuration.clamped``) or ``"ignore"``; None: the rig's.

    Returns:
        A :class:`BatchMotion`.

    Raises:
        InvalidInputError: ``batch`` is not a StateBatch, or malformed points.
        SingularityError, JointLimitError: as :meth:`BatchChain.run`.
    """
    if not isinstance(batch, StateBatch):
        raise InvalidInputError("batch", "a gimbalpin.StateBatch (StateBatch.from_states, "
                                "StateBatch.from_rpy, ...)", type(batch).__name__)
    if not hasattr(rig, "engine"):
        raise InvalidInputError("rig", "a gimbalpin.Rig", type(rig).__name__)
    return rig.engine.chain.run(batch, p_i_w, v_i_w, frames, limits)
