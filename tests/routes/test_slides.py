"""The lecture slides' identities (seed 001), each against the Pinocchio call that realises it.

One test (or a few) per slide heading, in the slides' order; ``docs/slides.md`` maps each
identity to its test. Errata tests show both halves: the corrected identity holds, the printed
one does not. Tolerances: TOL_EXACT for closed forms against Pinocchio, TOL_FD for anything
against 5-point central differences (h = 1e-4).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gimbalpin as gp
from gimbalpin import euler
from gimbalpin.routes import derivation
from gimbalpin.routes.check import advance

from conftest import assert_close

TOL_EXACT = 1e-14
TOL_FD = 1e-8
RNG = np.random.default_rng(2024)


def fd(f, h=1e-4):
    return (f(-2 * h) - 8 * f(-h) + 8 * f(h) - f(2 * h)) / (12 * h)


def S(w):
    """The slides' S(a): a x b = S(a) b (slide 'Derivative of a Rotation Matrix')."""
    return pin.skew(np.asarray(w, dtype=float))


def random_unit():
    u = RNG.normal(size=3)
    return u / np.linalg.norm(u)


def expm(A, terms=30):
    """Matrix exponential by scaling and squaring of the series (test-only reference)."""
    k = max(0, int(np.ceil(np.log2(max(np.linalg.norm(A, 1), 1e-300)))) + 1)
    B = A / 2**k
    out, term = np.eye(A.shape[0]), np.eye(A.shape[0])
    for n in range(1, terms):
        term = term @ B / n
        out = out + term
    for _ in range(k):
        out = out @ out
    return out


def motion_of(R0, omega_s, p0, v):
    """A rigid motion H(t): R(t) = exp3(t omega_s) R0 (spatial rate), T(t) = p0 + t v."""
    def H(t):
        M = np.eye(4)
        M[:3, :3] = pin.exp3(t * omega_s) @ R0
        M[:3, 3] = p0 + t * v
        return M
    return H


# ----------------------------------------------------------------- Rotation on a Plane
def test_rotation_on_a_plane_is_the_unit_complex_number():
    for theta in RNG.uniform(-math.pi, math.pi, 20):
        z = np.exp(1j * theta)
        R2 = pin.exp3(np.array([0.0, 0.0, theta]))[:2, :2]
        assert_close(R2, [[z.real, -z.imag], [z.imag, z.real]], TOL_EXACT, "R(theta) ~ e^it")


def test_rotation_on_a_plane_series_erratum():
    theta = 0.9
    n = np.arange(12)
    real = np.sum((-1) ** n * theta ** (2 * n) / np.array([math.factorial(2 * k) for k in n]))
    imag = np.sum((-1) ** n * theta ** (2 * n + 1) /
                  np.array([math.factorial(2 * k + 1) for k in n]))
    assert real == pytest.approx(math.cos(theta), abs=1e-15)
    assert imag == pytest.approx(math.sin(theta), abs=1e-15)  # theta - theta^3/3! + ...
    printed = theta**3 / 6 + theta**5 / 120  # "(theta^3/3! + theta^5/5! + ...)" as printed
    assert abs(printed - math.sin(theta)) > 0.5


# ---------------------------------------------------------- Exponential Map Onto SO(3)
def test_exp3_of_a_skew_matrix_is_a_rotation_and_log3_inverts_it():
    for _ in range(50):
        w = RNG.uniform(-3, 3, 3)
        R = pin.exp3(w)
        assert_close(R.T @ R, np.eye(3), TOL_EXACT, "property 1: R^T R = I")
        assert np.linalg.det(R) == pytest.approx(1.0, abs=TOL_EXACT)
        Q = gp.State.from_rpy([0, 0, 0], RNG.uniform(-3, 3, 3)).R_wb
        # 2e-10: pin.log3 loses accuracy just below pi (test_log3_accuracy_is_bounded_below_pi)
        assert_close(pin.exp3(pin.log3(Q)), Q, 2e-10, "property 2: every R is an exponential")


