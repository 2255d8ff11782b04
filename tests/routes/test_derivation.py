"""The note's hand derivation, step by step, against independent truth; the errata's proofs.

Each test names the equation it checks. Errata tests show both halves: the corrected form
agrees with independent truth, and the form as printed in the seed does not.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from gimbalpin.routes import derivation as d
from gimbalpin.routes.check import advance

from conftest import assert_close

TOL_FD = 1e-8  # 5-point differences with h = 1e-4 on these smooth functions


def fd(f, h=1e-4):
    """5-point central difference of f at t = 0."""
    return (f(-2 * h) - 8 * f(-h) + 8 * f(h) - f(2 * h)) / (12 * h)


def random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append(gp.State.from_rpy(
            rng.uniform(-20, 20, 3),
            [rng.uniform(-3, 3), rng.uniform(-1.3, 1.3), rng.uniform(-3, 3)],
            rng.uniform(-10, 10, 3), rng.uniform(-2, 2, 3),
            rng.uniform(-2.8, 2.8), rng.uniform(-0.5, 2.0),
            rng.uniform(-2, 2), rng.uniform(-2, 2),
        ))
    return out


STATES = random_states(100)


def test_skew_and_vee():
    w, u = np.array([0.3, -1.2, 2.0]), np.array([-0.7, 0.4, 1.1])
    np.testing.assert_allclose(d.skew(w) @ u, np.cross(w, u), atol=1e-15)
    np.testing.assert_array_equal(d.skew(w), pin.skew(w))
    np.testing.assert_allclose(d.vee(d.skew(w)), w, atol=0)


def test_eq1_rotation_and_its_inverse():
    for st in STATES:
        r, p, y = d.rpy_from_rotation(st.R_wb)
        assert_close(d.rot_z(y) @ d.rot_y(p) @ d.rot_x(r), st.R_wb, 1e-14, "eq. (1)")
        assert_close(np.array([r, p, y]), pin.rpy.matrixToRpy(st.R_wb), 1e-13, "read-out")


def test_eq3_eq4_stabilizer_rotation_is_the_body_yaw():
    for st in STATES:
        r, p, y = d.rpy_from_rotation(st.R_wb)
        assert_close(st.R_wb @ d.rot_x(-r) @ d.rot_y(-p), d.stabilizer_rotation(y), 1e-14,
                     "eq. (3) = eq. (4)")


def test_eq5_erratum_derivative_of_Rz_has_zero_in_the_corner():
    psi, psi_dot = 0.8, 1.7
    dRz = fd(lambda t: d.rot_z(psi + psi_dot * t))
    s, c = math.sin(psi), math.cos(psi)
    corrected = psi_dot * np.array([[-s, -c, 0], [c, -s, 0], [0, 0, 0]])
    printed = psi_dot * np.array([[-s, -c, 0], [c, -s, 0], [0, 0, 1]])
    assert_close(dRz, corrected, TOL_FD, "eq. (5) corrected")
    assert abs(dRz[2, 2] - printed[2, 2]) == pytest.approx(psi_dot, abs=1e-9)
    # and the LHS of (5): [omega_s_w]x R_WS with omega_s_w = [0, 0, psi_dot] (eq. (6))
    assert_close(d.skew([0, 0, psi_dot]) @ d.rot_z(psi), corrected, 1e-15, "eq. (5) LHS")


def _euler_rate_map_from_pinocchio(roll, pitch):
    """[psi_dot, theta_dot, phi_dot] = K omega_b_b, from Pinocchio's RPY Jacobian."""
    E = pin.rpy.computeRpyJacobian(np.array([roll, pitch, 0.0]), pin.LOCAL)  # omega = E rpy_dot
    return np.linalg.inv(E)[[2, 1, 0]]  # reorder rpy -> (yaw, pitch, roll), the note's order


def test_eq7_corrected_matches_pinocchio_rpy_jacobian():
    for st in STATES:
        r, p, _ = d.rpy_from_rotation(st.R_wb)
        want = _euler_rate_map_from_pinocchio(r, p) @ st.omega_b_b
        assert_close(d.euler_rates_zyx(r, p, st.omega_b_b), want, 1e-12, "eq. (7)")


def test_eq7_erratum_printed_forms_are_wrong():
    r, p, y = 0.5, -0.4, 1.0
    w = np.array([0.3, -0.8, 0.6])
    sr, cr, sp, cp, sy = math.sin(r), math.cos(r), math.sin(p), math.cos(p), math.sin(y)
    M = np.array([[-sp, 0, 1], [sr * cp, cr, 0], [cr * cp, -sr, 0]])  # Euler rates -> omega
    N_printed = np.array([[0, sr / cp, cr / cp], [0, cr, -sy], [1, sr * sp / cp, cr * sp / cp]])
    N_fixed = N_printed.copy()
    N_fixed[1, 2] = -sr
    truth = _euler_rate_map_from_pinocchio(r, p) @ w
    assert_close(np.linalg.inv(M), N_fixed, 1e-14, "N is M^-1")
    assert_close(N_fixed @ w, truth, 1e-14, "corrected (7)")
    assert np.max(np.abs(np.linalg.inv(M) @ N_printed @ w - truth)) > 0.1  # as printed
    assert np.max(np.abs(N_printed @ w - truth)) > 0.1  # -s_psi in place of -s_phi


