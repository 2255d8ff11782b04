"""gimbalpin.flight.log_errors: the errors a log states, read back as the covariances written.

Synthetic logs (tests/log_error_logs.py) write known standard deviations in each format's
fields; what comes back is checked against those numbers in gimbalpin's frames, converted here
by hand (NED (n, e, d) to ENU is (e, n, -d)). The shared real logs check the physics the module
relies on against the logs themselves: PX4's eph^2 is the EKF's P_NN + P_EE.
Tolerances: 1e-12 relative where the written value is read back at its own time (the time
rounded to float64 moves the interpolation by ~1e-14); float32's ~1e-6 where a quaternion is
converted; 1e-8 absolute for bags read on a series' times: their Unix-time stamps as float64
seconds resolve 2.4e-7 s (the covariances written change by < 0.05 per second).
"""

from __future__ import annotations

import numpy as np
import pytest

from ardupilot_data import LOG171, needs_log171
from gimbalpin.errors import InputFileError, InvalidInputError
from gimbalpin.flight.log_errors import LogErrors, log_errors
from gimbalpin.flight.log_errors_blocks import diagonal, enu_of_ned, resample
from gimbalpin.flight.sources import read_flight
from known_motion import known_motion
from log_error_logs import (
    FIX_COV,
    POSE_BASE,
    POSE_SLOPE,
    T0_US,
    TWIST_BASE,
    TWIST_SLOPE,
    f32,
    std,
    sym,
    write_cov_bag,
    write_dataflash,
    write_px4,
    write_tlog_errors,
)
from px4_data import DATA, needs_logs
from shared_data import BAG_MCAP, BAG_SQLITE, PX4_MSGS, VTOL_TLOG, needs_ros2_bags, needs_vtol_tlog

pytest.importorskip("pymavlink")
EXACT = dict(rtol=1e-12, atol=0.0)
F32 = dict(rtol=1e-6, atol=0.0)
BAG = dict(rtol=0.0, atol=1e-8)


def enu_diag(n, e, d) -> np.ndarray:
    """(M, 3, 3) diagonal ENU covariance of NED variances (n, e, d), by hand."""
    return diagonal(np.column_stack([e, n, d]))


# ------------------------------------------------------------------ the arithmetic


def test_ned_to_enu_is_the_permutation_and_signs_by_hand():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(5, 3, 3))
    cov = a @ a.transpose(0, 2, 1)
    out = enu_of_ned(cov)
    p, s = (1, 0, 2), (1.0, 1.0, -1.0)  # ENU axis i is s_i times NED axis p_i
    for i in range(3):
        for j in range(3):
            np.testing.assert_array_equal(out[:, i, j], s[i] * s[j] * cov[:, p[i], p[j]])


def test_resample_is_linear_between_samples_and_nan_outside():
    t_src = np.array([1.0, 2.0, 4.0])
    cov = diagonal(np.array([[1.0, 2, 3], [3.0, 2, 1], [5.0, 6, 7]]))
    out = resample(t_src, cov, np.array([0.5, 1.0, 1.25, 3.0, 4.0, 4.5]))
    assert np.isnan(out[[0, 5]]).all()
    np.testing.assert_array_equal(out[1], cov[0])
    np.testing.assert_allclose(out[2, 0, 0], 1.5, **EXACT)  # a quarter of the way: 1 + 2/4
    np.testing.assert_allclose(np.diagonal(out[3]), [4.0, 4.0, 4.0], **EXACT)
    np.testing.assert_array_equal(out[4], cov[2])


# ------------------------------------------------------------------ PX4 ULog


def _px4_times(seconds=4.0):
    k = np.arange(int(seconds * 50) + 1)
    return k * 0.02, T0_US * 1e-6  # the written samples' times from the start, the start


