"""The camera's pose and twist as jets of the inputs: the exact Jacobian through the rig.

The chain, each link exact:

1. the state's fields as jets of the input blocks (:mod:`.inputs`): the attitude
   R_WB exp([delta]x) (body) or exp([delta]x) R_WB (world), whose derivative along delta_i is
   R_WB [e_i]x or [e_i]x R_WB;
2. the configuration core (:mod:`gimbalpin.configuration`), its own arithmetic run on jets
   (:data:`~.jet.JET`): the role joints' angles and rates and their derivatives;
3. Pinocchio's tangent dq = (R_WB^T dp, the attitude's body-frame perturbation, the joints'
   d angle), dv = d(R_WB^T v_B, omega_B, joint rates);
4. Pinocchio's derivatives at (q, v): the optical frame O's Jacobian J (``LOCAL``: its pose
   moves as T_WO exp6(J dq)) and its twist's partial derivatives
   (``computeForwardKinematicsDerivatives``, ``getFrameVelocityDerivatives`` in ``LOCAL``), so
   d twist = dV/dq dq + dV/dv dv;
5. O's pose and twist as jets: R_WO with derivative R_WO [J_omega dq]x, p_O with
   R_WO J_v dq, the twist [v_O; omega_O] in O with d twist.

For the Monte Carlo (:mod:`.monte_carlo`) the same camera at N sampled states, by the batch
path: a target in O (:func:`target_in_optical`), rays from O in W (:func:`rays_in_world`).

The tests check every Jacobian against central finite differences of the reference path.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from .. import vectors
from ..errors import InvalidInputError
from ..motion.batch import batch_motion
from .inputs import BLOCKS, InputErrors
from .jet import Jet, constant, derivatives, seed
from .jet_rules import JET

if TYPE_CHECKING:
    from ..model.camera import Intrinsics
    from ..motion.engine import Rig
    from ..state import State, StateBatch

__all__ = ["CameraJets", "Layout", "camera_jets", "layout_for", "rays_in_world",
           "target_in_optical"]

_HAT = np.array([pin.skew(e) for e in np.eye(3)])  # [e_i]x, Pinocchio's skew


@dataclass(frozen=True)
class Layout:
    """Where each input block's directions are among the k of a jet.

    Attributes:
        blocks: block name -> (start, size), in :data:`~.inputs.BLOCKS` order.
        k: the number of directions.
        attitude_frame: the attitude block's tangent space.
    """

    blocks: dict[str, tuple[int, int]]
    k: int
    attitude_frame: str = "world"

    def seed(self, name: str, values: Any) -> Any:
        """``values`` as jets of block ``name``'s directions, or constant jets without it."""
        if name in self.blocks:
            start, size = self.blocks[name]
            v = np.asarray(values, dtype=float)
            if v.size != size:
                raise InvalidInputError(f"uncertainty.{name}", f"{v.size} values", f"{size}")
            return seed(v, start, self.k)
        return constant(values, self.k)

    def columns(self, name: str) -> slice:
        """The columns of block ``name``."""
        start, size = self.blocks[name]
        return slice(start, start + size)


def block_size(name: str, rig: Rig, camera: Intrinsics, errors: InputErrors | None) -> int:
    """The size of block ``name`` for this rig and camera."""
    size = BLOCKS[name][0]
    if size is not None:
        return size
    if name in ("gimbal", "gimbal_rate"):
        return 3 if rig.head == "3-axis" else 2
    if name == "intrinsics":
        given = None if errors is None or name not in errors else errors.covariances[name]
        return 5 if given is not None and given.shape == (5, 5) else 4
    n = len(camera.coefficients)
    if n == 0 and errors is not None and name in errors:
        raise InvalidInputError("uncertainty.distortion", "no distortion errors for a pinhole "
                                "camera (it has no coefficients)", "a distortion block")
    return n


def layout_for(rig: Rig, camera: Intrinsics, names: tuple[str, ...], errors: InputErrors | None
               = None) -> Layout:
    """The layout of blocks ``names`` (in :data:`BLOCKS` order; those of size 0 dropped)."""
    blocks, k = {}, 0
    for name in BLOCKS:
        if name in names:
            n = block_size(name, rig, camera, errors)
            if n:
                blocks[name] = (k, n)
                k += n
    return Layout(blocks, k, "world" if errors is None else errors.attitude_frame)


@dataclass(frozen=True, eq=False)
class CameraJets:
    """O's pose and twist at one state, as jets of a layout's directions.

    Attributes:
        R_wo: (3, 3) jet, O to W; p_o_w: (3,) jet, O's origin in W [m];
        v_o_o, omega_o_o: (3,) jets, O's velocity and angular velocity in O [m/s, rad/s];
        q, v: the nominal Pinocchio configuration and velocity.
    """

    R_wo: Jet
    p_o_w: Jet
    v_o_o: Jet
    omega_o_o: Jet
    q: np.ndarray
    v: np.ndarray


