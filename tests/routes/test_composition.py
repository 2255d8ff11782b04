"""The slides' adjoint composition: a third, independent route to every frame's twist."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.routes.composition import composed_motion

from conftest import TOL_EXACT, assert_close


def test_composed_twists_equal_pinocchio_in_every_reference(rig, scenarios):
    for sc in scenarios[:300]:
        a = gp.camera_motion(rig, sc.state)
        b = composed_motion(rig, sc.state)
        for name in ("camera", "optical", "stabilizer"):
            for ref in ("local", "world_aligned", "spatial"):
                assert_close(b.frame(name).twist(ref), a.frame(name).twist(ref), TOL_EXACT,
                             f"{name} {ref}")
        assert_close(b.stabilizer_rates, a.v[rig.stabilizer_v], TOL_EXACT, "stabilizer rates")


def test_composition_is_the_sum_of_the_body_and_joint_parts(rig, generic_state):
    """Linearity: with the body still, only the gimbal joints move the camera relative to S."""
    st = gp.State.from_rpy(generic_state.p_b_w, generic_state.rpy, gimbal_yaw=0.4,
                           gimbal_pitch=0.2, gimbal_yaw_rate=1.0)
    m = composed_motion(rig, st)
    # yaw joint about S's z: omega_C in W is [0, 0, gimbal_yaw_rate] (S is level)
    assert_close(m.camera.omega_f_w, [0, 0, 1.0], TOL_EXACT, "pure gimbal yaw")
    assert_close(m.camera.v_f_w, np.zeros(3), TOL_EXACT, "C sits on the yaw axis")


def test_composition_raises_at_the_singularity(rig):
    st = gp.State.from_rpy([0, 0, 0], [0.1, math.pi / 2, 0.2])
    with pytest.raises(gp.SingularityError, match="stabilizer"):
        composed_motion(rig, st)


def test_point_velocity_accepts_a_composed_motion(rig, generic_state):
    a = gp.camera_motion(rig, generic_state)
    b = composed_motion(rig, generic_state)
    p = np.array([[12.0, -3.0, 1.0], [4.0, 9.0, -2.0]])
    for frame in ("camera", "optical"):
        assert_close(gp.point_velocity(b, p, frame=frame), gp.point_velocity(a, p, frame=frame),
                     TOL_EXACT, frame)
