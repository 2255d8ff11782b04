"""The batch path: many states at once, vectorised over N, for any rig the configs accept.

Built once per rig from the Pinocchio model's own joint placements, joint axes and frame
placements (nothing specific to the default rig), :class:`BatchKinematics` computes for N states
the stabilizer angles and rates, and the pose and twist of S, C and O, with numpy operations on
arrays of length N (no Python loop over states). It agrees with the single-state Pinocchio path
(:func:`gimbalpin.kinematics.camera_motion`) to round-off; ``tests/test_batch.py`` checks 1e-12.

How (all in world axes, rotations kept as their three columns, each an (N, 3) array):

1. Stabilizer angles: the two-cone levelling solution of :mod:`gimbalpin.stabilizer`, evaluated
   on all states at once, the branch nearest the body's heading chosen per state.
2. Poses: walk the joints from the body in model order; a fixed placement rotates the columns
   by a constant matrix and moves the origin; a revolute joint about a coordinate axis turns two
   columns by its angle (a general axis uses Rodrigues' formula); held joints are constants.
3. Stabilizer rates: S's angular velocity is omega_B + a1 qdot1 + a2 qdot2 (world axes); its
   world-x and world-y parts vanish: a 2x2 system per state, solved in closed form.
4. Twists of a frame F: omega_F = omega_B + sum_k a_k qdot_k and
   v_F = v_B + omega_B x (p_F - p_B) + sum_k (a_k qdot_k) x (p_F - p_k) over the revolute joints
   k that carry F (a_k the world axis, p_k the joint origin).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..configuration.stabilizer import STABILIZER_SINGULARITY_TOL
from ..errors import InvalidInputError, SingularityError
from ..state import StateBatch

if TYPE_CHECKING:
    from ..model.rig import Rig

__all__ = ["BatchFrame", "BatchKinematics", "BatchResult", "batch_motion"]

_ROLES = ("stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch")
_FRAMES = {"stabilizer": "stabilizer_frame", "camera": "camera_frame", "optical": "optical_frame"}
_LIMIT_TOL = 1e-12

# Internally every vector field is stored "structure of arrays": shape (3, N), each row a
# contiguous array over the states; a rotation is its three columns, each (3, N).
Cols = tuple[np.ndarray, np.ndarray, np.ndarray]


def _apply_const(cols: Cols, M: np.ndarray) -> Cols:
    """Columns of R @ M for a constant (3, 3) M (skipping zero and unit entries)."""
    if np.array_equal(M, np.eye(3)):
        return cols
    out = []
    for k in range(3):
        acc = None
        for i in range(3):
            m = M[i, k]
            if m == 0.0:
                continue
            term = cols[i] if m == 1.0 else (-cols[i] if m == -1.0 else cols[i] * m)
            acc = term.copy() if acc is None else acc + term
        out.append(acc if acc is not None else np.zeros_like(cols[0]))
    return out[0], out[1], out[2]


def _vec_const(cols: Cols, t: np.ndarray) -> np.ndarray:
    """R @ t for a constant (3,) t, shape (3, N)."""
    acc = None
    for i in range(3):
        if t[i] != 0.0:
            term = cols[i] * t[i]
            acc = term if acc is None else acc + term
    return acc if acc is not None else np.zeros_like(cols[0])


def _rotate(cols: Cols, axis: np.ndarray, c: np.ndarray, s: np.ndarray) -> Cols:
    """Columns of R @ Rot(axis, q) given c = cos q, s = sin q, each (N,)."""
    k = int(np.flatnonzero(np.abs(axis) > 0.5)[0]) if np.count_nonzero(axis) == 1 else -1
    if k >= 0:  # a coordinate axis, +1 or -1
        sign = float(np.sign(axis[k]))
        i, j = (k + 1) % 3, (k + 2) % 3
        ss = s * sign
        ci = cols[i] * c + cols[j] * ss
        cj = cols[j] * c - cols[i] * ss
        out = [cols[0], cols[1], cols[2]]
        out[i], out[j] = ci, cj
        return out[0], out[1], out[2]
    K = pin.skew(axis)
    a, b = _apply_const(cols, K), _apply_const(cols, K @ K)
    one_c = 1.0 - c
    return (cols[0] + s * a[0] + one_c * b[0], cols[1] + s * a[1] + one_c * b[1],
            cols[2] + s * a[2] + one_c * b[2])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (3, N) arrays (or a (3,) constant with a (3, N) array)."""
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (3, N) arrays (or a (3,) constant), shape (N,)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _const(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=float).reshape(3, 1)


