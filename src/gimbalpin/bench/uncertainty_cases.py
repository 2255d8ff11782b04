"""Cases (l) and (m), issue 21: the uncertainty's first order and its Monte Carlo.

On the bundled rig with a plumb_bob lens (:data:`gimbalpin.bench.flow_cases.LENS` on its
1920x1080 camera), one flight state (:func:`bench_state`, 60 m up, the camera 40 deg down):

(l) first-order propagation against the quantity alone, one state (issue 21: within 5x):

* ``l-pixel``: :func:`gimbalpin.uncertainty.pixel_uncertainty` of a target (moving) with the
  errors of every block of the state (:data:`STATE_ERRORS`: attitude, position, velocity,
  body rate, gimbal angles and rates) against the pixel and its rate alone,
  :func:`gimbalpin.camera_motion` + :func:`gimbalpin.image_motion`;
* ``l-locate``: :func:`gimbalpin.uncertainty.locate_uncertainty` of a pixel with the state's
  blocks a located point depends on (attitude, position, gimbal) against
  :func:`gimbalpin.sensor.locate.locate`;
* ``l-pixel-every``, ``l-locate-every``: the same with every block given (the camera's
  intrinsics and distortion, the target, the pixel, the ground's height too): no target.

(m) Monte Carlo of :data:`SAMPLES` samples (the same errors) against as many batch
evaluations (issue 21: within 2x): the baseline is :func:`gimbalpin.batch_motion` of the
Monte Carlo's own perturbed states with the point (the target, or the located point) as each
state's point, its position moved from C to O, and its pixel by
:func:`gimbalpin.motion.lens.project`; rows ``m-pixel`` (:func:`~gimbalpin.uncertainty.
monte_carlo_pixel`) and ``m-locate`` (:func:`~gimbalpin.uncertainty.monte_carlo_locate`), and
``m-draws-pixel``, ``m-draws-locate`` (no target): the samples' normal draws alone (numpy's
``Generator.standard_normal``, as many numbers as the Monte Carlo draws) against the same
baseline, the floor under the Monte Carlo's ratio.

Each case first checks its candidate against the reference path: the first order's values
equal the quantity's (1e-12) and its Jacobian along a random direction of the state's blocks
equals central differences of the reference path (1e-6, scaled by max(1, |J v|)); a few
Monte Carlo samples equal the reference path at their own perturbed inputs (1e-10).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from ..model.camera import Intrinsics
from ..motion import lens
from ..motion.batch import batch_motion
from ..motion.engine import Rig
from ..motion.kinematics import camera_motion
from ..motion.optics import image_motion
from ..sensor.locate import locate
from ..state import State, StateBatch
from ..uncertainty import (
    InputErrors,
    locate_uncertainty,
    monte_carlo_locate,
    monte_carlo_pixel,
    pixel_uncertainty,
)
from ..uncertainty.ground import LOCATE_BLOCKS
from ..uncertainty.image import PIXEL_BLOCKS
from ..uncertainty.sampling import draws, perturbed_states
from .flow_cases import LENS
from .timing import BenchError, check_equal, ratio_row
from .track_cases import matched_pair

__all__ = ["EVERY_ERRORS", "FIRST_ORDER_TARGET", "MONTE_CARLO_TARGET", "SAMPLES",
           "STATE_ERRORS", "bench_state", "case_uncertainty"]

#: Issue 21's targets: first order within 5x the quantity, 10^5 samples within 2x as many
#: batch evaluations.
FIRST_ORDER_TARGET = 5.0
MONTE_CARLO_TARGET = 2.0
#: The Monte Carlo's samples (issue 21's N, quick or not).
SAMPLES = 100_000
_DEG = math.pi / 180.0
#: Standard deviations of the state's blocks (SI units): a flight controller's EKF and a
#: gimbal's encoders.
STATE_ERRORS = {"attitude": 0.5 * _DEG, "position": 2.0, "velocity": 0.3,
                "body_rate": 0.5 * _DEG, "gimbal": 0.2 * _DEG, "gimbal_rate": 0.5 * _DEG}
#: And of the other blocks (every block rows).
EVERY_ERRORS = {**STATE_ERRORS, "intrinsics": 2.0, "distortion": 0.002, "target": 1.0,
                "target_velocity": 0.2, "pixel": 1.0, "ground_height": 1.0}
#: The located pixel [px] and the ground's height [m].
_PIXEL = (1210.0, 730.0)
_GROUND = 0.0
_STEP = 1e-6


def bench_state() -> State:
    """The benchmarks' flight state: 60 m up, moving and turning, the camera 40 deg down."""
    return State.from_rpy([12.0, -7.0, 60.0], [0.04, -0.06, 0.6], [8.0, 2.0, 0.3],
                          [0.05, -0.03, 0.12], gimbal_yaw=0.15, gimbal_pitch=0.7,
                          gimbal_yaw_rate=0.05, gimbal_pitch_rate=-0.02)


