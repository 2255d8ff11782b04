"""State and StateBatch: constructors agree, bad input is refused naming the field."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gimbalpin as gp

angles = st.floats(-math.pi, math.pi, allow_nan=False)
pitches = st.floats(-1.5, 1.5, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(r=angles, p=pitches, y=angles)
def test_rpy_quaternion_matrix_constructors_agree(r, p, y):
    a = gp.State.from_rpy([1, 2, 3], [r, p, y])
    R = pin.rpy.rpyToMatrix(r, p, y)
    # independent Rz Ry Rx product (note eq. (1))
    from gimbalpin.routes.derivation import rot_x, rot_y, rot_z
    np.testing.assert_allclose(a.R_wb, rot_z(y) @ rot_y(p) @ rot_x(r), atol=1e-15)
    b = gp.State.from_quaternion([1, 2, 3], a.quaternion)
    c = gp.State.from_matrix([1, 2, 3], R)
    np.testing.assert_allclose(b.R_wb, a.R_wb, atol=1e-15)
    np.testing.assert_allclose(c.R_wb, a.R_wb, atol=1e-15)
    assert a.quaternion[3] == pytest.approx(pin.Quaternion(R).w)  # [x, y, z, w] order
    np.testing.assert_allclose(gp.State.from_rpy([0, 0, 0], a.rpy).R_wb, a.R_wb, atol=1e-14)


def test_quaternion_order_is_xyzw():
    half = math.sqrt(0.5)
    s = gp.State.from_quaternion([0, 0, 0], [0, 0, half, half])  # +90 deg about z
    np.testing.assert_allclose(s.R_wb, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)


def test_fields_and_defaults():
    s = gp.State.from_rpy([1, 2, 3], [0, 0, 0])
    np.testing.assert_array_equal(s.v_b_w, 0)
    np.testing.assert_array_equal(s.omega_b_b, 0)
    assert (s.alpha, s.beta, s.alpha_dot, s.beta_dot) == (0, 0, 0, 0)
    with pytest.raises(ValueError):
        s.p_b_w[0] = 5.0  # arrays are read-only: a State is a value


def test_near_unit_quaternion_is_normalised_far_is_refused():
    q = np.array([0.1, 0.2, 0.3, 0.9])
    q /= np.linalg.norm(q)
    s = gp.State.from_quaternion([0, 0, 0], q * (1 + 5e-7))
    np.testing.assert_allclose(s.R_wb.T @ s.R_wb, np.eye(3), atol=1e-15)
    with pytest.raises(gp.InvalidInputError, match="body.quaternion.*norm"):
        gp.State.from_quaternion([0, 0, 0], q * 1.01)
    with pytest.raises(gp.InvalidInputError, match="zero quaternion"):
        gp.State.from_quaternion([0, 0, 0], [0, 0, 0, 0])


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(position=[1, 2]), "body.position"),
        (dict(position=[1, 2, float("nan")]), "body.position"),
        (dict(linear_velocity=[1, float("inf"), 0]), "body.linear_velocity"),
        (dict(angular_velocity="abc"), "body.angular_velocity"),
        (dict(angular_velocity=[[1, 2, 3]]), "body.angular_velocity"),
        (dict(gimbal_yaw=float("nan")), "gimbal.yaw"),
        (dict(gimbal_pitch="x"), "gimbal.pitch"),
        (dict(gimbal_yaw_rate=float("-inf")), "gimbal.yaw_rate"),
        (dict(gimbal_pitch_rate=True), "gimbal.pitch_rate"),
        (dict(rpy=[0, 0]), "body.rpy"),
    ],
)
def test_bad_values_name_the_field(kwargs, field):
    args = dict(position=[0, 0, 0], rpy=[0, 0, 0])
    args.update(kwargs)
    with pytest.raises(gp.InvalidInputError) as info:
        gp.State.from_rpy(**args)
    assert info.value.field == field
    assert str(info.value).startswith(field + ": expected")


def test_non_rotation_matrices_are_refused():
    with pytest.raises(gp.InvalidInputError, match="body.rotation.*rotation matrix"):
        gp.State.from_matrix([0, 0, 0], np.diag([1.0, 1.0, 1.1]))
    with pytest.raises(gp.InvalidInputError, match="det"):
        gp.State.from_matrix([0, 0, 0], np.diag([1.0, 1.0, -1.0]))  # a reflection
    with pytest.raises(gp.InvalidInputError, match="3x3"):
        gp.State.from_matrix([0, 0, 0], np.eye(4))
    # within 1e-6 of a rotation: accepted and projected onto SO(3)
    R = pin.rpy.rpyToMatrix(0.1, 0.2, 0.3) + 3e-7
    s = gp.State.from_matrix([0, 0, 0], R)
    np.testing.assert_allclose(s.R_wb.T @ s.R_wb, np.eye(3), atol=1e-15)
    assert np.linalg.det(s.R_wb) == pytest.approx(1.0, abs=1e-15)


def test_from_dict_requires_position_and_one_attitude():
    with pytest.raises(gp.InvalidInputError, match="body.position"):
        gp.State.from_dict({"body": {"rpy": [0, 0, 0]}})
    with pytest.raises(gp.InvalidInputError, match="exactly one attitude"):
        gp.State.from_dict({"body": {"position": [0, 0, 0]}})
    with pytest.raises(gp.InvalidInputError, match="exactly one attitude"):
        gp.State.from_dict({"body": {"position": [0, 0, 0], "rpy": [0, 0, 0],
                                     "quaternion": [0, 0, 0, 1]}})
    with pytest.raises(gp.InvalidInputError, match="body.velocity.*typo"):
        gp.State.from_dict({"body": {"position": [0, 0, 0], "rpy": [0, 0, 0],
                                     "velocity": [1, 0, 0]}})
    with pytest.raises(gp.InvalidInputError, match="^body: expected a JSON object"):
        gp.State.from_dict({"body": [1, 2, 3]})


def test_to_dict_round_trip(generic_state):
    again = gp.State.from_dict(generic_state.to_dict())
    for name in ("p_b_w", "R_wb", "v_b_w", "omega_b_b"):
        np.testing.assert_allclose(getattr(again, name), getattr(generic_state, name),
                                   atol=1e-15)
    assert again.beta_dot == generic_state.beta_dot


def test_state_batch_round_trip_and_validation(generic_state):
    other = gp.State.from_rpy([0, 0, 1], [0.1, 0.2, 0.3], gimbal_pitch=0.5)
    batch = gp.StateBatch.from_states([generic_state, other])
    assert len(batch) == 2
    assert batch.R_wb.shape == (2, 3, 3) and batch.alpha.shape == (2,)
    np.testing.assert_array_equal(batch[0].R_wb, generic_state.R_wb)
    assert [s.beta for s in batch] == [generic_state.beta, 0.5]
    R = batch.R_wb.copy()
    R[1] *= 1.1
    with pytest.raises(gp.InvalidInputError, match=r"R_wb\[1\]"):
        gp.StateBatch(batch.p_b_w, R, batch.v_b_w, batch.omega_b_b, batch.alpha, batch.beta,
                      batch.alpha_dot, batch.beta_dot)
    p = batch.p_b_w.copy()
    p[1, 2] = np.nan
    with pytest.raises(gp.InvalidInputError, match=r"p_b_w\[1\]"):
        gp.StateBatch(p, batch.R_wb, batch.v_b_w, batch.omega_b_b, batch.alpha, batch.beta,
                      batch.alpha_dot, batch.beta_dot)
    with pytest.raises(gp.InvalidInputError, match="alpha"):
        gp.StateBatch(batch.p_b_w, batch.R_wb, batch.v_b_w, batch.omega_b_b, batch.alpha[:1],
                      batch.beta, batch.alpha_dot, batch.beta_dot)
