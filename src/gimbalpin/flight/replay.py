"""Replaying real flights: PX4 ULog logs (read with pyulog, optional) and time series CSV files.

From a log: ``vehicle_attitude`` (q, w-first, body FRD to world NED), ``vehicle_angular_velocity``
(xyz, body FRD [rad/s]; where absent, the attitude's own rates by finite differences of the
resampled attitude) and ``vehicle_local_position`` (x, y, z, vx, vy, vz in NED [m, m/s]).

Resampling onto one time base (documented choice): uniform at ``rate`` Hz over the span that
all three topics cover; positions, velocities and angular velocities are interpolated linearly
between their two neighbouring samples; attitudes by spherical linear interpolation (slerp)
between theirs (``pin.Quaternion.slerp``).

Frames: PX4's world NED and body FRD become gimbalpin's z-up frames exactly (README "Frames and
conventions"): ``p_w = R_ENU_NED p_ned``, ``v_b = R_FLU_FRD v_frd``, and the attitude
``R_wb = R_ENU_NED R_ned_frd R_FLU_FRD`` (both matrices are their own inverses).

The time series CSV (input of ``gimbalpin series``, and what ``replay`` writes beside its
results) has the columns of :data:`STATE_COLUMNS`: ``t`` [s]; ``x, y, z`` (W_p_B [m]);
``qx, qy, qz, qw`` (R_wb, B to W); ``vx, vy, vz`` (W_v_B [m/s]); ``wx, wy, wz`` (B_omega_B
[rad/s]); ``gimbal_yaw, gimbal_pitch`` [rad]; ``gimbal_yaw_rate, gimbal_pitch_rate`` [rad/s].
"""

from __future__ import annotations

import csv
import io
import os
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..conventions import R_ENU_NED, R_FLU_FRD, RESULT_FIELDS
from ..errors import GimbalpinDeprecationWarning, InputFileError, InvalidInputError
from ..files import MAX_CSV_BYTES, read_input_text
from ..inputs import rotation_from_quaternion
from ..state import StateBatch
from .ulog_guard import read_ulog

if TYPE_CHECKING:
    from ..model.rig import Rig
    from ..motion.optics import Intrinsics

__all__ = [
    "RESULT_COLUMNS",
    "STATE_COLUMNS",
    "FlightSeries",
    "frd_ned_to_zup",
    "gimbal_from_log",
    "read_px4_log",
    "evaluate_series",
    "read_states_csv",
    "track",
    "write_results_csv",
    "zup_to_frd_ned",
]

STATE_COLUMNS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw", "vx", "vy", "vz", "wx", "wy", "wz",
                 "gimbal_yaw", "gimbal_pitch", "gimbal_yaw_rate", "gimbal_pitch_rate")
#: The results' columns, in order: the camera's twist in C (LOCAL), the point's position and
#: velocity relative to C in C, its pixel and pixel velocity, depth and depth rate in O, the
#: behind/outside flags (1.0 / 0.0), the stabilizer joint angles; named after the JSON keys of
#: ``velocity --json`` (:data:`gimbalpin.conventions.RESULT_FIELDS`).
RESULT_COLUMNS = tuple(c for cols in RESULT_FIELDS.values() for c in cols)
_TOPICS = ("vehicle_attitude", "vehicle_local_position")


@dataclass(frozen=True, eq=False)
class FlightSeries:
    """States over time.

    Attributes:
        t: (N,) time from the start [s].
        states: the :class:`~gimbalpin.state.StateBatch`.
        t0: the start on the source's clock [s] (a log's timestamps).
    """

    t: np.ndarray
    states: StateBatch
    t0: float = 0.0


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
    R_ned = np.array([pin.Quaternion(*qi).normalized().toRotationMatrix() for qi in q])
    R_wb = R_ENU_NED @ R_ned @ R_FLU_FRD
    return (R_wb, np.asarray(p_ned) @ R_ENU_NED.T, np.asarray(v_ned) @ R_ENU_NED.T,
            np.asarray(omega_frd) @ R_FLU_FRD.T)


def zup_to_frd_ned(R_wb: np.ndarray, p_b_w: np.ndarray, v_b_w: np.ndarray,
                   omega_b_b: np.ndarray) -> tuple[np.ndarray, ...]:
    """The inverse of :func:`frd_ned_to_zup`: (q_wxyz (N, 4), p_ned, v_ned, omega_frd)."""
    R_ned = R_ENU_NED @ np.asarray(R_wb) @ R_FLU_FRD
    q = np.array([[c[3], c[0], c[1], c[2]] for c in
                  (pin.Quaternion(R).coeffs() for R in R_ned)])
    return (q, np.asarray(p_b_w) @ R_ENU_NED.T, np.asarray(v_b_w) @ R_ENU_NED.T,
            np.asarray(omega_b_b) @ R_FLU_FRD.T)


