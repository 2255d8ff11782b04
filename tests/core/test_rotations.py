"""gimbalpin.rotations against Pinocchio (Eigen's quaternion, slerp and ZYX), for one and N."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from hypothesis import given, settings
from hypothesis import strategies as st

from gimbalpin.rotations import (
    matrices_from_quaternions,
    matrices_from_rpy,
    matrix_from_quaternion,
    matrix_from_rpy,
    quaternion_xyzw,
    quaternions_xyzw,
    rpy_from_matrices,
    rpy_from_matrix,
    slerp_xyzw,
    wxyz,
    xyzw,
)

unit = st.floats(-1, 1, allow_nan=False)
quat = st.tuples(unit, unit, unit, unit).filter(lambda q: np.linalg.norm(q) > 0.1)
angle = st.floats(-3.2, 3.2, allow_nan=False)


def _pin_R(q_xyzw):
    x, y, z, w = q_xyzw
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


@settings(max_examples=300, deadline=None)
@given(quat)
def test_quaternion_and_matrix_match_eigen_and_w_is_never_negative(q):
    R = _pin_R(q)
    np.testing.assert_allclose(matrix_from_quaternion(q), R, atol=2e-15)
    mine = np.array(quaternion_xyzw(R))
    theirs = pin.Quaternion(R).coeffs()  # Eigen: either sign
    assert mine[3] >= 0
    np.testing.assert_allclose(mine, theirs if theirs[3] >= 0 else -theirs, atol=2e-15)
    np.testing.assert_allclose(quaternions_xyzw(R[None])[0], mine, atol=1e-16)


def test_the_four_branches_of_shepperd_at_the_half_turns_and_identity():
    """The trace branch and each diagonal branch (half turns about x, y, z): w >= 0, exact."""
    for axis in np.eye(3):
        for a in (np.pi, np.pi - 1e-9, -np.pi + 1e-9, 0.0, 1e-12):
            R = pin.exp3(a * axis)
            q = np.array(quaternion_xyzw(R))
            assert q[3] >= 0, (axis, a, q)
            np.testing.assert_allclose(matrix_from_quaternion(q), R, atol=4e-16)
    batch = np.stack([pin.exp3(np.pi * ax) for ax in np.eye(3)] + [np.eye(3)])
    np.testing.assert_allclose(matrices_from_quaternions(quaternions_xyzw(batch)), batch,
                               atol=4e-16)


@settings(max_examples=300, deadline=None)
@given(angle, st.floats(-1.5, 1.5), angle)
def test_rpy_round_trips_and_matches_pinocchio(r, p, y):
    R = pin.rpy.rpyToMatrix(r, p, y)
    np.testing.assert_allclose(matrix_from_rpy(r, p, y), R, atol=2e-15)
    np.testing.assert_allclose(matrices_from_rpy(np.array([[r, p, y]]))[0], R, atol=2e-15)
    d = rpy_from_matrix(R) - pin.rpy.matrixToRpy(R)  # +-pi are one angle: compare mod 2 pi
    np.testing.assert_allclose(np.angle(np.exp(1j * d)), 0.0, atol=1e-12)
    np.testing.assert_allclose(matrix_from_rpy(*rpy_from_matrices(R[None])[0]), R, atol=2e-15)


@settings(max_examples=200, deadline=None)
@given(quat, quat, st.floats(-0.2, 1.2))
def test_slerp_matches_eigen_the_short_way(a, b, u):
    qa = pin.Quaternion(a[3], a[0], a[1], a[2]).normalized()
    qb = pin.Quaternion(b[3], b[0], b[1], b[2]).normalized()
    if qa.dot(qb) < 0:
        qb = pin.Quaternion(-qb.coeffs())
    expected = qa.slerp(float(np.clip(u, 0, 1)), qb).toRotationMatrix()
    got = slerp_xyzw(np.array([a]), np.array([b]), np.array([u]))
    assert abs(np.linalg.norm(got) - 1) < 1e-15
    np.testing.assert_allclose(matrices_from_quaternions(got)[0], expected, atol=2e-14)


def test_slerp_ends_halfway_and_nearly_equal_inputs():
    a = np.array([[0.0, 0.0, 0.0, 1.0]] * 3)
    b = np.array([[0.0, 0.0, np.sin(0.5), np.cos(0.5)], [0, 0, 1e-12, 1], [0, 0, 0, -1]])
    q = slerp_xyzw(a, b, np.array([0.5, 0.5, 0.3]))
    np.testing.assert_allclose(q[0], [0, 0, np.sin(0.25), np.cos(0.25)], atol=1e-16)
    np.testing.assert_allclose(q[1], [0, 0, 5e-13, 1], atol=1e-18)  # the chord, normalised
    np.testing.assert_allclose(q[2], [0, 0, 0, 1], atol=0)  # -q is q: no turn at all
    np.testing.assert_allclose(slerp_xyzw(a[:1], b[:1], np.array([0.0])), a[:1], atol=0)
    np.testing.assert_allclose(slerp_xyzw(a[:1], b[:1], np.array([1.0])), b[:1], atol=1e-16)


def test_w_first_and_w_last_reorder_without_touching_the_numbers():
    q = np.arange(8.0).reshape(2, 4)
    assert wxyz(q).tolist() == [[3, 0, 1, 2], [7, 4, 5, 6]]
    assert xyzw(wxyz(q)).tolist() == q.tolist()
    assert wxyz([1, 2, 3, 4]).tolist() == [4, 1, 2, 3]
