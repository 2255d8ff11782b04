"""The exact Jacobians (jets through the core, Pinocchio's derivatives, the lens, the implicit
functions) equal central finite differences of the library's ordinary paths within 1e-6,
scaled by max(1, |J|), on random states, rigs, modes and camera models."""

from __future__ import annotations

import numpy as np
import pytest
from uncertainty_refs import Cols, central, perturbed_camera, perturbed_state, target_in_view

import gimbalpin as gp
from gimbalpin.motion.kinematics import camera_motion
from gimbalpin.motion.optics import image_motion
from gimbalpin.motion.points import point_position, point_velocity
from gimbalpin.routes.check import sample_scenarios
from gimbalpin.sensor.aim import aim
from gimbalpin.sensor.locate import locate
from gimbalpin.uncertainty import (
    InputErrors,
    aim_uncertainty,
    locate_uncertainty,
    pixel_uncertainty,
)
from gimbalpin.uncertainty.chain import camera_jets, layout_for, point_in_optical
from head3_rigs import HEAD_RIGS
from lens_cameras import NAMES, random_model
from rigs import general_rigs, mode_rig

from conftest import assert_close

#: The Jacobians against central differences (h = 1e-6: their own error is ~1e-8 here).
TOL = 1e-6
STATE_BLOCKS = ("attitude", "position", "velocity", "body_rate", "gimbal", "gimbal_rate",
                "target", "target_velocity")


def _rigs():
    out = dict(general_rigs())
    out["lock"] = mode_rig("lock", enforce=False)
    out["none"] = mode_rig("none", enforce=False)
    for name, make in HEAD_RIGS.items():
        out[f"head-{name}"] = make("follow")
    out["head-lock"] = HEAD_RIGS["bundled"]("lock")
    return out


RIGS = _rigs()


@pytest.mark.parametrize("frame", ["world", "body"])
@pytest.mark.parametrize("name", sorted(RIGS))
def test_point_in_optical_frame(name, frame):
    """P and Pdot (eq. (18)) through the core and Pinocchio's derivatives, every rig."""
    rig = RIGS[name]
    head = rig.head == "3-axis"
    errors = InputErrors(attitude_frame=frame)
    for i, sc in enumerate(sample_scenarios(rig, 4, seed=11 + len(name))):
        st, t = sc.state, sc.p_i_w
        tv = sc.v_i_w
        layout = layout_for(rig, rig.intrinsics, STATE_BLOCKS, errors)
        cols = Cols(layout)
        P, Pd = point_in_optical(camera_jets(rig, st, layout), layout.seed("target", t),
                                 layout.seed("target_velocity", tv))
        J = np.concatenate([P.der, Pd.der])

        def f(x, st=st, t=t, tv=tv, cols=cols):
            m = camera_motion(rig, perturbed_state(st, x, cols, frame, head))
            tt, vv = t + x[cols("target")], tv + x[cols("target_velocity")]
            return np.concatenate([point_position(m, tt, "optical"),
                                   point_velocity(m, tt, vv, "optical")])

        assert_close(np.concatenate([P.val, Pd.val]), f(np.zeros(layout.k)), 1e-12,
                     f"{name} value {i}")
        assert_close(J, central(f, layout.k), TOL, f"{name} Jacobian {i}")


@pytest.mark.parametrize("name", ["head-bundled", "head-rotated", "head-yaw-pitch-roll"])
def test_head_encoders(name):
    """A head's state giving its joints' encoder angles: the gimbal blocks are the joints'."""
    rig = RIGS[name]
    rng = np.random.default_rng(len(name) + 3)
    for i, sc in enumerate(sample_scenarios(rig, 3, seed=31)):
        st = sc.state.replace(gimbal_joints=True, gimbal_yaw=rng.uniform(-1, 1),
                              gimbal_pitch=rng.uniform(-0.8, 0.3), gimbal_roll=rng.uniform(
                                  -0.3, 0.3), gimbal_yaw_rate=rng.uniform(-1, 1),
                              gimbal_pitch_rate=rng.uniform(-1, 1),
                              gimbal_roll_rate=rng.uniform(-1, 1))
        layout = layout_for(rig, rig.intrinsics, STATE_BLOCKS)
        cols = Cols(layout)
        t, tv = sc.p_i_w, sc.v_i_w
        P, Pd = point_in_optical(camera_jets(rig, st, layout), layout.seed("target", t),
                                 layout.seed("target_velocity", tv))

        def f(x, st=st, t=t, tv=tv, cols=cols):
            m = camera_motion(rig, perturbed_state(st, x, cols, "world", True))
            tt, vv = t + x[cols("target")], tv + x[cols("target_velocity")]
            return np.concatenate([point_position(m, tt, "optical"),
                                   point_velocity(m, tt, vv, "optical")])

        assert_close(np.concatenate([P.val, Pd.val]), f(np.zeros(layout.k)), 1e-12, "value")
        assert_close(np.concatenate([P.der, Pd.der]), central(f, layout.k), TOL,
                     f"{name} encoders Jacobian {i}")


