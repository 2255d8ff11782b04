"""Replaying real flights: PX4 ULog logs (read with pyulog, optional) and time series CSV files.

From a log: ``vehicle_attitude`` (q, w-first, body FRD to world NED), ``vehicle_angular_velocity``
(xyz, body FRD [rad/s]; where absent, the attitude's own rates by finite differences of the
resampled attitude) and ``vehicle_local_position`` (x, y, z, vx, vy, vz in NED [m, m/s]).

Resampling onto one time base (documented choice): uniform at ``rate`` Hz over the span that
all three topics cover; positions, velocities and angular velocities are interpolated linearly
between their two neighbouring samples; attitudes by spherical linear interpolation (slerp)
between theirs (:func:`gimbalpin.rotations.slerp_xyzw`).

Frames: PX4's world NED and body FRD become gimbalpin's z-up frames exactly (README "Frames and
conventions"): ``p_w = R_ENU_NED p_ned``, ``v_b = R_FLU_FRD v_frd``, and the attitude
``R_wb = R_ENU_NED R_ned_frd R_FLU_FRD`` (both matrices are their own inverses).

The log's samples are checked first (:mod:`gimbalpin.flight.log_checks`): times that do not
increase, a NaN sample, a zero quaternion are refused naming the topic and the sample's time;
quaternions off unit norm beyond round-off are normalised and said once per log.

The log is not trusted blindly: PX4 marks local position estimates it does not trust
(``vehicle_local_position``: ``xy_valid`` for x, y; ``z_valid`` for z; ``v_xy_valid`` for vx, vy;
``v_z_valid`` for vz; :data:`VALIDITY_FLAGS`). Where the horizontal is marked and the log's GPS
(``vehicle_gps_position`` or ``sensor_gps``) has a 3-D fix, the horizontal position and velocity
come from GPS, about the EKF's reference or the first fix (:mod:`gimbalpin.flight.px4_gps`; the
results CSV's ``position_source`` column says "ekf" or "gps" per row, ``FlightSeries.
position_source`` the whole story, ``FlightSeries.geodetic`` the GPS's latitude, longitude and
altitude AMSL). A replay that would use a sample marked and not so covered is refused, naming
the flags and how many samples they mark, unless ``allow_invalid`` is given; the series then
carries the mask (``FlightSeries.invalid``) and the results CSV marks those samples (column
``log_invalid``). At most :data:`MAX_REPLAY_SAMPLES` samples are made (a rate is refused before
anything is allocated).

The states CSV, the series and the results CSV: :mod:`gimbalpin.flight.series` (its names are
also importable from here).
"""

from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..checks.costs import MAX_REPLAY_SAMPLES  # stated in gimbalpin.checks.costs; importable here
from ..checks.values import as_scalar
from ..conventions import HEAD3_ROLES, R_ENU_NED, R_FLU_FRD
from ..errors import (
    GimbalpinError,
    InputFileError,
    InvalidInputError,
)
from ..io.reading import shown_path
from ..rotations import matrices_from_quaternions, quaternions_xyzw, slerp_xyzw, wxyz, xyzw
from ..state import StateBatch
from .log_checks import checked_times, finite_samples, unit_quaternions, used_samples
from .px4_gps import GPS_TOPICS, VALIDITY_FLAGS, local_track, read_gps
from .series import (
    HEAD_RESULT_COLUMNS,
    RESULT_COLUMNS,
    STATE_COLUMNS,
    FlightSeries,
    name_the_row,
    read_states_csv,
    write_results_csv,
)
from .ulog_guard import read_ulog

if TYPE_CHECKING:
    from ..motion.engine import Rig
    from ..motion.optics import Intrinsics

__all__ = [
    "MAX_REPLAY_SAMPLES",
    "HEAD_RESULT_COLUMNS",
    "RESULT_COLUMNS",
    "STATE_COLUMNS",
    "VALIDITY_FLAGS",
    "FlightSeries",
    "frd_ned_to_zup",
    "gimbal_from_log",
    "evaluate_series",
    "rates_from_attitude",
    "read_px4_log",
    "read_states_csv",
    "slerp_series",
    "time_base",
    "write_results_csv",
    "zup_to_frd_ned",
]

_TOPICS = ("vehicle_attitude", "vehicle_local_position")