def _rows(R: Jet) -> tuple[tuple[Jet, ...], ...]:
    return tuple(tuple(R[i, j] for j in range(3)) for i in range(3))


def _attitude(R: np.ndarray, layout: Layout) -> Jet:
    der = np.zeros((3, 3, layout.k))
    if "attitude" in layout.blocks:
        start, _ = layout.blocks["attitude"]
        for i in range(3):
            d = R @ _HAT[i] if layout.attitude_frame == "body" else _HAT[i] @ R
            der[:, :, start + i] = d
    return Jet(R, der)


def _gimbal_fields(rig: Rig, state: State, layout: Layout) -> tuple[Any, Any]:
    if rig.head == "3-axis":
        angles = (state.gimbal_yaw, state.gimbal_pitch, state.gimbal_roll)
        rates = (state.gimbal_yaw_rate, state.gimbal_pitch_rate, state.gimbal_roll_rate)
    else:
        angles = (state.gimbal_yaw, state.gimbal_pitch)
        rates = (state.gimbal_yaw_rate, state.gimbal_pitch_rate)
    return layout.seed("gimbal", angles), layout.seed("gimbal_rate", rates)


def camera_jets(rig: Rig, state: State, layout: Layout) -> CameraJets:
    """O's pose and twist at ``state`` with their derivatives (module docstring).

    A 3-axis head's state may give the camera attitude the head holds or its joints' encoder
    angles (``gimbal_joints``): the ``gimbal`` blocks are then the joints' (yaw, pitch, roll).
    """
    solver = rig.engine.solver
    R = np.asarray(state.R_wb)
    Rj = _attitude(R, layout)
    p = layout.seed("position", state.p_b_w)
    vb = layout.seed("velocity", state.v_b_w)
    w = layout.seed("body_rate", state.omega_b_b)
    ga, gr = _gimbal_fields(rig, state, layout)
    rows, wc = _rows(Rj), (w[0], w[1], w[2])
    if rig.head == "3-axis":  # the head's fields in its roles' order: yaw, roll, pitch
        j = solver.joints(rows, wc, ga[0], ga[2], ga[1], gr[0], gr[2], gr[1], state.lock_yaw,
                          bool(state.gimbal_joints), JET, None, "ignore")
    else:
        j = solver.joints(rows, wc, ga[0], ga[1], gr[0], gr[1], state.lock_yaw, JET, None,
                          "ignore")
    q, v = solver.qv(state)
    k = layout.k
    dq, dv = np.zeros((rig.model.nv, k)), np.zeros((rig.model.nv, k))
    dq[0:3] = R.T @ derivatives(p, k)
    if "attitude" in layout.blocks:
        s, _ = layout.blocks["attitude"]
        dq[3:6, s:s + 3] = np.eye(3) if layout.attitude_frame == "body" else R.T
    v_lin = Rj.T @ vb
    dv[0:3] = derivatives(v_lin, k)
    dv[3:6] = derivatives(w, k)
    for idx, angle, rate in zip(solver.iv, j.angles, j.rates, strict=True):
        dq[idx] = derivatives(angle, k)
        dv[idx] = derivatives(rate, k)
    model, data = rig.model, rig.engine.data
    fid = rig.frame_ids["optical_frame"]
    pin.computeForwardKinematicsDerivatives(model, data, q, v, np.zeros(model.nv))
    dV_dq, dV_dv = pin.getFrameVelocityDerivatives(model, data, fid, pin.LOCAL)
    pin.computeJointJacobians(model, data, q)
    oMo = pin.updateFramePlacement(model, data, fid)
    J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
    twist = pin.getFrameVelocity(model, data, fid, pin.LOCAL).vector
    xi = J @ dq
    R_wo, p_o = oMo.rotation.copy(), oMo.translation.copy()
    dR = np.einsum("ab,ibc,ik->ack", R_wo, _HAT, xi[3:6])
    dtw = dV_dq @ dq + dV_dv @ dv
    return CameraJets(Jet(R_wo, dR), Jet(p_o, R_wo @ xi[0:3]), Jet(twist[0:3], dtw[0:3]),
                      Jet(twist[3:6], dtw[3:6]), q, v)


def cross(a: Any, b: Any) -> Any:
    """A x b of (3,) jets or arrays, stacked (:func:`gimbalpin.vectors.cross`'s components)."""
    return np.stack(vectors.cross(a, b))


