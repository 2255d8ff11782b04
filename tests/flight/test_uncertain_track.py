"""A track's commands with input errors: each command's pixel and aim uncertainty, against the
library's own pixel_uncertainty and aim_uncertainty at the commanded state, in the CSV and the
summary; NaN (empty cells), never a crash, where they cannot be computed."""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from gimbalpin.bench.track_cases import TARGET, orbit_flight
from gimbalpin.flight.replay import FlightSeries
from gimbalpin.flight.track import track_flight, write_track_csv
from gimbalpin.flight.uncertain_inputs import FlightErrors
from gimbalpin.flight.uncertain_track import check_uncertainty_cost, track_uncertainty
from gimbalpin.uncertainty import InputErrors, aim_uncertainty, pixel_uncertainty
from head3_rigs import bundled
from rigs import mode_rig

ERRORS = InputErrors.from_std(attitude=[0.003, 0.004, 0.02], position=[0.8, 0.6, 1.5],
                              velocity=[0.2, 0.2, 0.1], gimbal=[0.002, 0.003],
                              body_rate=[0.01, 0.01, 0.02], intrinsics=[4.0, 4.0, 2.0, 2.0],
                              target=[0.5, 0.5, 0.2])
V = np.array([0.5, -0.3, 0.0])


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


@pytest.fixture(scope="module")
def orbit():
    return orbit_flight(200)  # 4 s at 50 Hz


@pytest.mark.parametrize("mode", ["follow", "lock"])
def test_each_command_is_the_librarys_pixel_and_aim_uncertainty_at_the_commanded_state(orbit,
                                                                                       mode):
    rig = mode_rig(mode)
    r = track_flight(rig, orbit, TARGET, V, command_rate=5.0)
    u = track_uncertainty(rig, r, FlightErrors(ERRORS, "test"))
    assert len(u.index) == len(r.commands) == 20
    assert set(u.pixel_reason) == {""} and set(u.aim_reason) == {""}
    k = r.intrinsics
    for i, j in enumerate(r.commands.index):
        st = r.commands.states[i]
        p = pixel_uncertainty(rig, st, r.target_w[j], V, ERRORS)
        assert rel(u.pixel_covariance[i], p.pixel.covariance) < 1e-12
        assert rel(u.pixel_rate_std[i], p.pixel_rate.std) < 1e-12
        # the commanded state aims at the target: its pixel is the principal point
        assert np.max(np.abs(p.pixel.value - (k.cx, k.cy))) < 1e-6
        a = aim_uncertainty(rig, orbit.states[j], r.target_w[j], V, ERRORS)
        assert rel(u.angles_std[i], a.angles.std) < 1e-12
        assert rel(u.rates_std[i], a.rates.std) < 1e-12
        # the aim propagated is the command itself (its branch, its angles)
        assert abs(a.aim.state.gimbal_yaw - r.commands.gimbal_yaw[i]) < 1e-7
        assert abs(a.aim.state.gimbal_pitch - r.commands.gimbal_pitch[i]) < 1e-7
        budget = {b: np.trace(c) for b, c in p.pixel.budget.items()}
        assert u.pixel_dominant[i] == max(budget, key=budget.get)


def test_the_csv_columns_at_the_command_rows_and_empty_elsewhere(orbit, tmp_path):
    rig = gp.Rig.default()
    r = track_flight(rig, orbit, TARGET, command_rate=5.0)
    u = track_uncertainty(rig, r, FlightErrors(ERRORS, "test"))
    rows = list(csv.DictReader(write_track_csv(tmp_path / "t.csv", r, None, u).open()))
    assert len(rows) == 200
    cmd = set(r.commands.index.tolist())
    for j, row in enumerate(rows):
        if j not in cmd:
            assert row["command_pixel_u_std"] == "" and row["command_gimbal_yaw_std"] == ""
            continue
        i = int(np.flatnonzero(r.commands.index == j)[0])
        p = pixel_uncertainty(rig, r.commands.states[i], r.target_w[j], None, ERRORS).pixel
        C = p.covariance
        assert float(row["command_pixel_u_std"]) == pytest.approx(math.sqrt(C[0, 0]), rel=1e-12)
        assert float(row["command_pixel_v_std"]) == pytest.approx(math.sqrt(C[1, 1]), rel=1e-12)
        assert float(row["command_pixel_uv_correlation"]) == pytest.approx(
            C[0, 1] / math.sqrt(C[0, 0] * C[1, 1]), rel=1e-9)
        w, vec = np.linalg.eigh(C)  # the ellipse by hand: eigenvalues, the major axis
        a, b = float(row["command_pixel_semi_major"]), float(row["command_pixel_semi_minor"])
        assert a == pytest.approx(math.sqrt(w[1]), rel=1e-9)
        assert b == pytest.approx(math.sqrt(w[0]), rel=1e-9)
        assert float(row["command_pixel_semi_major_95"]) == pytest.approx(
            a * math.sqrt(-2 * math.log(0.05)), rel=1e-12)
        ang = float(row["command_pixel_ellipse_angle"])
        assert -math.pi / 2 < ang <= math.pi / 2
        along = np.array([math.cos(ang), math.sin(ang)])  # from u towards v
        assert abs(abs(along @ vec[:, 1]) - 1.0) < 1e-9
        st = aim_uncertainty(rig, orbit.states[j], r.target_w[j], None, ERRORS)
        assert float(row["command_gimbal_yaw_std"]) == pytest.approx(st.angles.std[0],
                                                                     rel=1e-12)
        assert float(row["command_gimbal_pitch_rate_std"]) == pytest.approx(st.rates.std[1],
                                                                            rel=1e-12)
    s = u.summary()
    a95 = np.sqrt(-2 * np.log(0.05)) * u.pixel_ellipses()[0]
    assert s["pixel_semi_major_95"]["median"] == pytest.approx(float(np.median(a95)), rel=1e-12)
    assert s["pixel_computed"] == s["aim_computed"] == 20
    assert sum(s["dominant"]["pixel"].values()) == 20