def frd_ned_to_zup(q_wxyz_ned_frd: np.ndarray, p_ned: np.ndarray, v_ned: np.ndarray,
                   omega_frd: np.ndarray) -> tuple[np.ndarray, ...]:
    """PX4 (NED world, FRD body) to gimbalpin (z-up W, FLU B), for N samples.

    Args:
        q_wxyz_ned_frd: (N, 4) attitude quaternions, w first, body FRD to world NED.
        p_ned: (N, 3) positions in NED [m].
        v_ned: (N, 3) velocities in NED [m/s].
        omega_frd: (N, 3) body angular velocity in FRD [rad/s].

    Returns:
        (R_wb (N, 3, 3), p_b_w (N, 3), v_b_w (N, 3), omega_b_b (N, 3)).
    """
    q = np.asarray(q_wxyz_ned_frd, dtype=float)
    R_ned = matrices_from_quaternions(xyzw(q))
    R_wb = R_ENU_NED @ R_ned @ R_FLU_FRD
    return (R_wb, np.asarray(p_ned) @ R_ENU_NED.T, np.asarray(v_ned) @ R_ENU_NED.T,
            np.asarray(omega_frd) @ R_FLU_FRD.T)


def zup_to_frd_ned(R_wb: np.ndarray, p_b_w: np.ndarray, v_b_w: np.ndarray,
                   omega_b_b: np.ndarray) -> tuple[np.ndarray, ...]:
    """The inverse of :func:`frd_ned_to_zup`: (q_wxyz (N, 4), p_ned, v_ned, omega_frd)."""
    R_ned = R_ENU_NED @ np.asarray(R_wb) @ R_FLU_FRD
    q = wxyz(quaternions_xyzw(R_ned))
    return (q, np.asarray(p_b_w) @ R_ENU_NED.T, np.asarray(v_b_w) @ R_ENU_NED.T,
            np.asarray(omega_b_b) @ R_FLU_FRD.T)


