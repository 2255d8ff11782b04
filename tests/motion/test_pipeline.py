"""The single-state hot path equals the reference path (camera_motion + point_velocity)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.motion.pipeline import Pipeline
from gimbalpin.routes.check import sample_scenarios
from rigs import general_rigs

from conftest import assert_close

RIGS = general_rigs()


@pytest.mark.parametrize("mode", ["follow", "lock", "none"])
@pytest.mark.parametrize("name", sorted(RIGS))
def test_pipeline_equals_the_reference_path(name, mode):
    rig = RIGS[name].with_settings(stabilizer_mode=mode, lock_yaw=1.3)
    pipe = Pipeline(rig)
    for sc in sample_scenarios(rig, 150, seed=8):
        twist, pdot = pipe.state(sc.state, sc.p_i_w, sc.v_i_w)
        m = gp.camera_motion(rig, sc.state)
        assert_close(twist, m.camera.twist_local, 1e-12, f"{name} {mode} camera twist")
        assert_close(pdot, gp.point_velocity(m, sc.p_i_w, sc.v_i_w), 1e-12, "point velocity")
        R, p = pipe.camera_pose()
        assert_close(R, m.camera.R_wf, 1e-15, "pose")
        assert_close(p, m.camera.p_f_w, 1e-15, "position")
        _, still = pipe.state(sc.state, sc.p_i_w)
        assert_close(still, gp.point_velocity(m, sc.p_i_w), 1e-12, "static point")


def test_pipeline_errors(rig):
    pipe = Pipeline(rig)
    with pytest.raises(gp.SingularityError, match="pitch at"):
        pipe.state(gp.State.from_rpy([0, 0, 0], [0.1, math.pi / 2, 0.3]), [1.0, 0, 0])
    with pytest.raises(gp.JointLimitError, match="gimbal.pitch"):
        pipe.state(gp.State.from_rpy([0, 0, 0], [0, 0, 0], gimbal_pitch=2.5), [1.0, 0, 0])
    free = Pipeline(gp.Rig.default(enforce_limits=False))
    twist, _ = free.state(gp.State.from_rpy([0, 0, 0], [0, 0, 0], gimbal_pitch=2.5), [1.0, 0, 0])
    assert np.all(np.isfinite(twist))