def test_a_head_has_the_roll_column():
    rig = bundled()
    t = np.arange(0.0, 2.0, 0.02)
    n = len(t)
    p = np.column_stack([np.full(n, 20.0), 8.0 * (t - 4.0), np.full(n, 30.0)])
    series = FlightSeries(t, gp.StateBatch(p, gp.State.from_rpy([0, 0, 0], [0, 0, 1.2]).R_wb,
                                           [0.0, 8.0, 0.0]))
    r = track_flight(rig, series, [0.0, 0.0, 0.0], command_rate=5.0)
    e = InputErrors.from_std(attitude=[0.003] * 3, position=[0.5] * 3, gimbal=[0.002] * 3)
    u = track_uncertainty(rig, r, FlightErrors(e, "test"))
    assert u.fields == ("yaw", "pitch", "roll")
    cols, _ = u.columns(n)
    assert "command_gimbal_roll_std" in cols and "command_gimbal_roll_rate_std" in cols
    for i, j in enumerate(r.commands.index[:3]):
        a = aim_uncertainty(rig, series.states[j], r.target_w[j], None, e)
        assert rel(u.angles_std[i], a.angles.std) < 1e-12
        c = r.commands  # the commanded camera attitude the head holds
        st = series.states[j].replace(gimbal_yaw=float(c.gimbal_yaw[i]),
                                      gimbal_pitch=float(c.gimbal_pitch[i]),
                                      gimbal_roll=float(c.gimbal_roll[i]),
                                      gimbal_yaw_rate=float(c.gimbal_yaw_rate[i]),
                                      gimbal_pitch_rate=float(c.gimbal_pitch_rate[i]),
                                      gimbal_roll_rate=float(c.gimbal_roll_rate[i]))
        p = pixel_uncertainty(rig, st, r.target_w[j], None, e)
        assert rel(u.pixel_covariance[i], p.pixel.covariance) < 1e-12
        k = rig.intrinsics
        assert np.max(np.abs(p.pixel.value - (k.cx, k.cy))) < 1e-6  # the aim holds it there


def test_not_imaged_out_of_reach_and_no_errors_are_nan_never_a_crash(orbit):
    rig = gp.Rig.default()
    r = track_flight(rig, orbit, TARGET, command_rate=5.0)
    c = r.commands
    # command 3 turned away (gimbal yaw -+ pi, within the limits: the target behind the camera)
    yaw = c.states.gimbal_yaw.copy()
    yaw[3] -= math.copysign(math.pi, yaw[3])
    flipped = replace(c, states=replace_gimbal(c.states, yaw))
    reach = c.out_of_reach.copy()
    reach[5] = True
    u = track_uncertainty(rig, replace(r, commands=replace(flipped, out_of_reach=reach)),
                          FlightErrors(ERRORS, "test"))
    assert u.pixel_reason[3] == "not_imaged" and np.isnan(u.pixel_covariance[3]).all()
    assert u.aim_reason[3] == ""  # the aim is the sample's own, whatever the state's gimbal
    assert u.aim_reason[5] == "out_of_reach" and np.isnan(u.angles_std[5]).all()
    assert u.pixel_reason[5] == ""  # the clamped state still images the target
    cols, undefined = u.columns(len(orbit.t))
    assert undefined["command_pixel_u_std"][c.index[3]]
    assert not undefined["command_pixel_u_std"][c.index[5]]
    assert u.reasons == {"pixel": {"not_imaged": 1}, "aim": {"out_of_reach": 1}}
    assert "pixel: not imaged 1" in u.lines()[-1]

    class Gap(FlightErrors):  # no errors at the samples of the first two commands
        def at(self, i):
            return None if i < c.index[2] else ERRORS

    u = track_uncertainty(rig, r, Gap(ERRORS, "test"))
    assert list(u.pixel_reason[:3]) == ["no_errors", "no_errors", ""]
    assert u.summary()["not_computed"]["aim"] == {"no_errors": 2}


def replace_gimbal(states, yaw):
    return gp.StateBatch(states.p_b_w, states.R_wb, states.v_b_w, states.omega_b_b, yaw,
                         states.gimbal_pitch, states.gimbal_yaw_rate, states.gimbal_pitch_rate)