@pytest.mark.parametrize("model", NAMES)
@pytest.mark.parametrize("rig_name", ["default", "head-rotated", "lock"])
def test_pixel_and_pixel_rate(model, rig_name):
    """The pixel and its velocity through every lens model (its second derivatives too)."""
    rig = RIGS[rig_name]
    head = rig.head == "3-axis"
    rng = np.random.default_rng(hash((model, rig_name)) % 2**32)
    every = ("attitude", "position", "velocity", "body_rate", "gimbal", "gimbal_rate",
             "intrinsics", "distortion", "target", "target_velocity")
    for i, sc in enumerate(sample_scenarios(rig, 3, seed=5)):
        camera = random_model(rng, model, skew=rng.uniform(-1, 1))
        st = sc.state
        t = target_in_view(rig, st, rng)
        tv = rng.uniform(-5, 5, 3)
        std = {b: 1.0 for b in every if b != "distortion" or model != "pinhole"}
        errors = InputErrors.from_std(**{**std, "intrinsics": np.ones(5)})
        pu = pixel_uncertainty(rig, st, t, tv, errors, camera)
        cols = Cols(pu.pixel.layout)
        assert set(cols.blocks) == set(every) - ({"distortion"} if model == "pinhole" else set())

        def f(x, st=st, t=t, tv=tv, cols=cols, camera=camera):
            m = camera_motion(rig, perturbed_state(st, x, cols, "world", head))
            im = image_motion(m, t + x[cols("target")], tv + x[cols("target_velocity")],
                              perturbed_camera(camera, x, cols))
            return np.concatenate([im.uv[0], im.uv_dot[0]])

        assert_close(np.concatenate([pu.pixel.value, pu.pixel_rate.value]),
                     f(np.zeros(pu.pixel.layout.k)), 1e-12, f"{model} pixel {i}")
        assert_close(np.concatenate([pu.pixel.jacobian, pu.pixel_rate.jacobian]),
                     central(f, pu.pixel.layout.k), TOL, f"{model} {rig_name} Jacobian {i}")


@pytest.mark.parametrize("model", NAMES)
def test_located_point(model):
    """The ground point: the lens's inverse and the plane by the implicit function theorem."""
    rng = np.random.default_rng(NAMES.index(model))
    rig = RIGS["mounted"]
    blocks = ("attitude", "position", "gimbal", "intrinsics", "distortion", "ground_height",
              "pixel")
    done = 0
    for sc in sample_scenarios(rig, 40, seed=3):
        st = sc.state.replace(gimbal_pitch=rng.uniform(0.5, 1.4))
        camera = random_model(rng, model)
        uv = (rng.uniform(0, camera.width - 1), rng.uniform(0, camera.height - 1))
        H = rng.uniform(-5, 5)
        errors = InputErrors.from_std(**{b: 1.0 for b in blocks if b != "distortion"
                                         or model != "pinhole"})
        try:
            g = locate_uncertainty(rig, st, uv, H, errors, camera)
        except gp.GimbalpinError:
            continue  # the ray misses the plane, or grazes it
        cols = Cols(g.point.layout)

        def f(x, st=st, uv=uv, H=H, cols=cols, camera=camera):
            return locate(rig, perturbed_state(st, x, cols), np.add(uv, x[cols("pixel")]),
                          None, H + x[cols("ground_height")][0],
                          perturbed_camera(camera, x, cols)).point_w

        assert_close(g.point.value, f(np.zeros(g.point.layout.k)), 1e-12, "point")
        assert_close(g.point.jacobian, central(f, g.point.layout.k), TOL, f"{model} Jacobian")
        done += 1
        if done == 4:
            break
    assert done == 4


@pytest.mark.parametrize("name", ["default", "mounted", "lock", "head-bundled",
                                  "head-yaw-roll-pitch", "head-yaw-pitch-roll", "head-lock"])
