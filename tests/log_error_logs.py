"""Flight logs that state known errors, for tests/flight/test_log_errors.py.

Each writes tests/known_motion.py's motion (so that the flight readers read a series) and, beside
it, each format's error fields with values chosen here: standard deviations linear in time
(:func:`std`), so a test reads back exactly what was written at the written times, and, between
them, the variances' linear interpolation. PX4's ULog is written with pyulog in the shared
log's formats (tests/geotag_logs.py's way); DataFlash with tests/dataflash_logs.py's writer;
telemetry logs with tests/tlog_logs.py's, the error messages appended; bags with rosbags.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from dataflash_logs import LogWriter
from known_motion import known_motion
from px4_data import LOGS

T0_US = 2_000_000
#: PX4's EKF reference of the written ULogs (lat, lon [deg], alt [m] AMSL).
ORIGIN = (47.3977419, 8.5455937, 488.0)
#: The written stds: name -> (value at t = 0, slope [1/s]); std(t) = a + b t.
STD = {"eph": (0.5, 0.1), "epv": (0.3, 0.05), "evh": (0.2, 0.02), "evv": (0.1, 0.01),
       "gps_eph": (1.5, 0.2), "gps_s": (0.4, 0.03), "rot_n": (0.01, 0.001), "rot_e": (0.02, 0.0),
       "rot_d": (0.05, 0.01), "pos_n": (0.7, 0.05), "pos_e": (0.9, 0.0), "pos_d": (1.1, 0.1),
       "vel_n": (0.15, 0.01), "vel_e": (0.25, 0.0), "vel_d": (0.35, 0.02)}


def std(name: str, t: np.ndarray) -> np.ndarray:
    """The written standard deviation ``name`` at times ``t`` [s from the motion's start]."""
    a, b = STD[name]
    return a + b * np.asarray(t, dtype=float)


def f32(x) -> np.ndarray:
    """As a log's float32 field stores it."""
    return np.asarray(x, dtype=np.float32).astype(float)


_PX4_TOPICS = ("vehicle_attitude", "vehicle_angular_velocity", "vehicle_local_position",
               "estimator_states", "estimator_selector_status", "vehicle_gps_position")


def write_px4(path: Path, seconds: float = 4.0, *, layout: str = "error", gps_horizontal=False,
              switch_at: float | None = None, errors: bool = True) -> Path:
    """The known motion as a ULog (50 Hz; GPS 10 Hz) with known eph, epv, evh, evv, GPS eph and
    s_variance_m_s, and estimator_states instances 0 and 1.

    ``layout``: "error" (24 states, 23 covariances: the rotation error's variances about N, E,
    D first, written as rot_n, rot_e, rot_d; instance 1 twice those stds) or "quat" (the
    template's 24/24). ``gps_horizontal``: the EKF's xy marked invalid (the replay takes GPS's).
    ``switch_at``: estimator_selector_status names instance 1 primary from then [s] (else 0
    throughout). ``errors``: False: no error field at all (the local position's format without
    eph, epv, evh, evv; no estimator_states, no GPS).
    """
    pyulog = pytest.importorskip("pyulog")
    from gimbalpin.earth.geodetic import geodetic_from_enu

    if not LOGS:
        pytest.skip("needs a PX4 log as a format template")
    topics = _PX4_TOPICS if errors else _PX4_TOPICS[:3]
    u = pyulog.ULog(str(LOGS[-1]), list(topics))
    u._data_list = [d for d in u.data_list if d.multi_id == 0 or (
        d.name == "estimator_states" and d.multi_id == 1)]
    if layout == "error" and errors:
        fmt = u._message_formats["estimator_states"]
        fmt.fields = [("float", 23, "covariances") if f[2] == "covariances" else
                      ("uint8_t", 3, "_padding0") if f[2] == "_padding0" else f
                      for f in fmt.fields]
    if not errors:
        fmt = u._message_formats["vehicle_local_position"]
        fmt.fields = [f for f in fmt.fields if f[2] not in ("eph", "epv", "evh", "evv")]
    for d in u.data_list:
        rate = 10 if d.name in ("vehicle_gps_position", "estimator_selector_status") else 50
        n = int(round(seconds * rate)) + 1
        t_us = (T0_US + np.arange(n) * (1_000_000 // rate)).astype(np.uint64)
        t = (t_us - T0_US) * 1e-6
        m = known_motion(t)
        if d.name == "estimator_states" and layout == "error":
            d.field_data = [x for x in d.field_data if x.field_name != "covariances[23]"]
            d.data.pop("covariances[23]", None)
        if not errors and d.name == "vehicle_local_position":
            d.field_data = [x for x in d.field_data if x.field_name not in ("eph", "epv", "evh",
                                                                             "evv")]
            for k in ("eph", "epv", "evh", "evv"):
                d.data.pop(k, None)
        for k in list(d.data):
            d.data[k] = np.zeros(n, dtype=d.data[k].dtype)
        d.data["timestamp"] = t_us
        one, xy = np.ones(n), 0.0 if gps_horizontal else 1.0
        if d.name == "vehicle_attitude":
            q = _wxyz(m.R_ned_frd)
            v = {f"q[{i}]": q[:, i] for i in range(4)}
        elif d.name == "vehicle_angular_velocity":
            v = {f"xyz[{i}]": m.omega_frd[:, i] for i in range(3)}
        elif d.name == "vehicle_local_position":
            v = {"x": m.p_ned[:, 0], "y": m.p_ned[:, 1], "z": m.p_ned[:, 2], "vx": m.v_ned[:, 0],
                 "vy": m.v_ned[:, 1], "vz": m.v_ned[:, 2], "xy_valid": xy * one,
                 "v_xy_valid": xy * one, "z_valid": one, "v_z_valid": one, "xy_global": one,
                 "z_global": one, "ref_lat": ORIGIN[0] * one, "ref_lon": ORIGIN[1] * one,
                 "ref_alt": ORIGIN[2] * one}
            if errors:
                v.update({k: std(k, t) for k in ("eph", "epv", "evh", "evv")})
        elif d.name == "vehicle_gps_position":
            geo = geodetic_from_enu(m.p_b_w, ORIGIN)
            v = {"lat": np.round(geo[:, 0] * 1e7), "lon": np.round(geo[:, 1] * 1e7),
                 "alt": np.round(geo[:, 2] * 1e3), "vel_n_m_s": m.v_ned[:, 0],
                 "vel_e_m_s": m.v_ned[:, 1], "vel_d_m_s": m.v_ned[:, 2], "fix_type": 3 * one,
                 "vel_ned_valid": one, "eph": std("gps_eph", t), "epv": 9.0 * one,
                 "s_variance_m_s": std("gps_s", t)}
        elif d.name == "estimator_states":
            scale = 1.0 if d.multi_id == 0 else 2.0
            v = {"n_states": 24 * one}
            if layout == "error":
                v.update({f"covariances[{j}]": (scale * std(name, t)) ** 2
                          for j, name in enumerate(("rot_n", "rot_e", "rot_d"))})
        else:  # estimator_selector_status
            v = {"primary_instance": (t >= switch_at).astype(float) if switch_at else 0 * one}
        for k, x in v.items():
            d.data[k] = np.asarray(x, dtype=d.data[k].dtype)
    u.write_ulog(str(path))
    return path


def _wxyz(R: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    q = np.array([pin.Quaternion(np.asarray(r)).coeffs() for r in R])  # x, y, z, w
    return q[:, [3, 0, 1, 2]]


def write_dataflash(path: Path, seconds: float = 6.0, *, xkv: bool = True, gpa: bool = True,
                    ekf: bool = True) -> Path:
    """The known motion as a DataFlash log: ATT, XKF1 (core 0) + ORGN at 10 Hz, GPS at 5 Hz,
    XKV1 at 2 Hz (V04..V09 the variances of vel_n, vel_e, vel_d, pos_n, pos_e, pos_d; the
    others 7.0), GPA at 5 Hz (HAcc gps_eph, VAcc 2 gps_eph, SAcc gps_s), XKF4 (test ratios
    SV, SP, SH of 0.5) at 10 Hz. TimeUS from 12 s. ``ekf`` False: no XKF1 (GPS positions)."""
    w = LogWriter()
    w.fmt("ATT", "Qfff", "TimeUS,Roll,Pitch,Yaw")
    w.fmt("XKF1", "QBffffff", "TimeUS,C,VN,VE,VD,PN,PE,PD")
    w.fmt("ORGN", "QBLLf", "TimeUS,Type,Lat,Lng,Alt")
    w.fmt("GPS", "QBBLLffff", "TimeUS,I,Status,Lat,Lng,Alt,Spd,GCrs,VZ")
    w.fmt("XKV1", "QB" + "f" * 12, "TimeUS,C," + ",".join(f"V{j:02d}" for j in range(12)))
    w.fmt("GPA", "QBffff", "TimeUS,I,VDop,HAcc,VAcc,SAcc")
    w.fmt("XKF4", "QBfff", "TimeUS,C,SV,SP,SH")
    t0 = 12.0
    rows = sorted((round(t0 + t, 9), name) for rate, name in (
        (10, "ATT"), (5, "GPS"), (2, "XKV1"), (5, "GPA"))
        for t in np.arange(0.0, seconds + 1e-9, 1.0 / rate))
    w.msg("ORGN", int(t0 * 1e6), 0, int(round(ORIGIN[0] * 1e7)), int(round(ORIGIN[1] * 1e7)),
          ORIGIN[2])
    for t_abs, name in rows:
        s = t_abs - t0
        m = known_motion(np.array([s]))
        us = int(round(t_abs * 1e6))
        if name == "ATT":
            w.msg("ATT", us, *np.degrees(m.rpy_ned()[0]))
            if ekf:
                w.msg("XKF1", us, 0, *m.v_ned[0], *m.p_ned[0])
            w.msg("XKF4", us, 0, 0.5, 0.5, 0.5)
        elif name == "GPS":
            lat = ORIGIN[0] + 1e-5 * s
            w.msg("GPS", us, 0, 3, int(round(lat * 1e7)), int(round(ORIGIN[1] * 1e7)), 600.0,
                  1.0, 0.0, 0.0)
        elif name == "XKV1" and xkv:
            var = [std(n, s) ** 2 for n in ("vel_n", "vel_e", "vel_d", "pos_n", "pos_e", "pos_d")]
            w.msg("XKV1", us, 0, *([7.0] * 4), *var, *([7.0] * 2))
        elif name == "GPA" and gpa:
            h = std("gps_eph", s)
            w.msg("GPA", us, 0, 1.1, h, 2 * h, std("gps_s", s))
    path.write_bytes(w.bytes())
    return path


def write_tlog_errors(path: Path, seconds: float = 10.0, *, estimator: bool = True,
                      gps_acc: bool = True) -> Path:
    """tests/tlog_logs.py's known motion at 10 Hz, with ESTIMATOR_STATUS (pos_horiz_accuracy
    eph, pos_vert_accuracy epv) and GPS_RAW_INT (h_acc gps_eph, v_acc 2 gps_eph [mm], vel_acc
    gps_s [mm/s], rounded to whole mm as the fields store them; eph and epv HDOP x 100 = 121,
    200) at 5 Hz, received at the motion's times (UNIX0 + t)."""
    from pymavlink.dialects.v20 import ardupilotmega

    from tlog_logs import UNIX0, write_tlog

    write_tlog(path, seconds)
    mav = ardupilotmega.MAVLink(None, srcSystem=1, srcComponent=1)
    out = bytearray(path.read_bytes())
    for t in np.arange(0.0, seconds + 1e-9, 0.2):
        packs = []
        if estimator:
            packs.append(mav.estimator_status_encode(
                0, 0, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, float(std("eph", t)),
                float(std("epv", t))).pack(mav))
        h = int(round(std("gps_eph", t) * 1e3)) if gps_acc else 0
        s = int(round(std("gps_s", t) * 1e3)) if gps_acc else 0
        packs.append(mav.gps_raw_int_encode(0, 3, 0, 0, 0, 121, 200, 0, 0, 10, 0, h, 2 * h,
                                            s, 0).pack(mav))
        for pk in packs:
            out += struct.pack(">Q", int(round((UNIX0 + t) * 1e6))) + pk
    path.write_bytes(bytes(out))
    return path


def sym(t: float, base: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """A covariance linear in time: base + t slope (both symmetric; positive at the t used)."""
    return base + t * slope


#: The bags' covariances: 6x6 of (x, y, z, rx, ry, rz), each 3x3 block correlated and positive
#: for t in [0, 10] s, the blocks correlated with each other too (the reader ignores that).
def _blocks(a: np.ndarray, b: np.ndarray, c: float) -> np.ndarray:
    out = np.zeros((6, 6))
    out[:3, :3], out[3:, 3:] = a, b
    out[0, 5] = out[5, 0] = c
    return out


POSE_BASE = _blocks(np.array([[0.5, 0.05, 0.0], [0.05, 0.6, 0.05], [0.0, 0.05, 0.9]]),
                    np.array([[1e-4, 2e-5, 0.0], [2e-5, 2e-4, 2e-5], [0.0, 2e-5, 9e-4]]), 1e-3)
POSE_SLOPE = np.diag([0.01, 0.02, 0.0, 1e-5, 0.0, 1e-5])
TWIST_BASE = _blocks(np.array([[0.04, 0.0, 0.01], [0.0, 0.05, 0.0], [0.01, 0.0, 0.09]]),
                     np.array([[1e-3, 0.0, 1e-4], [0.0, 2e-3, 0.0], [1e-4, 0.0, 3e-3]]), 1e-4)
TWIST_SLOPE = np.diag([0.001, 0.0, 0.002, 1e-4, 0.0, 0.0])
FIX_COV = np.array([[4.0, 0.5, 0.0], [0.5, 5.0, 0.0], [0.0, 0.0, 9.0]])


def write_cov_bag(path: Path, kind: str, duration: float = 4.0, *,
                  zero_odometry: bool = False) -> Path:
    """A bag of the known motion whose messages carry covariances (tests/ros_bags.py's stamps).

    ``kind`` "ros": /odom nav_msgs/Odometry (pose.covariance sym(t, POSE_BASE, POSE_SLOPE),
    twist.covariance sym(t, TWIST_BASE, TWIST_SLOPE)), /fix NavSatFix (FIX_COV, type 2) and
    /imu Imu (orientation_covariance -1: unknown; angular_velocity_covariance 0.01 I). "px4":
    /fmu/out/vehicle_odometry (NED pose, velocity_frame 3: body FRD; position_variance pos_n,
    pos_e, pos_d^2, velocity_variance vel_*^2 in FRD, orientation_variance rot_*^2 about FRD).
    ``zero_odometry``: /odom's covariances all zero (what a driver that fills none writes).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    from ros_bags import LATENCY, RATE, STAMP0, _Msgs, quat_wxyz, store

    t = np.arange(int(round(duration * RATE)) + 1) / RATE
    ns = STAMP0 + np.round(t * 1e9).astype(np.int64)
    ts = store(px4=kind == "px4")
    b, T = _Msgs(ts), ts.types
    m = known_motion(t)
    q = quat_wxyz(m.R_wb)
    topics = []
    if kind == "ros":
        v_body = np.einsum("nji,nj->ni", m.R_wb, m.v_b_w)
        topics.append(("/odom", "nav_msgs/msg/Odometry", [T["nav_msgs/msg/Odometry"](
            header=b.header(int(ns[k]), "odom"), child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=b.pose(m.p_b_w[k], q[k]),
                covariance=sym(t[k], POSE_BASE, POSE_SLOPE).ravel() * (not zero_odometry)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](linear=b.vec(v_body[k]),
                                                   angular=b.vec(m.omega_b_b[k])),
                covariance=sym(t[k], TWIST_BASE, TWIST_SLOPE).ravel() * (not zero_odometry)))
            for k in range(len(t))]))
        fix, status = T["sensor_msgs/msg/NavSatFix"], T["sensor_msgs/msg/NavSatStatus"]
        topics.append(("/fix", "sensor_msgs/msg/NavSatFix", [fix(
            header=b.header(int(ns[k]), "gps"), status=status(status=0, service=1),
            latitude=47.0, longitude=8.0, altitude=500.0, position_covariance=FIX_COV.ravel(),
            position_covariance_type=2) for k in range(len(t))]))
        unknown = np.zeros(9)
        unknown[0] = -1.0
        topics.append(("/imu", "sensor_msgs/msg/Imu", [T["sensor_msgs/msg/Imu"](
            header=b.header(int(ns[k]), "base_link"), orientation=b.quat(q[k]),
            orientation_covariance=unknown, angular_velocity=b.vec(m.omega_b_b[k]),
            angular_velocity_covariance=(0.01 * np.eye(3)).ravel(),
            linear_acceleration=b.vec([0, 0, 9.81]), linear_acceleration_covariance=np.zeros(9))
            for k in range(len(t))]))
    else:
        q_ned = quat_wxyz(m.R_ned_frd)
        v_frd = np.einsum("nji,nj->ni", m.R_ned_frd, m.v_ned)
        var = {g: np.column_stack([std(f"{g}_{a}", t) ** 2 for a in "ned"])
               for g in ("pos", "vel", "rot")}
        odo = T["px4_msgs/msg/VehicleOdometry"]
        us = ns // 1000
        topics.append(("/fmu/out/vehicle_odometry", "px4_msgs/msg/VehicleOdometry", [odo(
            timestamp=int(us[k]), timestamp_sample=int(us[k]), pose_frame=1,
            position=f32(m.p_ned[k]).astype(np.float32), q=q_ned[k].astype(np.float32),
            velocity_frame=3, velocity=v_frd[k].astype(np.float32),
            angular_velocity=m.omega_frd[k].astype(np.float32),
            position_variance=var["pos"][k].astype(np.float32),
            orientation_variance=var["rot"][k].astype(np.float32),
            velocity_variance=var["vel"][k].astype(np.float32), reset_counter=0, quality=0)
            for k in range(len(t))]))
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    with w:
        conns = [w.add_connection(topic, typ, typestore=ts) for topic, typ, _ in topics]
        for k in range(len(t)):
            for conn, (_, typ, msgs) in zip(conns, topics, strict=True):
                w.write(conn, int(ns[k]) + LATENCY, ts.serialize_cdr(msgs[k], typ))
    return path