# ------------------------------------------------------------- Rotation about an Axis
def test_rodrigues_formula_and_its_inverse():
    for _ in range(50):
        r, theta = random_unit(), RNG.uniform(1e-3, math.pi - 1e-3)
        rodrigues = (np.eye(3) * math.cos(theta) + np.outer(r, r) * (1 - math.cos(theta))
                     + S(r) * math.sin(theta))
        R = pin.exp3(r * theta)
        assert_close(rodrigues, R, TOL_EXACT, "Rodrigues")
        assert math.acos((np.trace(R) - 1) / 2) == pytest.approx(theta, abs=1e-12)
        assert np.linalg.norm(pin.log3(R)) == pytest.approx(theta, abs=1e-12)
        # the unit axis: r^ = (R - R^T) / (2 sin theta)
        assert_close((R - R.T) / (2 * math.sin(theta)), S(r), 1e-12, "axis")
        # erratum: the printed theta / (2 sin theta) (R - R^T) is theta r^ = log(R)^, not r^
        printed = theta / (2 * math.sin(theta)) * (R - R.T)
        assert_close(printed, S(pin.log3(R)), 1e-12, "printed form is the log")
        if abs(theta - 1.0) > 0.05:
            assert np.max(np.abs(printed - S(r))) > 1e-3


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-8, 1e-5, 1e-3])
def test_log3_near_zero(angle):
    w = random_unit() * angle
    assert_close(pin.log3(pin.exp3(w)), w, 1e-15, f"log3 at {angle}")
    assert_close(pin.exp3(w), np.eye(3) + S(w) + S(w) @ S(w) / 2, 1e-15 + angle**3 / 6,
                 "exp3 ~ I + w^ + w^2/2")


@pytest.mark.parametrize("gap", [1e-3, 1e-6, 1e-9, 0.0])
def test_log3_near_pi(gap):
    u = random_unit()
    R = pin.exp3(u * (math.pi - gap))
    w = pin.log3(R)
    assert np.linalg.norm(w) == pytest.approx(math.pi - gap, abs=1e-9)
    assert_close(pin.exp3(w), R, 1e-12, "exp3(log3(R)) = R")
    if gap > 0:  # below pi the axis is unique
        assert_close(w / np.linalg.norm(w), u, 1e-6, "axis")
    else:  # at pi, +u and -u give the same rotation
        assert min(np.linalg.norm(w / math.pi - u), np.linalg.norm(w / math.pi + u)) < 1e-6


def test_log3_accuracy_is_bounded_below_pi():
    """pin.log3's angle error, bounded: measured with pin 4.1.0 it grows like
    ~1e-15 / (pi - theta)^2 until its near-pi branch at pi - theta ~ 3.5e-3, peaking near
    1e-10 rad (docs/slides.md); far from pi and on the near-pi branch it is at round-off. The
    bounds hold whether or not a later Pinocchio removes the dip."""
    rng = np.random.default_rng(1)
    worst = {}
    for gap in (0.3, 0.03, 0.01, 0.005, 0.0036, 0.003, 1e-4):
        err = 0.0
        for _ in range(300):
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            err = max(err, abs(np.linalg.norm(pin.log3(pin.exp3(u * (math.pi - gap))))
                               - (math.pi - gap)))
        worst[gap] = err
    assert worst[0.3] < 1e-13 and worst[0.003] < 1e-14 and worst[1e-4] < 1e-14
    assert max(worst.values()) < 2e-10


# -------------------------------------------- Exponential of a 3x3 Skew Symmetric Matrix
def test_exponential_series_and_powers_of_a_unit_skew_matrix():
    u, theta = random_unit(), 1.3
    U = S(u)
    P = [np.linalg.matrix_power(U, k) for k in range(8)]
    assert_close(P[3], -U, TOL_EXACT, "u^3 = -u")
    assert_close(P[4], -P[2], TOL_EXACT, "u^4 = -u^2")
    assert_close(P[5], U, TOL_EXACT, "u^5 = u")
    assert_close(P[6], P[2], TOL_EXACT, "u^6 = u^2")
    assert_close(P[7], -U, TOL_EXACT, "u^7 = -u")
    assert_close(P[2], np.outer(u, u) - np.eye(3), TOL_EXACT, "u^2 = u u^T - I")
    series = sum(np.linalg.matrix_power(U * theta, k) / math.factorial(k) for k in range(30))
    closed = np.eye(3) + U * math.sin(theta) + P[2] * (1 - math.cos(theta))
    assert_close(series, pin.exp3(u * theta), TOL_EXACT, "series = exp3")
    assert_close(closed, pin.exp3(u * theta), TOL_EXACT, "closed form = exp3")


