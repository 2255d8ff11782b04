"""The single-state hot path equals the reference path (camera_motion + point_velocity)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.model.build import GimbalParams, build_rig
from gimbalpin.motion.pipeline import Pipeline

from conftest import assert_close


@pytest.mark.parametrize("order", ["roll-pitch", "pitch-roll"])
def test_pipeline_equals_the_reference_path(order):
    if order == "roll-pitch":
        rig = gp.Rig.default()
    else:  # the general fallback
        text, settings = build_rig(GimbalParams(stabilizer_order=order))
        rig = gp.Rig.from_urdf_string(text, settings=settings)
    pipe = Pipeline(rig)
    assert pipe._fast == (order == "roll-pitch")
    for sc in gp.sample_scenarios(rig, 500, seed=8):
        twist, pdot = pipe.state(sc.state, sc.p_i_w, sc.v_i_w)
        m = gp.camera_motion(rig, sc.state)
        assert_close(twist, m.camera.twist_local, 1e-12, "camera twist")
        assert_close(pdot, gp.point_velocity(m, sc.p_i_w, sc.v_i_w), 1e-12, "point velocity")
        _, still = pipe.state(sc.state, sc.p_i_w)
        assert_close(still, gp.point_velocity(m, sc.p_i_w), 1e-12, "static point")


def test_pipeline_errors(rig):
    pipe = Pipeline(rig)
    with pytest.raises(gp.SingularityError, match="pitch at"):
        pipe.state(gp.State.from_rpy([0, 0, 0], [0.1, math.pi / 2, 0.3]), [1.0, 0, 0])
    with pytest.raises(gp.InvalidInputError, match="gimbal.pitch"):
        pipe.state(gp.State.from_rpy([0, 0, 0], [0, 0, 0], gimbal_pitch=2.5), [1.0, 0, 0])
    free = Pipeline(gp.Rig.default(enforce_limits=False))
    twist, _ = free.state(gp.State.from_rpy([0, 0, 0], [0, 0, 0], gimbal_pitch=2.5), [1.0, 0, 0])
    assert np.all(np.isfinite(twist))