@needs_logs
def test_px4_reads_back_eph_epv_and_the_error_state_attitude(tmp_path):
    path = write_px4(tmp_path / "e.ulg")
    t, t0 = _px4_times()
    e = log_errors(path, t, t0=t0)
    assert e.blocks == ("attitude", "position", "velocity") and e.attitude_frame == "world"
    h = f32(std("eph", t)) ** 2 / 2  # eph^2 = P_NN + P_EE, shared equally
    np.testing.assert_allclose(e.position, diagonal(np.column_stack(
        [h, h, f32(std("epv", t)) ** 2])), **EXACT)
    hv = f32(std("evh", t)) ** 2 / 2
    np.testing.assert_allclose(e.velocity, diagonal(np.column_stack(
        [hv, hv, f32(std("evv", t)) ** 2])), **EXACT)
    var = [f32(std(n, t) ** 2) for n in ("rot_n", "rot_e", "rot_d")]  # float32 variances
    np.testing.assert_allclose(e.attitude, enu_diag(*var), **EXACT)
    x = e.at(10)
    assert x.attitude_frame == "world" and x.blocks == ("attitude", "position", "velocity")
    np.testing.assert_array_equal(x.covariances["position"], e.position[10])


@needs_logs
def test_px4_on_the_series_times_the_variances_interpolate(tmp_path):
    path = write_px4(tmp_path / "e.ulg")
    series = read_flight(path, rate=30.0)
    e = log_errors(path, rate=30.0)
    np.testing.assert_array_equal(e.t, series.t)
    assert e.t0 == series.t0
    t_log, _ = _px4_times()
    want = np.interp(e.t + e.t0 - T0_US * 1e-6, t_log, f32(std("epv", t_log)) ** 2)
    np.testing.assert_allclose(e.position[:, 2, 2], want, rtol=1e-9)


@needs_logs
def test_px4_attitude_follows_the_primary_instance(tmp_path):
    path = write_px4(tmp_path / "e.ulg", switch_at=2.0)
    t, t0 = _px4_times()
    e = log_errors(path, t, t0=t0)
    var = enu_diag(*[f32(std(n, t) ** 2) for n in ("rot_n", "rot_e", "rot_d")])
    var1 = enu_diag(*[f32((2 * std(n, t)) ** 2) for n in ("rot_n", "rot_e", "rot_d")])
    before = t < 2.0
    np.testing.assert_allclose(e.attitude[before], var[before], **EXACT)
    np.testing.assert_allclose(e.attitude[~before], var1[~before], **EXACT)
    assert "primary_instance" in e.source["attitude"]


@needs_logs
def test_px4_quaternion_layout_gives_no_attitude(tmp_path):
    path = write_px4(tmp_path / "q.ulg", layout="quat")
    t, t0 = _px4_times()
    e = log_errors(path, t, t0=t0)
    assert e.blocks == ("position", "velocity") and e.attitude is None
    assert "attitude" not in e.at(0)


@needs_logs
def test_px4_gps_horizontal_where_the_replay_took_gps(tmp_path):
    path = write_px4(tmp_path / "g.ulg", gps_horizontal=True)
    series = read_flight(path, rate=50.0)
    assert set(series.position_rows) == {"gps"}
    e = log_errors(path, series)
    tau = e.t + e.t0 - T0_US * 1e-6
    t_gps = np.arange(41) * 0.1
    gps_h = np.interp(tau, t_gps, f32(std("gps_eph", t_gps)) ** 2)  # each axis' std
    gps_s = np.interp(tau, t_gps, f32(std("gps_s", t_gps)) ** 2)
    t_ekf, _ = _px4_times()
    for j in (0, 1):
        np.testing.assert_allclose(e.position[:, j, j], gps_h, rtol=1e-9)
        np.testing.assert_allclose(e.velocity[:, j, j], gps_s, rtol=1e-9)
    np.testing.assert_allclose(e.position[:, 2, 2],  # the vertical stays the EKF's
                               np.interp(tau, t_ekf, f32(std("epv", t_ekf)) ** 2), rtol=1e-9)
    assert "vehicle_gps_position eph" in e.source["position"]


@needs_logs
def test_px4_log_without_errors_is_refused_naming_what_was_looked_for(tmp_path):
    path = write_px4(tmp_path / "n.ulg", errors=False)
    with pytest.raises(InputFileError) as err:
        log_errors(path)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg
    assert "vehicle_local_position (eph, epv, evh, evv)" in msg and "estimator_states" in msg


# ------------------------------------------------------------------ ArduPilot DataFlash