def test_exponential_series_coefficient_erratum():
    theta = 1.3
    n = np.arange(1, 12)
    right = np.sum((-1) ** (n + 1) * theta ** (2 * n) /
                   np.array([math.factorial(2 * k) for k in n]))  # theta^2/2! - theta^4/4! + ...
    assert right == pytest.approx(1 - math.cos(theta), abs=1e-15)
    printed = theta + theta**2 / 2 + theta**4 / 120  # "(theta + theta^2/2! + theta^4/5! - ...)"
    assert abs(printed - (1 - math.cos(theta))) > 1.0


# ------------------------------------ Verify that exp u^ theta is indeed a Rotation Matrix
def test_inverse_of_the_exponential_is_its_transpose():
    w = RNG.uniform(-2, 2, 3)
    assert_close(np.linalg.inv(pin.exp3(w)), pin.exp3(-w), 1e-14, "inverse = exp(-w)")
    assert_close(pin.exp3(-w), pin.exp3(w).T, TOL_EXACT, "exp(-w) = exp(w)^T")


# -------------------------------------------------------------- Physical Interpretation
def test_physical_interpretation_erratum():
    omega, dt = np.array([0.4, -1.1, 0.7]), 0.05
    n = np.linalg.norm(omega)
    W = S(omega)
    right = (np.eye(3) + W / n * math.sin(n * dt) + W @ W / n**2 * (1 - math.cos(n * dt)))
    assert_close(right, pin.exp3(omega * dt), TOL_EXACT, "exp(w^ dt)")
    # printed: omega/|omega| sin(omega dt) + omega/|omega|^2 (1 - cos(omega dt)): the second term
    # needs the squared skew matrix; with a single skew factor it is not even a rotation
    printed = np.eye(3) + W / n * math.sin(n * dt) + W / n**2 * (1 - math.cos(n * dt))
    assert np.max(np.abs(printed.T @ printed - np.eye(3))) > 1e-4


# ---------------------------------------------------------- Derivative of a Rotation Matrix
def test_RtRdot_is_skew_and_S_is_the_cross_product():
    a, b = RNG.normal(size=3), RNG.normal(size=3)
    assert_close(S(a) @ b, np.cross(a, b), TOL_EXACT, "S(a) b = a x b")
    H = motion_of(pin.exp3(RNG.normal(size=3)), RNG.normal(size=3), np.zeros(3), np.zeros(3))
    R, Rdot = H(0)[:3, :3], fd(lambda t: H(t)[:3, :3])
    M = R.T @ Rdot
    assert_close(M + M.T, np.zeros((3, 3)), TOL_FD, "R^T Rdot is skew")


# --------------------------------------------------- Angular Velocity (q = R p)
def test_angular_velocity_of_a_rotating_vector():
    omega_s = RNG.normal(size=3)
    H = motion_of(pin.exp3(RNG.normal(size=3)), omega_s, np.zeros(3), np.zeros(3))
    p = RNG.normal(size=3)
    q_dot = fd(lambda t: H(t)[:3, :3] @ p)
    R = H(0)[:3, :3]
    assert_close(q_dot, S(omega_s) @ R @ p, TOL_FD, "qdot = S(w) R p")
    assert_close(q_dot, np.cross(omega_s, R @ p), TOL_FD, "qdot = w x R p")


# ------------------------------------------------------------------- Velocity of a Point
def test_velocity_of_a_point_and_its_erratum():
    omega_s, o_dot = RNG.normal(size=3), RNG.normal(size=3)
    H = motion_of(pin.exp3(RNG.normal(size=3)), omega_s, RNG.normal(size=3), o_dot)
    p_B, p_B_dot = RNG.normal(size=3), RNG.normal(size=3)  # a point moving in B

    def p_A(t):
        M = H(t)
        return M[:3, :3] @ (p_B + t * p_B_dot) + M[:3, 3]

    R = H(0)[:3, :3]
    truth = fd(p_A)
    assert_close(S(omega_s) @ R @ p_B + R @ p_B_dot + o_dot, truth, TOL_FD, "pdot_A")
    printed = np.cross(omega_s, p_B) + R @ p_B_dot + o_dot  # "omega_B^A x p_B": p_B in B axes
    assert np.max(np.abs(printed - truth)) > 1e-2
    # a point fixed in B, written with A-frame quantities (second 'Velocity of a Point' slide)
    p_fixed = fd(lambda t: H(t)[:3, :3] @ p_B + H(t)[:3, 3])
    pA, o = R @ p_B + H(0)[:3, 3], H(0)[:3, 3]
    assert_close(S(omega_s) @ pA + o_dot - S(omega_s) @ o, p_fixed, TOL_FD, "S(w) p_A + ...")
    Hdot = fd(H)
    assert_close((Hdot @ np.linalg.inv(H(0)) @ np.append(pA, 1.0))[:3], p_fixed, TOL_FD,
                 "= Hdot H^-1 Q")