def point_in_optical(cam: CameraJets, target: Any, target_velocity: Any) -> tuple[Any, Any]:
    """(P, Pdot): the target in O [m] and its velocity relative to O, in O [m/s] (eq. (18)).

    P = R_WO^T (p_t - p_O); Pdot = R_WO^T v_t - v_O - omega_O x P
    (:mod:`gimbalpin.motion.relative`).
    """
    Rt = cam.R_wo.T
    P = Rt @ (target - cam.p_o_w)
    Pd = Rt @ target_velocity - cam.v_o_o - cross(cam.omega_o_o, P)
    return P, Pd


# ------------------------------------------------------------------ many states (Monte Carlo)

def _placed(x: np.ndarray, R: np.ndarray, t: np.ndarray | None, chunk: int = 8192
            ) -> np.ndarray:
    """(n, 3) rows (x - t) R of rows x (n, 3) (t None or zero: x R).

    By columns, ``chunk`` rows at a time (in cache: 2-3x faster at 10^5 rows than whole
    columns), and no BLAS call (whose threads stall for milliseconds on a busy machine).
    """
    out = np.empty(x.shape)
    shift = t is not None and bool(t.any())
    for start in range(0, len(x), chunk):
        xs, o = x[start:start + chunk], out[start:start + chunk]
        d = [xs[:, j] - t[j] if shift else xs[:, j] for j in range(3)]
        for k in range(3):
            o[:, k] = d[0] * R[0, k] + d[1] * R[1, k] + d[2] * R[2, k]
    return out


def target_in_optical(rig: Rig, batch: StateBatch, t: Any, tv: Any
                      ) -> tuple[np.ndarray, np.ndarray]:
    """A target in O at N states, by the batch path (the Monte Carlo's samples).

    Eq. (18) in the batch path's own pass (the target as each state's point) where O is fixed
    on C's joint, moved to O by its placement; else from O's pose and twist.

    Args:
        rig: the rig.
        batch: the N states.
        t: (3,) or (N, 3) the target in W [m].
        tv: (3,) or (N, 3) its velocity in W [m/s].

    Returns:
        (P, Pd), each (N, 3): the target in O [m] and its velocity relative to O, in O [m/s].
    """
    placed = rig.engine.chain.optical_in_camera
    if placed is not None:  # P = R_co^T (p_i_c - t_co), Pd = R_co^T pdot_i_c, as rows
        m = batch_motion(rig, batch, t, tv, frames=("camera",), limits="ignore")
        R, t_co = placed
        return _placed(m.p_i_c, R, t_co), _placed(m.pdot_i_c, R, None)
    o = batch_motion(rig, batch, frames=("optical",), limits="ignore").optical
    RT, p, w, v = o.RT, o.p, o.omega, o.v  # (3, 3, N): RT[k] column k of R_WO; (3, N)
    tw, vw = np.asarray(t, dtype=float), np.asarray(tv, dtype=float)
    rel = (tw[:, None] if tw.ndim == 1 else tw.T) - p
    vr = (vw[:, None] if vw.ndim == 1 else vw.T) - v - np.stack(vectors.cross(w, rel))
    P, Pd = np.empty((len(batch), 3)), np.empty((len(batch), 3))
    for k in range(3):
        P[:, k] = RT[k, 0] * rel[0] + RT[k, 1] * rel[1] + RT[k, 2] * rel[2]
        Pd[:, k] = RT[k, 0] * vr[0] + RT[k, 1] * vr[1] + RT[k, 2] * vr[2]
    return P, Pd


def rays_in_world(rig: Rig, batch: StateBatch, ray: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """O's origin and rays from O at N states, by the batch path (the Monte Carlo's samples).

    C's pose and O's placement in C where O is fixed on C's joint, else O's pose.

    Args:
        rig: the rig.
        batch: the N states.
        ray: (3,) one ray for all states or (3, N) one each, in O.

    Returns:
        (p_O, d_W), each (3, N): O's origin in W [m] and the rays in W.
    """
    placed = rig.engine.chain.optical_in_camera
    if placed is not None:
        c = batch_motion(rig, batch, frames=("camera",), limits="ignore").camera
        R, t_co = placed
        ray = sum(R[:, k, None] * ray[k] for k in range(3)) if ray.ndim == 2 else R @ ray
        p = c.p if not t_co.any() else c.p + sum(c.RT[k] * t_co[k] for k in range(3))
    else:
        c = batch_motion(rig, batch, frames=("optical",), limits="ignore").optical
        p = c.p
    RT = c.RT  # (3, 3, N): RT[k] column k of the rotation to W
    return p, RT[0] * ray[0, ...] + RT[1] * ray[1, ...] + RT[2] * ray[2, ...]