def test_dataflash_xkv1_ned_variances_become_enu(tmp_path):
    path = write_dataflash(tmp_path / "x.bin")
    series = read_flight(path, rate=50.0)
    assert series.position_source.startswith("XKF1")
    e = log_errors(path, series)
    j = np.arange(0, len(e.t), 25)  # the series' samples at XKV1's times (2 Hz from 12 s)
    s = e.t[j] + e.t0 - 12.0
    np.testing.assert_allclose(s, 0.5 * np.arange(len(j)), atol=1e-9)
    var = [f32(std(n, s) ** 2) for n in ("pos_n", "pos_e", "pos_d")]
    np.testing.assert_allclose(e.position[j], enu_diag(*var), rtol=1e-9)
    var = [f32(std(n, s) ** 2) for n in ("vel_n", "vel_e", "vel_d")]
    np.testing.assert_allclose(e.velocity[j], enu_diag(*var), rtol=1e-9)
    assert e.source["position"].startswith("XKV1 (V07, V08, V09") and e.attitude is None


def test_dataflash_gps_series_reads_gpa_as_each_axis_std(tmp_path):
    path = write_dataflash(tmp_path / "g.bin", ekf=False)
    series = read_flight(path, rate=50.0)
    assert series.position_source.startswith("GPS")
    e = log_errors(path, series)
    j = np.arange(0, len(e.t), 10)  # GPA at 5 Hz
    s = e.t[j] + e.t0 - 12.0
    h = f32(std("gps_eph", s))
    np.testing.assert_allclose(e.position[j], diagonal(np.column_stack(
        [h * h, h * h, f32(2 * std("gps_eph", s)) ** 2])), rtol=1e-9)
    sp = f32(std("gps_s", s)) ** 2
    np.testing.assert_allclose(e.velocity[j], diagonal(np.column_stack([sp, sp, sp])),
                               rtol=1e-9)
    assert "GPA" in e.source["position"] and "not the EKF's" not in e.source["position"]


def test_dataflash_ekf_without_xkv_says_the_accuracy_is_the_receivers(tmp_path):
    path = write_dataflash(tmp_path / "r.bin", xkv=False)
    e = log_errors(path)
    assert "the receiver's, not the EKF's (the log has no XKV1)" in e.source["position"]


def test_dataflash_innovation_test_ratios_are_not_read(tmp_path):
    path = write_dataflash(tmp_path / "t.bin", xkv=False, gpa=False)  # XKF4 SV, SP, SH only
    with pytest.raises(InputFileError) as err:
        log_errors(path)
    msg = str(err.value)
    assert "\n" not in msg and "XKF4/NKF4/EKF4 hold innovation test ratios" in msg


# ------------------------------------------------------------------ MAVLink telemetry


def test_tlog_estimator_status_and_gps_raw_int_accuracies(tmp_path):
    path = write_tlog_errors(tmp_path / "e.tlog")
    e = log_errors(path, rate=10.0)
    s = e.t + e.t0 - 12.0  # the motion's times (time_boot_ms from 12 s)
    t_msg = np.arange(51) * 0.2
    h = np.interp(s, t_msg, f32(std("eph", t_msg)) ** 2) / 2
    np.testing.assert_allclose(e.position[:, 0, 0], h, **F32)
    np.testing.assert_allclose(e.position[:, 1, 1], h, **F32)
    np.testing.assert_allclose(e.position[:, 2, 2],
                               np.interp(s, t_msg, f32(std("epv", t_msg)) ** 2), **F32)
    sp = np.interp(s, t_msg, (np.round(std("gps_s", t_msg) * 1e3) * 1e-3) ** 2)
    np.testing.assert_allclose(np.diagonal(e.velocity, axis1=1, axis2=2), np.column_stack(
        [sp, sp, sp]), **F32)
    assert e.source["position"].startswith("ESTIMATOR_STATUS")