def test_velocity_in_body_and_inertial_frames_erratum():
    omega_s = RNG.normal(size=3)
    H = motion_of(pin.exp3(RNG.normal(size=3)), omega_s, np.zeros(3), np.zeros(3))
    R, Rdot = H(0)[:3, :3], fd(lambda t: H(t)[:3, :3])
    p_B = RNG.normal(size=3)
    p_dot_A = Rdot @ p_B
    omega_b = R.T @ omega_s
    assert_close(R.T @ p_dot_A, np.cross(omega_b, p_B), TOL_FD, "R^T pdot = R^T Rdot p_B")
    p_B_in_A = R @ p_B
    assert_close(Rdot @ R.T @ p_B_in_A, p_dot_A, TOL_FD, "pdot_A = (Rdot R^T) p_B^A")
    printed = (Rdot @ R).T @ p_B_in_A  # as printed: (Rdot R)^T
    assert np.max(np.abs(printed - p_dot_A)) > 1e-2


# ------------------------------------------- Angular Velocity: body and spatial, on the rig
def test_body_and_spatial_angular_velocity_are_pinocchio_local_and_world(rig, scenarios):
    for sc in scenarios[:100]:
        m = gp.camera_motion(rig, sc.state)

        def R_wc(t, st=sc.state):
            return gp.frame_pose(rig, advance(st, t), "camera").rotation

        R, Rdot = R_wc(0.0), fd(R_wc)
        assert_close(derivation.vee(R.T @ Rdot), m.camera.twist_local[3:], TOL_FD,
                     "omega^b = (R^T Rdot)^vee = LOCAL")
        assert_close(derivation.vee(Rdot @ R.T), m.camera.twist_spatial[3:], TOL_FD,
                     "omega^s = (Rdot R^T)^vee = WORLD")
        assert_close(m.camera.twist_spatial[3:], R @ m.camera.twist_local[3:], 1e-13,
                     "omega^s = R omega^b")


def test_first_order_update_and_the_dot_erratum():
    omega_b = np.array([0.3, -0.2, 0.5])
    R0 = pin.exp3(np.array([0.2, 0.4, -0.1]))
    for dt in (1e-2, 1e-3):
        exact = R0 @ pin.exp3(omega_b * dt)  # body rate held constant
        assert np.max(np.abs(R0 + dt * R0 @ S(omega_b) - exact)) < dt**2  # R(t+dt) ~ R + dt R w^
    # "R = R w^" as converted lost the dot of Rdot: R0 != R0 S(omega_b)
    assert_close(fd(lambda t: R0 @ pin.exp3(omega_b * t)), R0 @ S(omega_b), TOL_FD, "Rdot")


# -------------------------------------------------- Angular Velocities and Euler Angles
def test_zxy_rate_matrix_against_finite_differences():
    for _ in range(50):
        ang = RNG.uniform([-1.4, -3, -3], [1.4, 3, 3])
        rate = RNG.normal(size=3)
        R = euler.zxy_to_matrix(ang)
        Rdot = fd(lambda t, a=ang, r=rate: euler.zxy_to_matrix(a + t * r))
        assert_close(euler.body_rates_from_zxy_rates(ang, rate),
                     derivation.vee(R.T @ Rdot), TOL_FD, "omega = T phi_dot (body)")
        assert_close(euler.zxy_rates_from_body_rates(ang, euler.body_rates_from_zxy_rates(
            ang, rate)), rate, 1e-12, "T^-1 T = I")
        assert_close(euler.zxy_from_matrix(R), ang, 1e-12, "angle read-out")
        rot = pin.rpy.rotate
        assert_close(R, rot("z", ang[2]) @ rot("x", ang[0]) @ rot("y", ang[1]), TOL_EXACT, "ZXY")


def test_zxy_and_zyx_singularities_raise_never_infinity():
    with pytest.raises(gp.SingularityError, match="ZXY"):
        euler.zxy_rates_from_body_rates([math.pi / 2, 0.3, 0.1], [0.1, 0.2, 0.3])
    with pytest.raises(gp.SingularityError, match="ZYX"):
        euler.rpy_rates_from_body_rates([0.3, -math.pi / 2, 0.1], [0.1, 0.2, 0.3])
    # Pinocchio alone returns huge numbers there, without a word
    raw = pin.rpy.computeRpyJacobianInverse(np.array([0.3, math.pi / 2, 0.1]), pin.LOCAL)
    assert np.max(np.abs(raw)) > 1e12
    # 89.9 deg works: large but finite
    big = euler.rpy_rates_from_body_rates([0.3, math.radians(89.9), 0.1], [0.0, 0.2, 0.3])
    assert np.all(np.isfinite(big)) and np.max(np.abs(big)) > 100