def slerp_series(t_src: np.ndarray, q_src: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N, 4) slerp of w-first quaternions ``q_src`` (M, 4) at times ``t`` (N,) [s].

    ``t_src`` (M,) increasing [s], M >= 2; each time uses its two neighbouring samples (the
    last two past the end, clipped). Every log reader resamples attitudes with this one.
    """
    q_src = xyzw(q_src)
    t_src = np.asarray(t_src, dtype=float)
    idx = np.clip(np.searchsorted(t_src, t, side="right") - 1, 0, len(t_src) - 2)
    u = (np.asarray(t, dtype=float) - t_src[idx]) / (t_src[idx + 1] - t_src[idx])
    return wxyz(slerp_xyzw(q_src[idx], q_src[idx + 1], u))


def _topic(ulog: Any, name: str, path: str) -> dict[str, np.ndarray]:
    for d in ulog.data_list:
        if d.name == name and d.multi_id == 0:
            return {k: np.asarray(v, dtype=float) for k, v in d.data.items()}  # logs: float32
    have = sorted({d.name for d in ulog.data_list})
    raise InputFileError(path, f"the log has no topic {name!r}; it has: {', '.join(have)}")


def read_px4_log(path: str | os.PathLike[str], rate: float = 50.0,
                 gimbal: tuple[float, float] = (0.0, 0.0), *, gimbal_from_log: bool = False,
                 allow_invalid: bool = False) -> FlightSeries:
    """Read a PX4 ULog and resample it (module docstring) into gimbalpin's states.

    Args:
        path: the .ulg file.
        rate: samples per second of the common time base [Hz]; at most
            :data:`MAX_REPLAY_SAMPLES` samples over the log's span.
        gimbal: fixed gimbal (yaw, pitch) [rad] (rates zero).
        gimbal_from_log: the gimbal from ``gimbal_device_attitude_status`` instead
            (:func:`gimbal_from_log`).
        allow_invalid: replay samples the log's validity flags mark (:data:`VALIDITY_FLAGS`)
            and GPS does not cover (:mod:`gimbalpin.flight.px4_gps`); they are marked in
            ``FlightSeries.invalid``. Otherwise such samples are an error (and, where GPS is
            used, the replay covers only the span where a horizontal position exists).

    Raises:
        InvalidInputError: ``rate`` is not a finite positive number, or gives more samples
            than the limit (the message gives the largest rate for this log).
        InputFileError: missing or unreadable file, not a ULog, a needed topic absent (the
            message lists the topics the log has), no time span common to them, or samples
            the log marks invalid and GPS does not cover (the flags named, with how many
            samples each marks).

    Returns:
        The :class:`~gimbalpin.flight.series.FlightSeries`: W east-north-up (NED converted),
        about the EKF's origin (``origin``: its reference, or the first GPS fix where GPS gives
        the horizontal), B FLU; ``position_source`` and ``position_rows`` say where each
        sample's horizontal came from; ``geodetic`` the GPS's (datum AMSL) where logged.
    """
    rate = as_scalar(rate, "rate")
    if not rate > 0:
        raise InvalidInputError("rate", "a positive rate [Hz]", repr(rate))
    shown = shown_path(path)
    # pre-scanned: cannot loop
    ulog = read_ulog(path, [*_TOPICS, "vehicle_angular_velocity", *GPS_TOPICS])
    att = _topic(ulog, "vehicle_attitude", shown)
    pos = _topic(ulog, "vehicle_local_position", shown)
    try:
        gyro: dict[str, np.ndarray] | None = _topic(ulog, "vehicle_angular_velocity", shown)
    except InputFileError:
        gyro = None
    t_att = checked_times(att["timestamp"], "vehicle_attitude", shown)  # increasing
    t_pos = checked_times(pos["timestamp"], "vehicle_local_position", shown)
    spans = [(t_att[0], t_att[-1]), (t_pos[0], t_pos[-1])]
    if gyro is not None:
        t_gyr = checked_times(gyro["timestamp"], "vehicle_angular_velocity", shown)
        spans.append((t_gyr[0], t_gyr[-1]))
    t = time_base(spans, rate, shown, "topics")
    track = local_track(pos, t_pos, t, read_gps(ulog, shown), shown, allow_invalid)
    t, p_ned, v_ned = track.t, track.p_ned, track.v_ned
    if gyro is not None:
        finite_samples(gyro, [f"xyz[{i}]" for i in range(3)], t_gyr, used_samples(t_gyr, t),
                       "vehicle_angular_velocity", shown)
    q_log = unit_quaternions(np.column_stack([att[f"q[{i}]"] for i in range(4)]), t_att,
                             used_samples(t_att, t), "vehicle_attitude", shown)
    q = slerp_series(t_att, q_log, t)
    if gyro is not None:
        w_frd = np.column_stack([np.interp(t, t_gyr, gyro[f"xyz[{i}]"]) for i in range(3)])
    else:
        w_frd = rates_from_attitude(t, q)
    R_wb, p, v, w = frd_ned_to_zup(q, p_ned, v_ned, w_frd)
    n = len(t)
    states = StateBatch(p, R_wb, v, w, np.full(n, float(gimbal[0])), np.full(n, float(gimbal[1])),
                        np.zeros(n), np.zeros(n))
    series = FlightSeries(t - t[0], states, float(t[0]), source=shown, invalid=track.invalid,
                          clock="vehicle_attitude.timestamp [us] / 1e6 (PX4's boot clock)",
                          geodetic=track.geodetic, datum="AMSL" if track.geodetic is not None
                          else "", origin=track.origin, position_source=track.story,
                          position_rows=track.rows)
    return _reported_gimbal(path, series) if gimbal_from_log else series


def _reported_gimbal(path: str | os.PathLike[str], series: FlightSeries) -> FlightSeries:
    """:func:`gimbal_from_log` (read_px4_log's argument of that name hides it there)."""
    return gimbal_from_log(path, series)


def time_base(spans: list[tuple[float, float]], rate: float, source: str,
              what: str = "messages") -> np.ndarray:
    """The common time base [s] (N,): uniform at ``rate`` [Hz] over the span all ``spans`` cover.

    Args:
        spans: (first, last) time [s] of each stream the replay reads.
        rate: samples per second, > 0 (checked by the caller).
        source: the log, for messages.
        what: what the streams are, for messages ("topics", "messages").

    Raises:
        InputFileError: the streams share no time.
        InvalidInputError: ``rate`` would make :data:`MAX_REPLAY_SAMPLES` samples or more (the
            message gives the largest rate for this log).
    """
    t0, t1 = max(s[0] for s in spans), min(s[1] for s in spans)
    if not t1 > t0:
        raise InputFileError(source, f"its attitude, position and rate {what} share no time")
    if (t1 - t0) * rate >= MAX_REPLAY_SAMPLES:
        raise InvalidInputError("rate", f"at most {MAX_REPLAY_SAMPLES / (t1 - t0):.6g} Hz for "
                                f"this log's {t1 - t0:.3f} s (a replay makes at most "
                                f"{MAX_REPLAY_SAMPLES} samples)", f"{rate:g} Hz")
    return np.arange(t0, t1, 1.0 / rate)


def rates_from_attitude(t: np.ndarray, q_wxyz: np.ndarray) -> np.ndarray:
    """(N, 3) the attitude's own body rates [rad/s]: omega_b = vee(R^T Rdot), central differences.

    Args:
        t: (N,) times [s], increasing.
        q_wxyz: (N, 4) attitudes at those times, w first, body to world (any one pair of
            frames: the rates come out in the body's axes of that pair).
    """
    R = matrices_from_quaternions(xyzw(q_wxyz))
    w = np.zeros((len(t), 3))
    for k in range(len(t)):
        a, b = max(k - 1, 0), min(k + 1, len(t) - 1)
        w[k] = pin.log3(R[a].T @ R[b]) / (t[b] - t[a]) if b > a else 0.0
    return w


def evaluate_series(rig: Rig, series: FlightSeries, p_i_w: Sequence[float],
                    intrinsics: Intrinsics | None = None,
                    progress: bool = False) -> dict[str, np.ndarray]:
    """Camera twist, the point's camera-frame velocity and its pixel track for every sample.

    The batch path (:func:`gimbalpin.batch_motion`) in blocks; with ``progress`` a bar on
    stderr.

    Args:
        rig: the rig.
        series: the states over time.
        p_i_w: (3,) the world point [m].
        intrinsics: the camera (default: the rig's ``rig.intrinsics``).
        progress: draw a progress bar on stderr.

    Returns:
        column name -> (N,) array, for :data:`RESULT_COLUMNS` (a 3-axis head's:
        :data:`HEAD_RESULT_COLUMNS`; frames and units: :data:`gimbalpin.conventions.RESULT_FIELDS`).
    """
    from ..motion.batch import batch_motion
    from ..motion.optics import image_from_optical
    from ..motion.points import point_position, point_velocity

    point = np.asarray(p_i_w, dtype=float)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise InvalidInputError("point", "three finite numbers X Y Z [m] in W", repr(p_i_w))
    intrinsics = rig.intrinsics if intrinsics is None else intrinsics
    n = len(series.t)
    head = rig.head == "3-axis"
    block = 20_000
    parts = []
    for start in range(0, n, block):
        sl = slice(start, min(start + block, n))
        try:
            res = batch_motion(rig, series.states[sl], point)
        except GimbalpinError as exc:  # name the CSV line or the log's sample, not the index
            raise name_the_row(series, exc, start) from None
        P = point_position(res, point, "optical")
        Pd = point_velocity(res, point, None, "optical")
        im = image_from_optical(P, Pd, intrinsics)
        joints = (np.column_stack([res.configuration.angles[r] for r in HEAD3_ROLES])
                  if head else res.stabilizer_angles)  # a head's joints, or the stabilizer's
        parts.append(np.column_stack([
            res.camera.twist_local, res.p_i_c, res.pdot_i_c, im.uv, im.uv_dot, im.depth,
            im.depth_rate, im.behind, im.outside, joints]))
        if progress:
            done = sl.stop / n
            bar = "#" * int(30 * done)
            print(f"\rreplay [{bar:<30}] {sl.stop}/{n} samples", end="", file=sys.stderr,
                  flush=True)
    if progress:
        print(file=sys.stderr)
    table = np.concatenate(parts)
    return {c: table[:, i] for i, c in enumerate(HEAD_RESULT_COLUMNS if head else RESULT_COLUMNS)}


def gimbal_from_log(path: str | os.PathLike[str], series: FlightSeries) -> FlightSeries:
    """The series with its gimbal angles and rates from the log's gimbal attitude reports.

    Reads ``gimbal_device_attitude_status`` (``q[0..3]``, w first, and ``device_flags``; the
    MAVLink message of the same name, see :mod:`gimbalpin.gimbal_attitude`), slerps the reported
    quaternions onto the series' times, converts each to the gimbal's fields with the vehicle's
    heading from the series (:func:`~gimbalpin.flight.mavlink.reported_states`: a 3-axis
    head's roll too), and differentiates them (central differences) for the rates.

    Raises:
        InputFileError: the log has no such topic (the message lists those it has).
        SingularityError: a report with the camera straight down or up.
    """
    from .mavlink import reported_states

    ulog = read_ulog(path, ["gimbal_device_attitude_status"])  # pre-scanned: cannot loop
    if not ulog.data_list:
        names = sorted({d.name for d in read_ulog(path).data_list})
        raise InputFileError(str(path), "--gimbal-from-log: the log has no topic "
                                        f"'gimbal_device_attitude_status'; it has: "
                                        f"{', '.join(names)}; give --gimbal YAW,PITCH")
    topic = "gimbal_device_attitude_status"
    g = _topic(ulog, topic, str(path))
    t_log = checked_times(g["timestamp"], topic, shown_path(path))
    t_abs = series.t + getattr(series, "t0", 0.0)
    q_log = unit_quaternions(np.column_stack([g[f"q[{i}]"] for i in range(4)]), t_log,
                             used_samples(t_log, t_abs), topic, shown_path(path))
    q = slerp_series(t_log, q_log, t_abs) if len(t_log) > 1 else np.repeat(q_log, len(t_abs), 0)
    flags = g.get("device_flags", np.zeros_like(t_log))
    idx = np.clip(np.searchsorted(t_log, t_abs), 0, len(t_log) - 1)
    states = reported_states(series.states, series.t, q, flags[idx])
    return dataclasses.replace(series, states=states, gimbal_source=f"{topic} (q, device_flags)")