def test_tlog_gps_accuracies_where_no_estimator_status(tmp_path):
    path = write_tlog_errors(tmp_path / "g.tlog", estimator=False)
    e = log_errors(path, rate=10.0)
    k = np.flatnonzero(np.isclose(np.mod(e.t + e.t0 - 12.0 + 1e-9, 0.2), 0.0, atol=1e-6))
    s = e.t[k] + e.t0 - 12.0
    h = np.round(std("gps_eph", s) * 1e3) * 1e-3
    np.testing.assert_allclose(e.position[k], diagonal(np.column_stack(
        [h * h, h * h, (2 * h) ** 2])), **F32)
    assert e.source["position"].startswith("GPS_RAW_INT (h_acc, v_acc")


def test_tlog_without_accuracies_is_refused(tmp_path):
    path = write_tlog_errors(tmp_path / "n.tlog", estimator=False, gps_acc=False)
    with pytest.raises(InputFileError) as err:
        log_errors(path)
    msg = str(err.value)
    assert "\n" not in msg and "eph and epv are dilutions" in msg and "EKF_STATUS_REPORT" in msg


# ------------------------------------------------------------------ ROS 2 bags


def test_nav_odometry_covariances_in_w_and_b(tmp_path):
    pytest.importorskip("rosbags")
    from ros_bags import STAMP0

    bag = write_cov_bag(tmp_path / "b", "ros")
    e = log_errors(bag, rate=50.0)
    tau = e.t + e.t0 - STAMP0 * 1e-9
    pose = np.array([sym(x, POSE_BASE, POSE_SLOPE) for x in tau])
    twist = np.array([sym(x, TWIST_BASE, TWIST_SLOPE) for x in tau])
    np.testing.assert_allclose(e.position, pose[:, :3, :3], **BAG)
    np.testing.assert_allclose(e.attitude, pose[:, 3:, 3:], **BAG)
    R = known_motion(tau).R_wb
    np.testing.assert_allclose(e.velocity, R @ twist[:, :3, :3] @ R.transpose(0, 2, 1), **BAG)
    np.testing.assert_allclose(e.body_rate, twist[:, 3:, 3:], **BAG)
    assert e.attitude_frame == "world" and all(e.source[b].startswith("/odom") for b in e.blocks)
    assert e.at(3).blocks == ("attitude", "position", "velocity", "body_rate")


def test_px4_odometry_variances_body_attitude_and_body_velocity(tmp_path):
    pytest.importorskip("rosbags")
    if not (PX4_MSGS / "VehicleOdometry.msg").exists():
        pytest.skip("needs px4_msgs' .msg files (GIMBALPIN_ROS2_DATA)")
    from ros_bags import STAMP0

    bag = write_cov_bag(tmp_path / "p", "px4")
    t = np.arange(201) / 50.0
    us = (STAMP0 + np.round(t * 1e9).astype(np.int64)) // 1000  # the messages' timestamps
    e = log_errors(bag, (us * 1000).astype(float) * 1e-9, t0=0.0)  # at them, on their clock
    var = {g: [f32(std(f"{g}_{a}", t) ** 2) for a in "ned"] for g in ("pos", "vel", "rot")}
    np.testing.assert_allclose(e.position, enu_diag(*var["pos"]), **EXACT)
    np.testing.assert_allclose(e.attitude, diagonal(np.column_stack(var["rot"])), **EXACT)
    assert e.attitude_frame == "body"  # about FRD's axes: FLU's diagonal is the same
    R = known_motion(t).R_wb
    want = R @ diagonal(np.column_stack(var["vel"])) @ R.transpose(0, 2, 1)
    np.testing.assert_allclose(e.velocity, want, rtol=0.0, atol=1e-6)  # R of a float32 q


# ------------------------------------------------------------------ at(), refusals


@needs_logs
def test_at_refuses_or_omits_a_block_the_log_does_not_give_there(tmp_path):
    path = write_px4(tmp_path / "e.ulg")
    e = log_errors(path, np.array([0.0, 10.0]), t0=T0_US * 1e-6)  # 10 s: past the log's end
    assert e.at(0).blocks == ("attitude", "position", "velocity")
    with pytest.raises(InputFileError) as err:
        e.at(1)
    assert "no attitude error at t = 10.000000 s" in str(err.value)
    assert e.at(1, missing="omit").blocks == ()
    with pytest.raises(InvalidInputError):
        e.at(2)