def test_zxy_read_out_at_gimbal_lock():
    R = euler.zxy_to_matrix([math.pi / 2, 0.4, 0.9])
    ang = euler.zxy_from_matrix(R)
    assert ang[0] == pytest.approx(math.pi / 2)
    assert_close(euler.zxy_to_matrix(ang), R, 1e-12, "same rotation")


@settings(max_examples=200, deadline=None)
@given(r=st.floats(-3, 3), p=st.floats(-1.5, 1.5), y=st.floats(-3, 3),
       w=st.lists(st.floats(-5, 5), min_size=3, max_size=3))
def test_zyx_rates_match_the_notes_eq7_and_finite_differences(r, p, y, w):
    rpy_dot = euler.rpy_rates_from_body_rates([r, p, y], w)
    note = derivation.euler_rates_zyx(r, p, np.array(w))  # [yaw, pitch, roll] order
    assert_close(rpy_dot, note[::-1], 1e-10, "pin.rpy vs eq. (7)")
    assert_close(euler.body_rates_from_rpy_rates([r, p, y], rpy_dot), w, 1e-10, "round trip")


# ------------------------------------------------------------------ Transforming Velocities
def test_transforming_velocities_between_two_frames_of_one_body():
    omega_s, v = RNG.normal(size=3), RNG.normal(size=3)
    H_C = motion_of(pin.exp3(RNG.normal(size=3)), omega_s, RNG.normal(size=3), v)
    cMb = pin.SE3(pin.exp3(RNG.normal(size=3)), RNG.normal(size=3)).homogeneous

    def H_B(t):
        return H_C(t) @ cMb

    p_dot_C, p_dot_B = fd(lambda t: H_C(t)[:3, 3]), fd(lambda t: H_B(t)[:3, 3])
    R_C, R_B = H_C(0)[:3, :3], H_B(0)[:3, :3]
    r_CB = H_B(0)[:3, 3] - H_C(0)[:3, 3]
    # world axes: [pdot_B; w_B] = [[I, -S(r_CB)], [0, I]] [pdot_C; w_C], and w_C = w_B
    lhs = np.block([[np.eye(3), -S(r_CB)], [np.zeros((3, 3)), np.eye(3)]]) @ np.r_[p_dot_C,
                                                                                   omega_s]
    assert_close(lhs, np.r_[p_dot_B, omega_s], TOL_FD, "world-axes transform")
    # body axes (the adjoint): [pdot_B^B; w_B^B] = [[R_CB, -R_CB S(r^C)], [0, R_CB]] [...]^C
    R_BC = R_B.T @ R_C  # the slides' R_C^B: C coordinates to B coordinates
    r_C = R_C.T @ r_CB
    Ad = np.block([[R_BC, -R_BC @ S(r_C)], [np.zeros((3, 3)), R_BC]])
    V_C = np.r_[R_C.T @ p_dot_C, R_C.T @ omega_s]
    V_B = np.r_[R_B.T @ p_dot_B, R_B.T @ omega_s]
    assert_close(Ad @ V_C, V_B, TOL_FD, "body-axes adjoint")
    bMc = pin.SE3(cMb).inverse()
    assert_close(Ad, bMc.action, 1e-13, "the slides' 6x6 = pin.SE3.action, [v; w] order")
    assert_close(bMc.act(pin.Motion(V_C)).vector, V_B, TOL_FD, "SE3.act on a Motion")


def test_R_S_RT_is_S_of_R_omega():
    for _ in range(20):
        R, w = pin.exp3(RNG.normal(size=3)), RNG.normal(size=3)
        assert_close(R @ S(w) @ R.T, S(R @ w), TOL_EXACT, "R S(w) R^T = S(R w)")


def test_adjoint_relates_two_frames_of_the_rig(rig, scenarios):
    """camera_link and camera_optical_frame are two frames of one body (the camera)."""
    for sc in scenarios[:50]:
        m = gp.camera_motion(rig, sc.state)
        cMo = pin.SE3(m.camera.R_wf, m.camera.p_f_w).actInv(pin.SE3(m.optical.R_wf,
                                                                    m.optical.p_f_w))
        assert_close(cMo.action @ m.optical.twist_local, m.camera.twist_local, 1e-12,
                     "V_C = Ad(C_M_O) V_O")