def test_over_the_nadir_the_aim_has_none_and_the_pixel_has_its_own():
    t = np.arange(0.0, 2.0, 0.02)
    n = len(t)
    p = np.column_stack([np.zeros(n), 4.0 * (t - 1.0), np.full(n, 30.0)])  # over it at 1 s
    series = FlightSeries(t, gp.StateBatch(p, gp.State.from_rpy([0, 0, 0], [0, 0, 0.3]).R_wb,
                                           [0.0, 4.0, 0.0]))
    rig = gp.Rig.default()
    # the target on the yaw axis at sample 50: below the yaw joint's origin (Pinocchio's)
    m, d = rig.model, rig.model.createData()
    pin.forwardKinematics(m, d, rig.engine.solver.qv(series.states[50])[0])
    axis = d.oMi[m.getJointId(rig.joints["gimbal_yaw"].name)]
    target = axis.translation - axis.rotation[:, 2] * axis.translation[2] / axis.rotation[2, 2]
    r = track_flight(rig, series, target, command_rate=10.0)
    u = track_uncertainty(rig, r, FlightErrors(ERRORS, "test"))
    at = int(np.flatnonzero(r.commands.index == 50)[0])  # the sample straight above
    assert u.aim_reason[at] == "yaw_free", u.aim_reason  # its error unbounded: none
    assert np.isnan(u.angles_std[at]).all()
    assert u.pixel_reason[at] == "" and np.isfinite(u.pixel_covariance[at]).all()
    assert u.reasons == {"pixel": {}, "aim": {"yaw_free": 1}}


def test_refused_in_one_message(orbit):
    rig = gp.Rig.default()
    r = track_flight(rig, orbit, TARGET, command_rate=5.0)
    with pytest.raises(gp.InvalidInputError, match="uncertainty.gimbal"):
        track_uncertainty(rig, r, FlightErrors(InputErrors.from_std(gimbal=[0.1, 0.1, 0.1]),
                                               "f"))
    with pytest.raises(gp.InvalidInputError, match="--uncertainty: expected errors of an "
                                                   "input the results depend on"):
        track_uncertainty(rig, r, FlightErrors(InputErrors.from_std(ground_height=1.0), "f"))
    with pytest.raises(gp.InvalidInputError, match="--command-rate: expected at most 30,000"):
        check_uncertainty_cost(30_001)
    check_uncertainty_cost(30_000)


def test_file_blocks_fill_the_logs_and_the_logs_win():
    from gimbalpin.flight.log_errors import LogErrors

    t = np.arange(3.0)
    pos = np.stack([np.eye(3) * (k + 1.0) for k in range(3)])
    pos[2] = np.nan  # the log says nothing at sample 2
    att = np.stack([np.eye(3) * 1e-4] * 3)
    log = LogErrors(t, 10.0, "f.ulg", position=pos, attitude=att, attitude_frame="body",
                    source={"position": "P", "attitude": "A"})
    file = InputErrors.from_std(position=[9.0, 9.0, 9.0], gimbal=[0.01, 0.01])
    e = FlightErrors(file, "the file", log)
    got = e.at(1)
    np.testing.assert_array_equal(got.covariances["position"], np.eye(3) * 2.0)  # the log's
    np.testing.assert_array_equal(got.covariances["gimbal"], np.eye(2) * 1e-4)  # the file's
    assert got.attitude_frame == "body"
    np.testing.assert_array_equal(e.at(2).covariances["position"], np.eye(3) * 81.0)
    assert e.sources()["position"] == "f.ulg: P; where the log gives none, the file"
    assert e.sources()["gimbal"] == "the file"
    assert FlightErrors(InputErrors.from_std(attitude=[1e-3] * 3), "x", replace(
        log, attitude=None)).at(0).attitude_frame == "world"  # the file's, the log giving none
    assert FlightErrors(None, "", replace(log, attitude=att * np.nan, position=pos * np.nan)
                        ).at(0) is None


def test_every_command_whose_yaw_is_held_has_no_aim_uncertainty():
    """Near the nadir a track holds the yaw (free, or its plan): those commands are not the
    aim's function, so no aim std (found by an adversarial pass: 8-28 rad were reported)."""
    t = np.arange(0.0, 10.0, 0.1)
    n = len(t)
    p = np.column_stack([t - 5.0, np.zeros(n), np.full(n, 30.0)])
    series = FlightSeries(t, gp.StateBatch(p, np.eye(3), [1.0, 0.0, 0.0]))
    rig = gp.Rig.default()
    r = track_flight(rig, series, [0.0, 0.0, 0.0], command_rate=10.0)
    held = np.asarray(r.commands.yaw_free)
    assert held.any()
    u = track_uncertainty(rig, r, FlightErrors(ERRORS, "test"))
    assert np.all(u.aim_reason[held] == "yaw_free")
    assert np.isnan(u.angles_std[held]).all() and np.isnan(u.rates_std[held]).all()
    assert np.isfinite(u.angles_std[~held & (u.aim_reason == "")]).all()