def test_a_bad_covariance_is_named_with_its_source_and_time():
    bad = np.array([[[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]])  # not positive
    e = LogErrors(np.array([0.5]), 100.0, "log.bin", position=bad,
                  source={"position": "XKV1 (V07, V08, V09)"})
    with pytest.raises(InputFileError) as err:
        e.at(0)
    msg = str(err.value)
    assert msg.startswith("log.bin: XKV1 (V07, V08, V09) at t = 0.500000 s (100.500000 s")
    assert "positive semi-definite" in msg


@needs_logs
def test_t0_only_with_times_and_times_checked(tmp_path):
    path = write_px4(tmp_path / "e.ulg")
    with pytest.raises(InvalidInputError, match="t0"):
        log_errors(path, t0=1.0)
    with pytest.raises(InvalidInputError, match="finite times"):
        log_errors(path, np.array([0.0, np.nan]), t0=2.0)


def test_a_states_csv_is_refused(tmp_path):
    path = tmp_path / "s.csv"
    path.write_text("t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n")
    with pytest.raises(InputFileError, match="a states CSV states no errors"):
        log_errors(path)


# ------------------------------------------------------------------ the shared real logs


def _ulog(name, topics):
    from gimbalpin.flight.ulog_guard import read_ulog

    u = read_ulog(DATA / name, topics)
    return {d.name: {k: np.asarray(v, dtype=float) for k, v in d.data.items()}
            for d in u.data_list if d.multi_id == 0}


@needs_logs
@pytest.mark.parametrize("name, states", [
    ("sample_logging_tagged_and_default_params.ulg", "estimator_states"),  # v1.13
    ("sample_log_small.ulg", "estimator_status")])  # v1.11: the covariances in the status
def test_shared_px4_eph_is_the_root_of_the_ekf_horizontal_trace(name, states):
    d = _ulog(name, ["vehicle_local_position", states])
    lp, es = d["vehicle_local_position"], d[states]
    both, i, j = np.intersect1d(lp["timestamp"], es["timestamp"], return_indices=True)
    assert len(both) > 20
    P = {k: es[f"covariances[{k}]"][j] for k in (4, 5, 6, 7, 8, 9)}
    np.testing.assert_allclose(lp["eph"][i] ** 2, P[7] + P[8], rtol=2e-6)  # the 24 states'
    np.testing.assert_allclose(lp["epv"][i] ** 2, P[9], rtol=2e-6)
    np.testing.assert_allclose(lp["evh"][i] ** 2, P[4] + P[5], rtol=2e-6)
    np.testing.assert_allclose(lp["evv"][i] ** 2, P[6], rtol=2e-6)
    e = log_errors(DATA / name, lp["timestamp"] * 1e-6, t0=0.0)  # the EKF's rows throughout
    np.testing.assert_allclose(e.position[:, 0, 0] + e.position[:, 1, 1], lp["eph"] ** 2,
                               **EXACT)
    assert e.attitude is None  # the quaternion layout (24 states, 24 covariances)


@needs_logs
def test_shared_px4_series_takes_gps_eph_where_it_took_gps():
    path = DATA / "sample_log_small.ulg"
    series = read_flight(path, allow_invalid=True)
    assert set(series.position_rows) == {"gps"}  # its EKF marks xy invalid throughout
    e = log_errors(path, series)
    g = _ulog("sample_log_small.ulg", ["vehicle_gps_position"])["vehicle_gps_position"]
    want = np.interp(e.t + e.t0, g["timestamp"] * 1e-6, g["eph"] ** 2)
    ok = np.isfinite(e.position[:, 0, 0])
    assert ok.mean() > 0.9
    np.testing.assert_allclose(e.position[ok, 0, 0], want[ok], rtol=1e-12)
    np.testing.assert_allclose(e.position[ok, 1, 1], want[ok], rtol=1e-12)


@needs_log171
def test_shared_log171_has_the_receivers_accuracies_and_test_ratios_only():
    from gimbalpin.flight.dataflash_messages import read_messages

    u = read_messages(LOG171, ("UBX3", "XKV1", "GPA"))
    assert set(u) == {"UBX3"}  # no EKF variances, no GPA; EKF4 holds test ratios
    t = u["UBX3"]["TimeMS"] * 1e-3
    keep = np.concatenate([[True], np.diff(t) > 0])
    e = log_errors(LOG171, t[keep], t0=0.0)
    h, v = u["UBX3"]["hAcc"][keep], u["UBX3"]["vAcc"][keep]
    np.testing.assert_allclose(e.position, diagonal(np.column_stack([h * h, h * h, v * v])),
                               **EXACT)
    assert "UBX3" in e.source["position"] and "2 sample(s) repeating" in e.source["position"]


@needs_vtol_tlog
def test_shared_vtol_tlog_states_no_error_gimbalpin_reads():
    with pytest.raises(InputFileError) as err:
        log_errors(VTOL_TLOG)
    msg = str(err.value)  # GPS_RAW_INT without h_acc (MAVLink 1), EKF_STATUS_REPORT's ratios
    assert "\n" not in msg and "states no errors gimbalpin reads" in msg


@needs_ros2_bags
@pytest.mark.parametrize("bag", [BAG_MCAP, BAG_SQLITE])
def test_shared_bags_px4_odometry_variances_and_eph(bag):
    from gimbalpin.flight.ros_storage import open_bag, read_messages
    from gimbalpin.flight.ros_topics import typestore_for

    topics = ["/fmu/out/vehicle_odometry", "/fmu/out/vehicle_local_position"]
    reader = open_bag(bag, str(bag))
    try:
        store = typestore_for(list(reader.connections), topics, PX4_MSGS, str(bag))
        msgs = read_messages(reader, topics, store, str(bag))
    finally:
        reader.close()
    od = {m.timestamp_sample: m for _, m in msgs[topics[0]]}
    lp = {m.timestamp_sample: m for _, m in msgs[topics[1]]}
    both = sorted(set(od) & set(lp))
    assert len(both) > 600
    pv = np.array([od[k].position_variance for k in both], dtype=float)
    vv = np.array([od[k].velocity_variance for k in both], dtype=float)
    eph = np.array([[lp[k].eph, lp[k].epv, lp[k].evh, lp[k].evv] for k in both])
    np.testing.assert_allclose(eph[:, 0] ** 2, pv[:, 0] + pv[:, 1], rtol=1e-6)  # PX4 v1.16
    np.testing.assert_allclose(eph[:, 1] ** 2, pv[:, 2], rtol=1e-6)
    np.testing.assert_allclose(eph[:, 2] ** 2, vv[:, 0] + vv[:, 1], rtol=1e-6)
    ns = np.array([m.timestamp for _, m in msgs[topics[0]]], dtype=np.int64) * 1000
    e = log_errors(bag, ns[5:-5].astype(float) * 1e-9, t0=0.0, msg_dir=PX4_MSGS)
    assert e.attitude_frame == "body" and e.blocks == ("attitude", "position", "velocity")
    rows = [m for _, m in msgs[topics[0]]][5:-5]
    p = np.array([m.position_variance for m in rows], dtype=float)
    np.testing.assert_allclose(e.position, enu_diag(p[:, 0], p[:, 1], p[:, 2]), **EXACT)
    r = np.array([m.orientation_variance for m in rows], dtype=float)
    np.testing.assert_allclose(e.attitude, diagonal(r), **EXACT)
    assert e.source["attitude"].startswith("/fmu/out/vehicle_odometry")


def test_zero_and_unknown_covariances_are_not_given_and_the_fix_fills_in(tmp_path):
    pytest.importorskip("rosbags")
    from ros_bags import STAMP0

    bag = write_cov_bag(tmp_path / "b", "ros", zero_odometry=True)
    e = log_errors(bag, np.arange(5) * 0.02, t0=STAMP0 * 1e-9)
    assert e.blocks == ("position", "body_rate")  # /odom's zeros and /imu's -1: none given
    np.testing.assert_allclose(e.position, np.repeat(FIX_COV[None], 5, 0), **BAG)
    np.testing.assert_allclose(e.body_rate, np.repeat(0.01 * np.eye(3)[None], 5, 0), **BAG)
    assert e.source["position"].startswith("/fix (sensor_msgs/NavSatFix position_covariance")