# ------------------------------------------------ Homogeneous Transformations and SE(3)
def test_homogeneous_transformation():
    M = pin.SE3(pin.exp3(RNG.normal(size=3)), RNG.normal(size=3))
    H = M.homogeneous
    assert_close(H[:3, :3], M.rotation, 0, "R block")
    assert_close(H[:3, 3], M.translation, 0, "T block")
    assert_close(H[3], [0, 0, 0, 1], 0, "last row")
    p = RNG.normal(size=3)
    assert_close((H @ np.append(p, 1.0))[:3], M.act(p), TOL_EXACT, "H P = [R p + T; 1]")


def test_derivative_of_a_homogeneous_transformation_is_the_twist(rig, scenarios):
    """S_h = Hdot H^-1 (spatial, pin.WORLD) and H^-1 Hdot (body, pin.LOCAL) on the camera."""
    for sc in scenarios[:100]:
        m = gp.camera_motion(rig, sc.state)

        def H(t, st=sc.state):
            return gp.frame_pose(rig, advance(st, t), "camera").homogeneous

        H0, Hdot = H(0.0), fd(H)
        Sh = Hdot @ np.linalg.inv(H0)
        R, T = H0[:3, :3], H0[:3, 3]
        Rdot, Tdot = Hdot[:3, :3], Hdot[:3, 3]
        assert_close(Sh[:3, :3], Rdot @ R.T, TOL_FD, "upper-left block")
        assert_close(Sh[:3, 3], Tdot - Rdot @ R.T @ T, TOL_FD, "upper-right block")
        assert_close(Sh[3], np.zeros(4), TOL_FD, "last row")
        xi_s = np.r_[Sh[:3, 3], derivation.vee(Sh[:3, :3])]
        assert_close(xi_s, m.camera.twist_spatial, TOL_FD, "Hdot H^-1 = WORLD twist [v; w]")
        Sb = np.linalg.inv(H0) @ Hdot
        assert_close(np.r_[Sb[:3, 3], derivation.vee(Sb[:3, :3])], m.camera.twist_local,
                     TOL_FD, "H^-1 Hdot = LOCAL twist")
    # erratum: the printed Hdot Hdot^-1 is the identity wherever Hdot is invertible, not a twist
    assert np.max(np.abs(Sh - np.eye(4))) > 0.5


def test_exponential_map_onto_SE3():
    for _ in range(30):
        xi = np.r_[RNG.uniform(-3, 3, 3), RNG.uniform(-2, 2, 3)]  # [v; omega], |omega| < pi
        xi_hat = np.zeros((4, 4))
        xi_hat[:3, :3] = S(xi[3:])
        xi_hat[:3, 3] = xi[:3]
        M = pin.exp6(pin.Motion(xi))
        assert_close(M.homogeneous, expm(xi_hat), 1e-12, "exp6 = expm of xi^ (property 1)")
        assert_close(pin.log6(M).vector, xi, 1e-12, "log6(exp6(xi)) = xi")
        H = pin.SE3(pin.exp3(RNG.uniform(-3, 3, 3)), RNG.uniform(-5, 5, 3))
        assert_close(pin.exp6(pin.log6(H)).homogeneous, H.homogeneous, 1e-12, "property 2")


def test_constant_point_of_a_moving_body(rig, scenarios):
    """Qdot = Hdot P; H^-1 Qdot = H^-1 Hdot P (slide 'Derivative of Homogeneous Transformation')."""
    sc = scenarios[0]
    m = gp.camera_motion(rig, sc.state)
    P = np.array([2.0, -1.0, 0.5, 1.0])

    def Q(t):
        return gp.frame_pose(rig, advance(sc.state, t), "camera").homogeneous @ P

    Qdot = fd(Q)
    omega, v = m.camera.omega_f_w, m.camera.v_f_w
    assert_close(Qdot[:3], v + np.cross(omega, Q(0.0)[:3] - m.camera.p_f_w), TOL_FD, "Qdot")
    H0 = gp.frame_pose(rig, sc.state, "camera").homogeneous
    body = np.linalg.inv(H0) @ Qdot
    assert_close(body[:3], m.camera.v_f_f + np.cross(m.camera.omega_f_f, P[:3]), TOL_FD,
                 "in the body frame")