class BatchFrame:
    """Pose and twist of one rig frame F for N states (frames and units as in FrameMotion).

    Stored "structure of arrays" (``RT[k, i, n] = R_wf[n, i, k]``, vectors (3, N)); the
    attributes below are views in the usual layout, made without copying.

    Attributes:
        R_wf: (N, 3, 3) rotation F to W.
        p_f_w: (N, 3) origin of F in W [m].
        omega_f_w: (N, 3) angular velocity of F in W axes [rad/s].
        v_f_w: (N, 3) velocity of F's origin in W axes [m/s] (LOCAL_WORLD_ALIGNED linear part).
    """

    def __init__(self, RT: np.ndarray, p: np.ndarray, omega: np.ndarray, v: np.ndarray) -> None:
        self.RT, self.p, self.omega, self.v = RT, p, omega, v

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
    def twist_local_world_aligned(self) -> np.ndarray:
        """(N, 6) [v_f_w; omega_f_w] (``pin.LOCAL_WORLD_ALIGNED``)."""
        return np.concatenate([self.v_f_w, self.omega_f_w], axis=1)

    @property
    def twist_local(self) -> np.ndarray:
        """(N, 6) [v_f_f; omega_f_f], both in F's axes (``pin.LOCAL``)."""
        v = np.einsum("nji,nj->ni", self.R_wf, self.v_f_w)
        w = np.einsum("nji,nj->ni", self.R_wf, self.omega_f_w)
        return np.concatenate([v, w], axis=1)

    @property
    def twist_world(self) -> np.ndarray:
        """(N, 6) spatial twist in W (``pin.WORLD``): [v_f_w + p_f_w x omega_f_w; omega_f_w]."""
        return np.concatenate([self.v_f_w + np.cross(self.p_f_w, self.omega_f_w),
                               self.omega_f_w], axis=1)

    def point_position(self, p_i_w: Any) -> np.ndarray:
        """(N, 3) points in F [m]; ``p_i_w`` is one (3,) point for all states or (N, 3)."""
        d = np.asarray(p_i_w, dtype=float) - self.p_f_w
        return np.einsum("nji,nj->ni", self.R_wf, d)

    def point_velocity(self, p_i_w: Any, v_i_w: Any = None) -> np.ndarray:
        """(N, 3) velocity of the point(s) relative to F, in F [m/s] (eq. (18) + moving term).

        ``p_i_w``: (3,) or (N, 3) [m]; ``v_i_w``: None, (3,) or (N, 3) [m/s], in W.
        """
        d = np.asarray(p_i_w, dtype=float) - self.p_f_w
        rel = -self.v_f_w - np.cross(self.omega_f_w, d)
        if v_i_w is not None:
            rel = rel + np.asarray(v_i_w, dtype=float)
        return np.einsum("nji,nj->ni", self.R_wf, rel)


@dataclass(frozen=True, eq=False)
class BatchResult:
    """What :meth:`BatchKinematics.run` computes for N states.

    Attributes:
        stabilizer_angles: (N, 2) [stabilizer_roll, stabilizer_pitch] [rad].
        stabilizer_rates: (N, 2) their rates [rad/s].
        stabilizer, camera, optical: :class:`BatchFrame` of S, C, O.
        p_i_c: (N, 3) the point(s) in C [m], if points were given, else None.
        pdot_i_c: (N, 3) their velocity relative to C, in C [m/s], else None.
    """

    stabilizer_angles: np.ndarray
    stabilizer_rates: np.ndarray
    stabilizer: BatchFrame | None
    camera: BatchFrame
    optical: BatchFrame | None
    p_i_c: np.ndarray | None = None
    pdot_i_c: np.ndarray | None = None