def _errors(blocks: tuple[str, ...], table: dict[str, float]) -> InputErrors:
    return InputErrors.from_std(**{b: table[b] for b in blocks if b in table})


def _camera(rig: Rig) -> Intrinsics:
    return rig.intrinsics.with_lens(**LENS)


def _target(rig: Rig, state: State) -> tuple[np.ndarray, np.ndarray]:
    """A target 80 m along a ray off the optical axis (in the image), moving at 1.5 m/s."""
    o = camera_motion(rig, state).optical
    d = np.array([0.12, -0.08, 1.0])
    return o.p_f_w + 80.0 * o.R_wf @ (d / np.linalg.norm(d)), np.array([1.5, -0.5, 0.0])


def _perturbed(state: State, x: np.ndarray) -> State:
    """The state with x (16: attitude in W, position, velocity, body rate, gimbal, rates)."""
    return State.from_matrix(state.p_b_w + x[3:6], pin.exp3(x[0:3]) @ state.R_wb,
                             state.v_b_w + x[6:9], state.omega_b_b + x[9:12],
                             state.gimbal_yaw + x[12], state.gimbal_pitch + x[13],
                             state.gimbal_yaw_rate + x[14], state.gimbal_pitch_rate + x[15],
                             state.lock_yaw)


#: Where each block of the state is in the input vector x of :func:`_perturbed`.
_STATE_AT = {"attitude": slice(0, 3), "position": slice(3, 6), "velocity": slice(6, 9),
             "body_rate": slice(9, 12), "gimbal": slice(12, 14), "gimbal_rate": slice(14, 16)}


def _directional(name: str, f: Any, jac: np.ndarray, layout: Any) -> None:
    """J v against central differences of the reference ``f`` (a random v, the state's blocks).

    ``layout``: the Jacobian's columns (blocks of the state outside it stay unperturbed).
    """
    v = np.random.default_rng(21).standard_normal(16)
    full, x = np.zeros(layout.k), np.zeros(16)
    for block, at in _STATE_AT.items():
        if block in layout.blocks:
            full[layout.columns(block)] = x[at] = v[at]
    want = (f(_STEP * x) - f(-_STEP * x)) / (2 * _STEP)
    check_equal(name, jac @ full, want, 1e-6)


def _first_order(rig: Rig, state: State, camera: Intrinsics, repeats: int, inner: int
                 ) -> list[dict[str, Any]]:
    """(l) the rows of the module docstring, checked first."""
    t, tv = _target(rig, state)
    out = []
    for every in (False, True):
        table, tail = (EVERY_ERRORS, "-every") if every else (STATE_ERRORS, "")
        errors = _errors(PIXEL_BLOCKS, table)
        pu = pixel_uncertainty(rig, state, t, tv, errors, camera)
        im = image_motion(camera_motion(rig, state), t, tv, camera)
        check_equal("(l) the first order's pixel", pu.pixel.value, im.uv[0])
        check_equal("(l) the first order's pixel rate", pu.pixel_rate.value, im.uv_dot[0])

        def pixel_rate(x: np.ndarray) -> np.ndarray:
            m = image_motion(camera_motion(rig, _perturbed(state, x)), t, tv, camera)
            return np.concatenate([m.uv[0], m.uv_dot[0]])

        layout = pu.pixel.layout
        _directional("(l) the first order's pixel Jacobian", pixel_rate, np.concatenate(
            [pu.pixel.jacobian, pu.pixel_rate.jacobian]), layout)
        c, b = matched_pair(lambda e=errors: pixel_uncertainty(rig, state, t, tv, e, camera),
                            lambda: image_motion(camera_motion(rig, state), t, tv, camera),
                            inner, repeats)
        what = "every block" if every else "state errors"
        out.append(ratio_row("l", f"l-pixel{tail}", f"first order, pixel and rate ({what}) vs "
                             "computing them", c, b, None if every else FIRST_ORDER_TARGET,
                             k=layout.k))
        errors = _errors(LOCATE_BLOCKS, table)
        gu = locate_uncertainty(rig, state, _PIXEL, _GROUND, errors, camera)
        check_equal("(l) the first order's located point", gu.point.value,
                    locate(rig, state, _PIXEL, None, _GROUND, camera).point_w)

        def located(x: np.ndarray) -> np.ndarray:
            return locate(rig, _perturbed(state, x), _PIXEL, None, _GROUND, camera).point_w

        layout = gu.point.layout
        _directional("(l) the first order's located Jacobian", located, gu.point.jacobian,
                     layout)
        c, b = matched_pair(
            lambda e=errors: locate_uncertainty(rig, state, _PIXEL, _GROUND, e, camera),
            lambda: locate(rig, state, _PIXEL, None, _GROUND, camera), inner, repeats)
        out.append(ratio_row("l", f"l-locate{tail}", f"first order, located point ({what}) vs "
                             "locate", c, b, None if every else FIRST_ORDER_TARGET,
                             k=layout.k))
    return out