def test_aim_angles_and_rates(name):
    """The aim's angles and rates, implicit in "on the axis" (and "level" on heads).

    (A head with skewed axes refuses the level attitude these targets ask: the aim's own rule.)
    """
    rig = RIGS[name]
    head = rig.head == "3-axis"
    rng = np.random.default_rng(len(name))
    blocks = ("attitude", "position", "velocity", "body_rate", "target", "target_velocity")
    errors = InputErrors.from_std(**{b: 1.0 for b in blocks})
    done = 0
    for sc in sample_scenarios(rig, 30, seed=8):
        st = sc.state
        t = st.p_b_w + np.array([rng.uniform(-40, 40), rng.uniform(-40, 40), -st.p_b_w[2]
                                 - rng.uniform(5, 30)])
        tv = rng.uniform(-3, 3, 3)
        try:
            au = aim_uncertainty(rig, st, t, tv, errors)
        except gp.GimbalpinError:
            continue  # beyond the limits, or at the nadir
        cols = Cols(au.angles.layout)

        def f(x, st=st, t=t, tv=tv, cols=cols, au=au):
            a = aim(rig, perturbed_state(st, x, cols, "world", head), t + x[cols("target")],
                    tv + x[cols("target_velocity")], previous=au.aim, warn=False)
            s = a.state
            g = [s.gimbal_yaw, s.gimbal_pitch] + ([s.gimbal_roll] if head else [])
            r = [s.gimbal_yaw_rate, s.gimbal_pitch_rate] + ([s.gimbal_roll_rate] if head else [])
            return np.array(g + r)

        J = np.concatenate([au.angles.jacobian, au.rates.jacobian])
        assert_close(J, central(f, au.angles.layout.k), TOL, f"{name} aim Jacobian")
        done += 1
        if done == 3:
            break
    assert done == 3


@pytest.mark.parametrize("model", ["pinhole", "plumb_bob", "equidistant"])
def test_located_velocity(model):
    """The target's velocity from its pixel's rate: implicit in the image velocity's equations."""
    rng = np.random.default_rng(40 + NAMES.index(model))
    rig = RIGS["mounted"]
    blocks = ("attitude", "position", "velocity", "body_rate", "gimbal", "gimbal_rate",
              "intrinsics", "distortion", "ground_height", "pixel", "pixel_rate")
    done = 0
    for sc in sample_scenarios(rig, 40, seed=9):
        st = sc.state.replace(gimbal_pitch=rng.uniform(0.6, 1.4))
        camera = random_model(rng, model)
        uv = (rng.uniform(0.2, 0.8) * camera.width, rng.uniform(0.2, 0.8) * camera.height)
        rate = rng.uniform(-50, 50, 2)
        H = rng.uniform(-5, 5)
        errors = InputErrors.from_std(**{b: 1.0 for b in blocks if b != "distortion"
                                         or model != "pinhole"})
        try:
            g = locate_uncertainty(rig, st, uv, H, errors, camera, pixel_rate=rate)
        except gp.GimbalpinError:
            continue
        cols = Cols(g.velocity.layout)

        def f(x, st=st, uv=uv, H=H, cols=cols, camera=camera, rate=rate):
            return locate(rig, perturbed_state(st, x, cols), np.add(uv, x[cols("pixel")]),
                          rate + x[cols("pixel_rate")], H + x[cols("ground_height")][0],
                          perturbed_camera(camera, x, cols)).velocity_w

        assert_close(g.velocity.value, f(np.zeros(g.velocity.layout.k)), 1e-10, "velocity")
        assert_close(g.velocity.jacobian, central(f, g.velocity.layout.k), TOL,
                     f"{model} velocity Jacobian")
        done += 1
        if done == 3:
            break
    assert done == 3


@pytest.mark.parametrize("model", ["equidistant", "plumb_bob"])
def test_principal_point_and_the_nadir(model):
    """On the optical axis (a fisheye's formula has rho = 0 there) and straight down: finite,
    exact Jacobians; only a ground height error straight down moves the point up alone."""
    rng = np.random.default_rng(2)
    rig = gp.Rig.default()
    camera = random_model(rng, model)
    st = gp.State.from_rpy([1, 2, 30], [0, 0, 0.3], gimbal_pitch=np.pi / 2)
    blocks = ("attitude", "position", "gimbal", "intrinsics", "distortion", "pixel")
    errors = InputErrors.from_std(**{b: 1.0 for b in blocks})
    uv = (camera.cx, camera.cy)
    g = locate_uncertainty(rig, st, uv, 0.0, errors, camera)
    cols = Cols(g.point.layout)

    def f(x):
        return locate(rig, perturbed_state(st, x, cols), np.add(uv, x[cols("pixel")]), None,
                      x[cols("ground_height")][0], perturbed_camera(camera, x, cols)).point_w

    assert np.all(np.isfinite(g.point.jacobian))
    assert_close(g.point.jacobian, central(f, g.point.layout.k), TOL, f"{model} on the axis")
    only_h = locate_uncertainty(rig, st, uv, 0.0, InputErrors.from_std(ground_height=2.5),
                                camera)
    k = rig.intrinsics
    nadir = locate_uncertainty(rig, st, (k.cx, k.cy), 0.0, InputErrors.from_std(
        ground_height=2.5))
    assert nadir.point.std[2] == pytest.approx(2.5, rel=1e-15)
    assert np.all(nadir.point.std[:2] < 1e-12)
    assert nadir.first_order_trusted and nadir.grazing_std == 0.0
    assert only_h.point.std[2] == pytest.approx(2.5, rel=1e-15)
    pu = pixel_uncertainty(rig, st, g.point.value, None, errors, camera)
    assert np.all(np.isfinite(pu.pixel.covariance))