def test_eq8_stabilizer_angular_velocity_against_finite_differences():
    for st in STATES:
        r, p, _ = d.rpy_from_rotation(st.R_wb)

        def R_ws(t, st=st):
            return d.stabilizer_rotation(d.rpy_from_rotation(advance(st, t).R_wb)[2])

        omega_fd = d.vee(fd(R_ws) @ R_ws(0.0).T)
        assert_close(d.stabilizer_angular_velocity(r, p, st.omega_b_b), omega_fd, TOL_FD,
                     "eq. (8)")


def test_eq9_eq10_gimbal_rotation_written_out():
    for st in STATES:
        assert_close(d.gimbal_rotation(st.gimbal_yaw, st.gimbal_pitch),
                     d.rot_z(st.gimbal_yaw) @ d.rot_y(st.gimbal_pitch), 1e-15, "eq. (10)")


def test_eq12_gimbal_rotation_rate_against_finite_differences():
    for st in STATES:
        D = d.gimbal_rotation_rate(st.gimbal_yaw, st.gimbal_pitch, st.gimbal_yaw_rate,
                                   st.gimbal_pitch_rate)
        D_fd = fd(lambda t, st=st: d.gimbal_rotation(st.gimbal_yaw + st.gimbal_yaw_rate * t,
                                                     st.gimbal_pitch + st.gimbal_pitch_rate * t))
        assert_close(D, D_fd, TOL_FD, "eq. (12) matrix")


def test_eq12_camera_angular_velocity_and_remark1():
    for st in STATES:
        h = d.derive(st, [0.1, -0.2, 0.3])
        assert h.remark1_residual < 1e-14

        def R_wc(t, st=st):
            s = advance(st, t)
            yaw = d.rpy_from_rotation(s.R_wb)[2]
            return d.camera_rotation(d.stabilizer_rotation(yaw), s.gimbal_yaw, s.gimbal_pitch)

        assert_close(h.omega_c_w, d.vee(fd(R_wc) @ R_wc(0.0).T), TOL_FD, "omega_C")


def test_remark1_detects_a_wrong_derivative():
    st = STATES[0]
    h = d.derive(st, [0.1, -0.2, 0.3])
    wrong = d.gimbal_rotation_rate(st.gimbal_yaw, st.gimbal_pitch, st.gimbal_yaw_rate,
                                   st.gimbal_pitch_rate).copy()
    wrong[2, 0] = -wrong[2, 0]  # one sign slip in the hand derivative
    _, _, residual = d.camera_angular_velocity(h.omega_s_w, h.R_ws, h.R_wc, wrong)
    assert residual > 1e-2


def test_eq13_erratum_camera_velocity():
    t_bs = np.array([0.12, -0.03, -0.09]) * 20  # a long arm makes the term visible
    for st in STATES:
        v_fd = fd(lambda t, st=st: d.camera_position(advance(st, t).p_b_w, advance(st, t).R_wb,
                                                     t_bs))
        assert_close(d.camera_velocity(st.v_b_w, st.R_wb, st.omega_b_b, t_bs), v_fd, TOL_FD,
                     "eq. (13) corrected")
    st = STATES[1]
    omega_b_w = st.R_wb @ st.omega_b_b
    printed = st.v_b_w + st.R_wb @ np.cross(omega_b_w, t_bs)  # R_WB [W omega_B]x B_t_C
    v_fd = fd(lambda t: d.camera_position(advance(st, t).p_b_w, advance(st, t).R_wb, t_bs))
    assert np.max(np.abs(printed - v_fd)) > 1e-2


def test_eq17_derivative_of_the_inverse_rotation():
    st = STATES[2]
    h = d.derive(st, [0.1, -0.2, 0.3])

    def R_cw(t):
        s = advance(st, t)
        yaw = d.rpy_from_rotation(s.R_wb)[2]
        return d.camera_rotation(d.stabilizer_rotation(yaw), s.gimbal_yaw, s.gimbal_pitch).T

    assert_close(fd(R_cw), -h.R_wc.T @ d.skew(h.omega_c_w), TOL_FD, "eq. (17)")


@pytest.mark.parametrize("moving", [False, True])
def test_eq18_point_velocity_against_finite_differences(moving):
    t_bs = np.array([0.12, -0.03, -0.09])
    rng = np.random.default_rng(5)
    for st in STATES:
        p_i = rng.uniform(-60, 60, 3)
        v_i = rng.uniform(-5, 5, 3) if moving else np.zeros(3)
        h = d.derive(st, t_bs, p_i, v_i if moving else None)

        def p_i_c(t, st=st, p_i=p_i, v_i=v_i):
            s = advance(st, t)
            g = d.derive(s, t_bs, p_i + t * v_i)
            return g.p_i_c

        assert_close(h.pdot_i_c, fd(p_i_c), 1e-7, "eq. (18)")


def test_derivation_module_does_not_use_pinocchio():
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(d))
    imported = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import)
                for a in n.names}
    imported |= {n.module.split(".")[0] for n in ast.walk(tree)
                 if isinstance(n, ast.ImportFrom) and n.module}
    assert imported <= {"__future__", "math", "dataclasses", "typing", "numpy"}, imported