def _evaluations(rig: Rig, batch: StateBatch, point: np.ndarray, camera: Intrinsics,
                 velocity: np.ndarray | None = None) -> Any:
    """The baseline: the batch path with ``point`` at every state, in O, through the lens.

    With ``velocity`` (the point's, in W), its pixel velocity too, as the Monte Carlo gives it
    (:func:`gimbalpin.motion.lens.pixel_velocity`: the lens's exact Jacobian times its
    velocity in O, one compiled pass): the batch evaluation of the same two outputs.
    """
    R, t_co = rig.engine.chain.optical_in_camera
    m = batch_motion(rig, batch, point, velocity, frames=("camera",), limits="ignore")
    pc = m.p_i_c
    d = [pc[:, j] - t_co[j] for j in range(3)]
    P = np.empty(pc.shape)
    for k in range(3):  # R_co^T (p_i_c - t_co) by columns (no BLAS call: its threads stall)
        P[:, k] = d[0] * R[0, k] + d[1] * R[1, k] + d[2] * R[2, k]
    if velocity is None:
        return lens.project(camera, P).uv
    vc = m.pdot_i_c
    Pd = np.empty(pc.shape)
    for k in range(3):
        Pd[:, k] = vc[:, 0] * R[0, k] + vc[:, 1] * R[1, k] + vc[:, 2] * R[2, k]
    return lens.project(camera, P).uv, lens.pixel_velocity(camera, P, Pd)


def _monte_carlo(rig: Rig, state: State, camera: Intrinsics, n: int, repeats: int
                 ) -> list[dict[str, Any]]:
    """(m) the rows of the module docstring, checked first."""
    t, tv = _target(rig, state)
    frame = "world"
    out = []
    for name, blocks in (("pixel", PIXEL_BLOCKS), ("locate", LOCATE_BLOCKS)):
        errors = _errors(blocks, STATE_ERRORS)
        d = draws(errors, rig, camera, blocks, n, np.random.default_rng(0))
        batch = perturbed_states(state, d, n, frame, False)
        numbers = sum(a.shape[1] for a in d.values())
        if name == "pixel":
            point = t

            def run(e: InputErrors = errors) -> Any:
                return monte_carlo_pixel(rig, state, t, tv, e, n, 0, camera)

            uv, uvd = run()
            for i in range(0, n, n // 7):
                im = image_motion(camera_motion(rig, batch[i]), t, tv, camera)
                check_equal("(m) a Monte Carlo sample's pixel", uv.values[i], im.uv[0], 1e-10)
                check_equal("(m) a Monte Carlo sample's pixel rate", uvd.values[i],
                            im.uv_dot[0], 1e-10)
        else:
            point = locate(rig, state, _PIXEL, None, _GROUND, camera).point_w

            def run(e: InputErrors = errors) -> Any:
                return monte_carlo_locate(rig, state, _PIXEL, _GROUND, e, n, 0, camera)

            got = run()
            for i in range(0, n, n // 7):
                check_equal("(m) a Monte Carlo sample's located point", got.values[i],
                            locate(rig, batch[i], _PIXEL, None, _GROUND, camera).point_w,
                            1e-10)
        if rig.engine.chain.optical_in_camera is None:  # pragma: no cover - the bundled rig's
            raise BenchError("(m) the bundled rig's optical frame is not fixed on its camera")

        moving = tv if name == "pixel" else None

        def base(batch: StateBatch = batch, point: np.ndarray = point, v: Any = moving) -> Any:
            return _evaluations(rig, batch, point, camera, v)

        if not np.all(np.isfinite(base())):
            raise BenchError(f"(m) {name}: a baseline point outside the lens's valid radius")
        c, b = matched_pair(run, base, 1, repeats)
        size = "10^5" if n == 100_000 else str(n)
        label = "pixel" if name == "pixel" else "located point"
        out.append(ratio_row("m", f"m-{name}", f"Monte Carlo, {label}, {size} samples vs {size} "
                             "batch evaluations", c, b, MONTE_CARLO_TARGET, n=n,
                             numbers_per_sample=numbers))

        rng = np.random.default_rng(1)

        def normals(rng: Any = rng, shape: tuple = (n, numbers)) -> Any:
            return rng.standard_normal(shape)

        c, b = matched_pair(normals, base, 1, repeats)
        out.append(ratio_row("m", f"m-draws-{name}", f"its normal draws alone ({numbers} a "
                             "sample) vs the batch evaluations", c, b, n=n,
                             numbers_per_sample=numbers))
    return out


def case_uncertainty(repeats: int, quick: bool, n: int = SAMPLES) -> list[dict[str, Any]]:
    """(l) and (m) (module docstring); ``quick``: fewer calls a repeat, the same N."""
    rig = Rig.default()
    state = bench_state()
    camera = _camera(rig)
    return (_first_order(rig, state, camera, repeats, 10 if quick else 40)
            + _monte_carlo(rig, state, camera, n, repeats))
