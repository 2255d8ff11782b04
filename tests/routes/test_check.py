"""The comparison of routes: Pinocchio vs the note's closed form vs finite differences."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gimbalpin as gp
from gimbalpin.routes import check, derivation
from gimbalpin.routes.check import (
    QUANTITIES,
    adjoint_route,
    closed_form_route,
    finite_difference_route,
    pinocchio_route,
    run_check,
    sample_scenarios,
)
from rigs import general_rigs

from conftest import TOL_EXACT, TOL_FD, assert_close


# 1000 states (2-3 s); test_every_path_in_every_mode_on_every_rig and the property
# tests compare the same routes on fewer states
@pytest.mark.slow
def test_three_routes_and_finite_differences_agree_on_1000_states(rig, scenarios):
    """The core claim, written out without the report machinery."""
    assert len(scenarios) >= 1000
    for i, sc in enumerate(scenarios):
        pin_r = pinocchio_route(rig, sc.state, sc.p_i_w, sc.v_i_w)
        hand = closed_form_route(rig, sc.state, sc.p_i_w, sc.v_i_w)
        adj = adjoint_route(rig, sc.state, sc.p_i_w, sc.v_i_w)
        fdr = finite_difference_route(rig, sc.state, sc.p_i_w, sc.v_i_w)
        for qty, (_, is_rate) in QUANTITIES.items():
            a, b, c = getattr(pin_r, qty), getattr(hand, qty), getattr(adj, qty)
            assert_close(a, b, TOL_EXACT, f"sample {i} {qty} pinocchio vs closed form")
            assert_close(a, c, TOL_EXACT, f"sample {i} {qty} pinocchio vs adjoint")
            assert_close(b, c, TOL_EXACT, f"sample {i} {qty} closed form vs adjoint")
            if is_rate:
                ref = getattr(fdr, qty)
                assert_close(a, ref, TOL_FD, f"sample {i} {qty} pinocchio vs FD")
                assert_close(b, ref, TOL_FD, f"sample {i} {qty} hand vs FD")
                assert_close(c, ref, TOL_FD, f"sample {i} {qty} adjoint vs FD")
        assert hand.remark1_residual < 1e-14


def test_report_passes_and_lists_every_comparison(rig, scenarios):
    report = run_check(rig, scenarios[:200], seed=12345)
    assert report.routes == ["pinocchio", "closed_form", "adjoint", "batch", "hotpath"]
    assert not report.skipped_routes
    assert report.passed, report.format_table()
    pairs = {(r.quantity, r.a, r.b) for r in report.rows}
    for qty, (_, is_rate) in QUANTITIES.items():
        for a, b in itertools.combinations(report.routes, 2):
            # the hot path gives the camera and the point, not the stabilizer's own motion
            expected = not (qty == "omega_s_w" and "hotpath" in (a, b))
            assert ((qty, a, b) in pairs) == expected, (qty, a, b)
        for a in report.routes:
            expected = is_rate and not (qty == "omega_s_w" and a == "hotpath")
            assert ((qty, a, "finite_diff") in pairs) == expected, (qty, a)
    d = report.to_dict()
    assert d["passed"] is True and d["samples"] == 200
    assert d["remark1_residual"]["worst"] < 1e-14
    assert "pdot_i_c" in report.format_table()


def test_report_fails_on_a_wrong_route(rig, scenarios):
    """A route with the misprinted eq. (13) must make the check fail on v_C and the point."""

    def misprinted_eq13(rig_, state, p_i_w, v_i_w):
        good = closed_form_route(rig_, state, p_i_w, v_i_w)
        t_bs = rig_.note_geometry().t_bs
        v_c_w = state.v_b_w + state.R_wb @ np.cross(state.R_wb @ state.omega_b_b, t_bs)
        p_c = good.p_c_w
        pdot = derivation.point_velocity_in_camera(good.R_wc, good.omega_c_w, p_c, v_c_w,
                                                      p_i_w, v_i_w)
        return check.RouteResult(good.R_wc, p_c, good.omega_s_w, good.omega_c_w, v_c_w,
                                 good.p_i_c, pdot, good.remark1_residual)

    routes = {"pinocchio": pinocchio_route, "misprinted": misprinted_eq13}
    report = run_check(rig, scenarios[:50], routes=routes)
    assert not report.passed
    failed = {(r.quantity, r.a, r.b) for r in report.rows if not r.passed}
    assert ("v_c_w", "pinocchio", "misprinted") in failed
    assert ("v_c_w", "misprinted", "finite_diff") in failed
    assert ("pdot_i_c", "misprinted", "finite_diff") in failed
    assert ("v_c_w", "pinocchio", "finite_diff") not in failed
    assert "FAIL" in report.format_table()


def test_closed_form_is_skipped_where_it_does_not_apply(rig):
    text = gp.default_urdf_path().read_text().replace(
        '<child link="camera_link"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>',
        '<child link="camera_link"/>\n    <origin xyz="0.03 0.01 -0.02" rpy="0 0 0"/>')
    other = gp.Rig.from_urdf_string(text)
    report = run_check(other, sample_scenarios(other, 30, seed=1))
    assert report.routes == ["pinocchio", "adjoint", "batch", "hotpath"]
    assert "closed_form" in report.skipped_routes
    assert report.passed  # Pinocchio and the adjoint route still agree with finite differences
    assert all("closed_form" not in (r.a, r.b) for r in report.rows)


def test_sampling_is_seeded_and_stays_in_its_documented_box(rig):
    a = sample_scenarios(rig, 500, seed=3)
    b = sample_scenarios(rig, 500, seed=3)
    c = sample_scenarios(rig, 500, seed=4)
    np.testing.assert_array_equal(a[10].state.R_wb, b[10].state.R_wb)
    assert not np.array_equal(a[10].state.R_wb, c[10].state.R_wb)
    pitch = np.array([s.state.rpy[1] for s in a])
    assert np.max(np.abs(pitch)) <= math.radians(80) + 1e-12
    yaw_j, pitch_j = rig.joints["gimbal_yaw"], rig.joints["gimbal_pitch"]
    assert all(yaw_j.lower <= s.state.gimbal_yaw <= yaw_j.upper for s in a)
    assert all(pitch_j.lower <= s.state.gimbal_pitch <= pitch_j.upper for s in a)
    assert all(np.all(s.v_i_w == 0) for s in a[0::2])
    assert all(np.any(s.v_i_w != 0) for s in a[1::2])
    with pytest.raises(gp.InvalidInputError, match="samples"):
        sample_scenarios(rig, 0)


finite = dict(allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(
    pos=st.lists(st.floats(-1e3, 1e3, **finite), min_size=3, max_size=3),
    roll=st.floats(-math.pi, math.pi, **finite),
    pitch=st.floats(-1.55, 1.55, **finite),
    yaw=st.floats(-math.pi, math.pi, **finite),
    vel=st.lists(st.floats(-30, 30, **finite), min_size=3, max_size=3),
    omega=st.lists(st.floats(-5, 5, **finite), min_size=3, max_size=3),
    gimbal=st.lists(st.floats(-3, 3, **finite), min_size=4, max_size=4),
    point=st.lists(st.floats(-1e3, 1e3, **finite), min_size=3, max_size=3),
    point_vel=st.lists(st.floats(-20, 20, **finite), min_size=3, max_size=3),
)
def test_property_pinocchio_equals_closed_form(free_rig, pos, roll, pitch, yaw, vel, omega, gimbal,
                                               point, point_vel):
    state = gp.State.from_rpy(pos, [roll, pitch, yaw], vel, omega, *gimbal)
    p, v = np.array(point), np.array(point_vel)
    a = pinocchio_route(free_rig, state, p, v)
    b = closed_form_route(free_rig, state, p, v)
    # near |pitch| = 1.55 rad the stabilizer rates are ~ 50x the body rate and the angular
    # velocities sum terms of that size that can cancel (omega_S = omega_B + a1 qd1 + a2 qd2 is
    # vertical, ~0, for a pure body pitch rate): round-off is relative to the rates summed
    # (hypothesis found 1.1e-12 at 192 rad/s, 5.8e-15 relative).
    conf = gp.configure(free_rig, state)
    rates = max(1.0, *(abs(float(r[0])) for r in conf.rates.values()))
    for qty, (_, is_rate) in QUANTITIES.items():
        if qty == "pdot_i_c":
            continue
        ref = np.asarray(getattr(b, qty))
        scale = max(1.0, float(np.max(np.abs(ref))), rates if is_rate else 1.0)
        diff = float(np.max(np.abs(np.asarray(getattr(a, qty)) - ref)))
        assert diff <= TOL_EXACT * scale, f"{qty}: {diff:.3e} > {TOL_EXACT:g} * {scale:.3g}"
    # eq. (18) sums terms that can cancel (a point 400 m up, seen from a yawing camera, moves
    # at ~1 m/s in C while omega x p_i_c is ~400 m/s): round-off is relative to the terms
    # summed, so the scale is the largest of them (hypothesis found such a state).
    terms = max(1.0, float(np.max(np.abs(b.pdot_i_c))),
                rates * float(np.linalg.norm(b.p_i_c)),
                float(np.linalg.norm(b.omega_c_w) * np.linalg.norm(b.p_i_c)),
                float(np.linalg.norm(b.v_c_w)), float(np.linalg.norm(v)))
    diff = float(np.max(np.abs(a.pdot_i_c - b.pdot_i_c)))
    assert diff <= TOL_EXACT * terms, f"pdot_i_c: {diff:.3e} > {TOL_EXACT:g} * {terms:.3g}"


GENERAL = general_rigs()


@pytest.mark.parametrize("mode", ["follow", "lock", "none"])
@pytest.mark.parametrize("name", sorted(GENERAL))
def test_every_path_in_every_mode_on_every_rig(name, mode):
    """Item 6 of the one-house issue: the batch path and the hot path are in the comparison."""
    rig = GENERAL[name].with_settings(stabilizer_mode=mode, lock_yaw=2.0)
    scenarios = sample_scenarios(rig, 120, seed=17)
    if mode == "lock":
        assert len({s.state.lock_yaw for s in scenarios}) == len(scenarios)
    report = run_check(rig, scenarios)
    assert report.passed, report.format_table()
    assert report.mode == mode
    assert {"pinocchio", "adjoint", "batch", "hotpath"} <= set(report.routes)
    pairs = {(r.quantity, r.a, r.b) for r in report.rows}
    assert ("pdot_i_c", "batch", "hotpath") in pairs
    assert ("pdot_i_c", "hotpath", "finite_diff") in pairs