class BatchKinematics:
    """The rig's kinematic chain as vectorised numpy operations (module docstring).

    Args:
        rig: the rig (only its model and roles are read; its Data buffer is not used).
    """

    def __init__(self, rig: Rig) -> None:
        model = rig.model
        self.rig = rig
        self.geometry = rig.stabilizer
        data = model.createData()
        pin.forwardKinematics(model, data, rig.neutral)
        role_of = {rig.joints[r].joint_id: r for r in _ROLES}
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
        self._supports = {name: [j for j in model.supports[pj] if j in role_of]
                          for name, (pj, _, _) in self._frames.items()}
        self._stab_ids = (rig.joints["stabilizer_roll"].joint_id,
                          rig.joints["stabilizer_pitch"].joint_id)
        g = self.geometry
        # The note's order (roll about x, then pitch about y, no rotated placements): the
        # two-cone solution reduces to -roll, -pitch of R_wb, whose cosines and sines are ratios
        # of R_wb's entries: no trigonometry needed (a structure-exploiting fast path; the
        # general solution serves every other rig and is tested equal on this one).
        self._note_order = (
            g.outer == "stabilizer_roll" and np.array_equal(g.A1, np.eye(3))
            and np.array_equal(g.A2, np.eye(3)) and np.array_equal(g.A3, np.eye(3))
            and np.array_equal(g.a1, [1.0, 0.0, 0.0]) and np.array_equal(g.b, [0.0, 1.0, 0.0])
        )

    # ------------------------------------------------------------------ stabilizer angles
    def _note_order_angles(self, Rc: Cols) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                    dict[str, tuple[np.ndarray, np.ndarray]]]:
        """q_roll = -roll, q_pitch = -pitch (eq. (3)) with their cosines and sines."""
        r20, r21, r22 = Rc[0][2], Rc[1][2], Rc[2][2]
        cp = np.sqrt(r21 * r21 + r22 * r22)  # cos(pitch) >= 0 (np.hypot is 8x slower here)
        with np.errstate(invalid="ignore", divide="ignore"):
            cr, sr = r22 / cp, r21 / cp
        q_roll = -np.arctan2(r21, r22)
        q_pitch = -np.arctan2(-r20, cp)
        r00, r10 = Rc[0][0], Rc[0][1]
        margin = np.sqrt(r00 * r00 + r10 * r10)  # = cos(pitch): the heading's horizontal size
        trig = {"stabilizer_roll": (cr, -sr), "stabilizer_pitch": (cp, r20)}
        return q_roll, q_pitch, margin, trig

    def _stabilizer_angles(self, Rc: Cols, R_wb_row2: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Two-cone levelling on all states; ``Rc``: R_wb's columns (3, N) each."""
        g = self.geometry
        a, b, u = _const(g.a1), _const(g.b), _const(g.u)
        w = g.A1.T @ R_wb_row2  # (3, N): world up in the outer joint's frame
        ab = float(g.a1 @ g.b)
        den = 1.0 - ab * ab
        aw, bu = _dot(a, w), float(g.b @ g.u)
        alpha = (aw - ab * bu) / den
        beta = (bu - ab * aw) / den
        n = _const(np.cross(g.a1, g.b))
        c0 = alpha * a + beta * b
        gamma2 = (1.0 - _dot(c0, c0)) / float(n[:, 0] @ n[:, 0])
        reach = gamma2 >= -1e-9
        gamma = np.sqrt(np.maximum(gamma2, 0.0))
        forward = _vec_const(Rc, g.x_s_b)
        a2 = g.A2.T @ g.b
        cands = []
        for sign in (1.0, -1.0):
            c = c0 + (sign * gamma) * n
            bc, ac, wc, uc = _dot(b, c), _dot(a, c), _dot(w, c), _dot(u, c)
            q2 = np.arctan2(_dot(b, _cross(u, c)), uc - bu * bc)
            q1 = -np.arctan2(_dot(a, _cross(w, c)), wc - aw * ac)
            cols = _apply_const(Rc, g.A1)
            cols = _rotate(cols, g.a1, np.cos(q1), np.sin(q1))
            cols = _apply_const(cols, g.A2)
            cols = _rotate(cols, a2, np.cos(q2), np.sin(q2))
            x_s = _apply_const(cols, g.A3)[0]
            cands.append((x_s[0] * forward[0] + x_s[1] * forward[1], q1, q2))
        (s1, q1a, q2a), (s2, q1b, q2b) = cands
        first = s1 >= s2
        q_outer = np.where(first, q1a, q1b)
        q_inner = np.where(first, q2a, q2b)
        margin = np.where(reach, 0.5 * np.abs(s1 - s2), 0.0)
        if g.outer == "stabilizer_roll":
            return q_outer, q_inner, margin
        return q_inner, q_outer, margin

    # ------------------------------------------------------------------ the run
    #: States per block: arrays of this length stay in cache (measured: 8192 is ~1.6x faster
    #: than one pass over 1e5 states, whose temporaries spill to memory).
    BLOCK = 8192

    def run(self, batch: StateBatch, p_i_w: Any = None, v_i_w: Any = None,
            frames: tuple[str, ...] = ("stabilizer", "camera", "optical")) -> BatchResult:
        """Stabilizer, frames S, C, O and (optionally) point velocities for N states.

        Args:
            batch: the states.
            p_i_w: None, one point (3,) for every state, or one per state (N, 3) [m], in W.
            v_i_w: None, (3,) or (N, 3) point velocity in W [m/s].
            frames: which of "stabilizer", "camera", "optical" to return (the others are None
                in the result; the camera is always computed).

        Raises:
            SingularityError: a state at the stabilizer's singularity (the message gives its
                index).
            JointLimitError: a gimbal angle outside its limits, when the rig enforces them.
        """
        n = len(batch)
        self._check_limits(batch)
        if p_i_w is not None:
            p_i_w = self._points(p_i_w, n, "point.position")
        if v_i_w is not None:
            v_i_w = self._points(v_i_w, n, "point.velocity")
        names = ["camera"] + [f for f in ("stabilizer", "optical") if f in frames]
        out = {f: BatchFrame(np.empty((3, 3, n)), np.empty((3, n)), np.empty((3, n)),
                             np.empty((3, n))) for f in names}
        angles, rates = np.empty((n, 2)), np.empty((n, 2))
        pc = pv = None
        if p_i_w is not None:
            pc, pv = np.empty((3, n)), np.empty((3, n))
        for start in range(0, n, self.BLOCK):
            sl = slice(start, start + self.BLOCK)
            sub = StateBatch.__new__(StateBatch)  # slices of validated arrays: no re-check
            for name in ("p_b_w", "R_wb", "v_b_w", "omega_b_b", "alpha", "beta", "alpha_dot",
                         "beta_dot"):
                object.__setattr__(sub, name, getattr(batch, name)[sl])

            def part(x: Any, sl: slice = sl) -> Any:
                return x[sl] if x is not None and np.ndim(x) == 2 else x

            self._run_block(sub, part(p_i_w), part(v_i_w), names, start, sl, out, angles,
                            rates, pc, pv)
        return BatchResult(
            stabilizer_angles=angles, stabilizer_rates=rates, stabilizer=out.get("stabilizer"),
            camera=out["camera"], optical=out.get("optical"),
            p_i_c=None if pc is None else pc.T, pdot_i_c=None if pv is None else pv.T,
        )

    def _run_block(self, batch: StateBatch, p_i_w: Any, v_i_w: Any, names: list[str],
                   offset: int, sl: slice, out: dict[str, BatchFrame], angles: np.ndarray,
                   rates: np.ndarray, pc: np.ndarray | None, pv: np.ndarray | None) -> None:
        Rt = np.ascontiguousarray(batch.R_wb.transpose(2, 1, 0))  # Rt[k] = column k, (3, N)
        Rc: Cols = (Rt[0], Rt[1], Rt[2])
        row2 = np.stack([Rt[0][2], Rt[1][2], Rt[2][2]])  # R_wb^T e_z, (3, N)
        trig: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        mode = self.rig.settings.stabilizer_mode
        m = len(batch)
        if mode == "none":
            q_roll, q_pitch, margin = np.zeros(m), np.zeros(m), np.ones(m)
            trig = {r: (np.ones(m), np.zeros(m)) for r in ("stabilizer_roll", "stabilizer_pitch")}
        elif self._note_order:
            q_roll, q_pitch, margin, trig = self._note_order_angles(Rc)
        else:
            q_roll, q_pitch, margin = self._stabilizer_angles(Rc, row2)
        bad = np.flatnonzero(margin < STABILIZER_SINGULARITY_TOL)
        if bad.size:
            raise SingularityError(
                f"the stabilizer's levelling (state {offset + int(bad[0])})",
                float(margin[bad[0]]), STABILIZER_SINGULARITY_TOL,
                "the body's x axis is (nearly) vertical there, or the mechanism at its flip",
            )
        angle = {"stabilizer_roll": q_roll, "stabilizer_pitch": q_pitch,
                 "gimbal_yaw": batch.alpha, "gimbal_pitch": batch.beta}
        p_b = np.ascontiguousarray(batch.p_b_w.T)
        w_b = batch.omega_b_b.T
        omega_b = Rc[0] * w_b[0] + Rc[1] * w_b[1] + Rc[2] * w_b[2]  # R_wb omega_b_b, (3, N)
        state: dict[int, tuple[Cols, np.ndarray]] = {1: (Rc, p_b)}
        axis_w: dict[int, np.ndarray] = {}
        origin: dict[int, np.ndarray] = {}
        yaw_sign = 1.0
        for j, parent, Rm, tm, role, axis in self._steps:
            cols, p = state[parent]
            if np.any(tm):
                p = p + _vec_const(cols, tm)
            cols = _apply_const(cols, Rm)
            if role is not None:
                axis_w[j] = _vec_const(cols, axis)
                origin[j] = p
                if role == "gimbal_yaw" and mode == "lock":  # head at lock_yaw + alpha
                    yaw_sign = np.where(axis_w[j][2] > 0, 1.0, -1.0)
                    heading = np.arctan2(cols[0][1], cols[0][0])
                    target = self.rig.settings.lock_yaw + batch.alpha - heading
                    angle[role] = np.remainder(yaw_sign * target + np.pi, 2 * np.pi) - np.pi
                    self._check_yaw_limits(angle[role], offset)
                if role in trig:
                    c, s_ = trig[role]
                else:
                    q = angle[role]
                    c, s_ = np.cos(q), np.sin(q)
                cols = _rotate(cols, axis, c, s_)
            state[j] = (cols, p)
        # stabilizer rates from the levelling constraint
        a1, a2 = axis_w[self._stab_ids[0]], axis_w[self._stab_ids[1]]
        det = a1[0] * a2[1] - a1[1] * a2[0]
        if mode == "none":
            det = np.ones(m)
        bad = np.flatnonzero(np.abs(det) < STABILIZER_SINGULARITY_TOL)
        if bad.size:
            raise SingularityError(
                f"the stabilizer's levelling constraint (state {offset + int(bad[0])})",
                float(abs(det[bad[0]])), STABILIZER_SINGULARITY_TOL,
                "pitch at +-90 deg; perturb the attitude",
            )
        if mode == "none":
            rate_roll, rate_pitch = np.zeros(m), np.zeros(m)
        else:
            bx, by = -omega_b[0], -omega_b[1]
            rate_roll = (a2[1] * bx - a2[0] * by) / det
            rate_pitch = (a1[0] * by - a1[1] * bx) / det
        yaw_rate = batch.alpha_dot
        if mode == "lock":  # the yaw joint makes up S's own yaw rate
            omega_s_z = omega_b[2] + a1[2] * rate_roll + a2[2] * rate_pitch
            yaw_rate = yaw_sign * (batch.alpha_dot - omega_s_z)
        rate = {self._stab_ids[0]: rate_roll, self._stab_ids[1]: rate_pitch,
                self.rig.joints["gimbal_yaw"].joint_id: yaw_rate,
                self.rig.joints["gimbal_pitch"].joint_id: batch.beta_dot}
        v_b = batch.v_b_w.T

        def frame(name: str) -> tuple[Cols, np.ndarray]:
            pj, Rf, tf = self._frames[name]
            cols, p = state[pj]
            if np.any(tf):
                p = p + _vec_const(cols, tf)
            cols = _apply_const(cols, Rf)
            omega = omega_b.copy()
            v = v_b + _cross(omega_b, p - p_b)
            for k in self._supports[name]:
                w_k = axis_w[k] * rate[k]
                omega += w_k
                v += _cross(w_k, p - origin[k])
            f = out[name]
            for k in range(3):
                f.RT[k][:, sl] = cols[k]
            f.p[:, sl], f.omega[:, sl], f.v[:, sl] = p, omega, v
            return cols, p

        for name in names:
            cols, p = frame(name)
            if name == "camera" and pc is not None and pv is not None:
                cam = out["camera"]
                d = (p_i_w.T if p_i_w.ndim == 2 else p_i_w.reshape(3, 1)) - p
                rel = _cross(d, cam.omega[:, sl])  # -omega x d
                rel -= cam.v[:, sl]
                if v_i_w is not None:
                    rel += v_i_w.T if v_i_w.ndim == 2 else v_i_w.reshape(3, 1)
                for k in range(3):
                    pc[k, sl] = _dot(cols[k], d)
                    pv[k, sl] = _dot(cols[k], rel)
        angles[sl, 0], angles[sl, 1] = q_roll, q_pitch
        rates[sl, 0], rates[sl, 1] = rate_roll, rate_pitch

    @staticmethod
    def _points(value: Any, n: int, field: str) -> np.ndarray:
        arr = np.asarray(value, dtype=float)
        if arr.shape not in ((3,), (n, 3)):
            raise InvalidInputError(field, f"one point (3,) or one per state ({n}, 3)",
                                    f"shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InvalidInputError(field, "finite numbers (no NaN or infinity)")
        return arr

    def _check_yaw_limits(self, yaw: np.ndarray, offset: int) -> None:
        rig = self.rig
        if not rig.settings.enforce_limits:
            return
        from ..model.rig import JointLimitError

        s = rig.joints["gimbal_yaw"]
        out = np.flatnonzero((yaw < s.lower - _LIMIT_TOL) | (yaw > s.upper + _LIMIT_TOL))
        if out.size:
            i = int(out[0])
            raise JointLimitError(f"gimbal.yaw[{offset + i}] (locked)", s.name, float(yaw[i]),
                                  s.lower, s.upper)

    def _check_limits(self, batch: StateBatch) -> None:
        rig = self.rig
        if not rig.settings.enforce_limits:
            return
        from ..model.rig import JointLimitError

        checks = [("gimbal_pitch", batch.beta, "gimbal.pitch")]
        if rig.settings.stabilizer_mode != "lock":  # lock: the joint's own angle, checked later
            checks.insert(0, ("gimbal_yaw", batch.alpha, "gimbal.yaw"))
        for role, values, fld in checks:
            s = rig.joints[role]
            out = np.flatnonzero((values < s.lower - _LIMIT_TOL) | (values > s.upper + _LIMIT_TOL))
            if out.size:
                i = int(out[0])
                raise JointLimitError(f"{fld}[{i}]", s.name, float(values[i]), s.lower, s.upper)


def batch_motion(rig: Rig, batch: StateBatch, p_i_w: Any = None, v_i_w: Any = None
                 ) -> BatchResult:
    """One-call form of :class:`BatchKinematics` (cached on the rig)."""
    cache = getattr(rig, "_batch_kinematics", None)
    if cache is None:
        cache = BatchKinematics(rig)
        rig._batch_kinematics = cache  # type: ignore[attr-defined]
    return cache.run(batch, p_i_w, v_i_w)