def _slerp(t_src: np.ndarray, q_src: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Slerp of w-first quaternions q_src (M, 4) at times t (N,)."""
    q_src = np.asarray(q_src, dtype=float)
    idx = np.clip(np.searchsorted(t_src, t, side="right") - 1, 0, len(t_src) - 2)
    out = np.empty((len(t), 4))
    for k, (i, tk) in enumerate(zip(idx, t, strict=True)):
        a, b = q_src[i], q_src[i + 1]
        u = (tk - t_src[i]) / (t_src[i + 1] - t_src[i])
        qa = pin.Quaternion(a[0], a[1], a[2], a[3]).normalized()
        qb = pin.Quaternion(b[0], b[1], b[2], b[3]).normalized()
        if qa.dot(qb) < 0:  # q and -q are one rotation: take the short way
            qb = pin.Quaternion(-b[0], -b[1], -b[2], -b[3]).normalized()
        qs = qa.slerp(float(np.clip(u, 0.0, 1.0)), qb)
        out[k] = (qs.w, qs.x, qs.y, qs.z)
    return out


def _topic(ulog: Any, name: str, path: str) -> dict[str, np.ndarray]:
    for d in ulog.data_list:
        if d.name == name and d.multi_id == 0:
            return {k: np.asarray(v, dtype=float) for k, v in d.data.items()}  # logs: float32
    have = sorted({d.name for d in ulog.data_list})
    raise InputFileError(path, f"the log has no topic {name!r}; it has: {', '.join(have)}")


def read_px4_log(path: str | os.PathLike[str], rate: float = 50.0,
                 gimbal: tuple[float, float] = (0.0, 0.0)) -> FlightSeries:
    """Read a PX4 ULog and resample it (module docstring) into gimbalpin's states.

    Args:
        path: the .ulg file.
        rate: samples per second of the common time base [Hz].
        gimbal: fixed gimbal (yaw, pitch) [rad] (rates zero).

    Raises:
        InputFileError: missing or unreadable file, not a ULog, a needed topic absent (the
            message lists the topics the log has), or no time span common to them.
    """
    if not rate > 0:
        raise InvalidInputError("rate", "a positive rate [Hz]", repr(rate))
    ulog = read_ulog(path, [*_TOPICS, "vehicle_angular_velocity"])  # pre-scanned: cannot loop
    att = _topic(ulog, "vehicle_attitude", str(path))
    pos = _topic(ulog, "vehicle_local_position", str(path))
    try:
        gyro: dict[str, np.ndarray] | None = _topic(ulog, "vehicle_angular_velocity", str(path))
    except InputFileError:
        gyro = None
    t_att = att["timestamp"] * 1e-6
    t_pos = pos["timestamp"] * 1e-6
    spans = [(t_att[0], t_att[-1]), (t_pos[0], t_pos[-1])]
    if gyro is not None:
        t_gyr = gyro["timestamp"] * 1e-6
        spans.append((t_gyr[0], t_gyr[-1]))
    t0, t1 = max(s[0] for s in spans), min(s[1] for s in spans)
    if not t1 > t0:
        raise InputFileError(str(path), "its attitude, position and rate topics share no time")
    t = np.arange(t0, t1, 1.0 / rate)
    q = _slerp(t_att, np.column_stack([att[f"q[{i}]"] for i in range(4)]), t)
    p_ned = np.column_stack([np.interp(t, t_pos, pos[k]) for k in ("x", "y", "z")])
    v_ned = np.column_stack([np.interp(t, t_pos, pos[k]) for k in ("vx", "vy", "vz")])
    if gyro is not None:
        w_frd = np.column_stack([np.interp(t, t_gyr, gyro[f"xyz[{i}]"]) for i in range(3)])
    else:  # the attitude's own rates: omega_b = vee(R^T Rdot), central differences
        R = np.array([pin.Quaternion(*qi).toRotationMatrix() for qi in q])
        w_frd = np.zeros((len(t), 3))
        for k in range(len(t)):
            a, b = max(k - 1, 0), min(k + 1, len(t) - 1)
            w_frd[k] = pin.log3(R[a].T @ R[b]) / (t[b] - t[a])
    R_wb, p, v, w = frd_ned_to_zup(q, p_ned, v_ned, w_frd)
    n = len(t)
    states = StateBatch(p, R_wb, v, w, np.full(n, float(gimbal[0])), np.full(n, float(gimbal[1])),
                        np.zeros(n), np.zeros(n))
    return FlightSeries(t - t[0], states, float(t[0]))


def read_states_csv(path: str | os.PathLike[str]) -> FlightSeries:
    """Read a time series CSV (columns :data:`STATE_COLUMNS`, module docstring).

    Raises:
        InputFileError: missing file, a missing column (named), a non-number (row and column).
    """
    text = read_input_text(path, "a states CSV", MAX_CSV_BYTES)  # regular, UTF-8, limit
    reader = csv.DictReader(io.StringIO(text))
    records = _csv_records(reader, str(path))  # a csv error (a huge field, a bare CR): one line
    missing = [c for c in STATE_COLUMNS if c not in (reader.fieldnames or [])]
    if missing:
        raise InputFileError(str(path), f"missing column(s) {missing}; the columns are "
                                        f"{list(STATE_COLUMNS)}")
    rows = []
    for i, row in enumerate(records, start=2):
        try:
            rows.append([float(row[c]) for c in STATE_COLUMNS])
        except (TypeError, ValueError):
            bad = next(c for c in STATE_COLUMNS if not _is_float(row.get(c)))
            raise InputFileError(str(path), f"line {i}, column {bad!r}: not a number "
                                            f"({row.get(bad)!r})") from None
    if not rows:
        raise InputFileError(str(path), "no data rows")
    a = np.array(rows)
    if not np.all(np.isfinite(a)):
        i, j = np.argwhere(~np.isfinite(a))[0]
        raise InputFileError(str(path), f"line {i + 2}, column {STATE_COLUMNS[j]!r}: "
                                        "NaN or infinity")
    R = np.array([rotation_from_quaternion(qi, f"line {k + 2}: qx..qw")
                  for k, qi in enumerate(a[:, 4:8])])
    states = StateBatch(a[:, 1:4], R, a[:, 8:11], a[:, 11:14], a[:, 14], a[:, 15], a[:, 16],
                        a[:, 17])
    return FlightSeries(a[:, 0], states)


def _csv_records(reader: csv.DictReader, path: str) -> Iterator[dict[str, Any]]:
    """The reader's rows, its header read; a csv error is an InputFileError naming the line."""

    def error(exc: csv.Error) -> InputFileError:
        return InputFileError(path, f"line {reader.line_num + 1}: not valid CSV ({exc})")

    def rows() -> Iterator[dict[str, Any]]:
        try:
            yield from reader
        except csv.Error as exc:
            raise error(exc) from None

    try:
        reader.fieldnames  # noqa: B018 - reads the header line
    except csv.Error as exc:
        raise error(exc) from None
    return rows()


def _is_float(x: Any) -> bool:
    try:
        float(x)
    except (TypeError, ValueError):
        return False
    return True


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
        column name -> (N,) array, for :data:`RESULT_COLUMNS` (frames and units:
        :data:`gimbalpin.conventions.RESULT_FIELDS`).
    """
    from ..motion.batch import batch_motion
    from ..motion.optics import image_from_optical
    from ..motion.points import point_position, point_velocity

    point = np.asarray(p_i_w, dtype=float)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise InvalidInputError("point", "three finite numbers X Y Z [m] in W", repr(p_i_w))
    intrinsics = rig.intrinsics if intrinsics is None else intrinsics
    n = len(series.t)
    block = 20_000
    parts = []
    for start in range(0, n, block):
        sl = slice(start, min(start + block, n))
        res = batch_motion(rig, series.states[sl], point)
        P = point_position(res, point, "optical")
        Pd = point_velocity(res, point, None, "optical")
        im = image_from_optical(P, Pd, intrinsics)
        parts.append(np.column_stack([
            res.camera.twist_local, res.p_i_c, res.pdot_i_c, im.uv, im.uv_dot, im.depth,
            im.depth_rate, im.behind, im.outside, res.stabilizer_angles]))
        if progress:
            done = sl.stop / n
            bar = "#" * int(30 * done)
            print(f"\rreplay [{bar:<30}] {sl.stop}/{n} samples", end="", file=sys.stderr,
                  flush=True)
    if progress:
        print(file=sys.stderr)
    table = np.concatenate(parts)
    return {c: table[:, i] for i, c in enumerate(RESULT_COLUMNS)}


def track(*args: Any, **kwargs: Any) -> dict[str, np.ndarray]:
    """Deprecated name (gimbalpin 0.1) of :func:`evaluate_series`."""
    import warnings

    warnings.warn("gimbalpin.flight.replay.track is deprecated; use evaluate_series",
                  GimbalpinDeprecationWarning, stacklevel=2)
    return evaluate_series(*args, **kwargs)


def write_results_csv(path: str | os.PathLike[str], series: FlightSeries,
                      results: dict[str, np.ndarray]) -> Path:
    """Write the states and results, one row per sample, atomically (no half file)."""
    from ..model.urdf_io import atomic_write

    s = series.states
    q = np.array([pin.Quaternion(R).coeffs() for R in s.R_wb])
    cols = {"t": series.t, "x": s.p_b_w[:, 0], "y": s.p_b_w[:, 1], "z": s.p_b_w[:, 2],
            "qx": q[:, 0], "qy": q[:, 1], "qz": q[:, 2], "qw": q[:, 3],
            "vx": s.v_b_w[:, 0], "vy": s.v_b_w[:, 1], "vz": s.v_b_w[:, 2],
            "wx": s.omega_b_b[:, 0], "wy": s.omega_b_b[:, 1], "wz": s.omega_b_b[:, 2],
            "gimbal_yaw": s.gimbal_yaw, "gimbal_pitch": s.gimbal_pitch,
            "gimbal_yaw_rate": s.gimbal_yaw_rate, "gimbal_pitch_rate": s.gimbal_pitch_rate,
            **results}
    names = list(STATE_COLUMNS) + list(RESULT_COLUMNS)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    table = np.column_stack([np.asarray(cols[c], dtype=float) for c in names])
    for row in table:
        w.writerow([repr(float(x)) if np.isfinite(x) else "" for x in row])
    atomic_write(path, buf.getvalue())
    return Path(path)


def gimbal_from_log(path: str | os.PathLike[str], series: FlightSeries) -> FlightSeries:
    """The series with its gimbal angles and rates from the log's gimbal attitude reports.

    Reads ``gimbal_device_attitude_status`` (``q[0..3]``, w first, and ``device_flags``; the
    MAVLink message of the same name, see :mod:`gimbalpin.gimbal_attitude`), slerps the reported
    quaternions onto the series' times, converts each to (alpha, beta) with the vehicle's
    heading from the series, and differentiates them (central differences) for the rates.

    Raises:
        InputFileError: the log has no such topic (the message lists those it has).
        SingularityError: a report with the camera straight down or up.
    """
    from .mavlink import gimbal_from_reported, heading_ned_of

    ulog = read_ulog(path, ["gimbal_device_attitude_status"])  # pre-scanned: cannot loop
    if not ulog.data_list:
        names = sorted({d.name for d in read_ulog(path).data_list})
        raise InputFileError(str(path), "--gimbal-from-log: the log has no topic "
                                        f"'gimbal_device_attitude_status'; it has: "
                                        f"{', '.join(names)}; give --gimbal YAW,PITCH")
    g = _topic(ulog, "gimbal_device_attitude_status", str(path))
    t_log = g["timestamp"] * 1e-6
    t_abs = series.t + getattr(series, "t0", 0.0)
    q = _slerp(t_log, np.column_stack([g[f"q[{i}]"] for i in range(4)]), t_abs)
    flags = g.get("device_flags", np.zeros_like(t_log))
    idx = np.clip(np.searchsorted(t_log, t_abs), 0, len(t_log) - 1)
    s = series.states
    alpha = np.empty(len(t_abs))
    beta = np.empty(len(t_abs))
    for k in range(len(t_abs)):
        alpha[k], beta[k] = gimbal_from_reported(q[k], int(flags[idx[k]]),
                                                 heading_ned_of(s.R_wb[k]))
    alpha = np.unwrap(alpha)
    dt = np.gradient(series.t) if len(series.t) > 1 else np.ones(1)
    alpha_dot = np.gradient(alpha) / dt if len(series.t) > 1 else np.zeros(1)
    beta_dot = np.gradient(beta) / dt if len(series.t) > 1 else np.zeros(1)
    alpha = np.remainder(alpha + np.pi, 2 * np.pi) - np.pi
    states = StateBatch(s.p_b_w, s.R_wb, s.v_b_w, s.omega_b_b, alpha, beta, alpha_dot, beta_dot,
                        s.lock_yaw)
    return FlightSeries(series.t, states, getattr(series, "t0", 0.0))
