"""Replaying MAVLink telemetry logs (``.tlog``): the vehicle's own messages, resampled.

The log's records are checked and its messages decoded by :mod:`.tlog_frames` (pymavlink's
parser; a bad or cut frame is refused naming its byte). What a replay takes, from one system
(``system_id``; default: the one system that sends its attitude, several being an error that
lists them; ground stations' heartbeats and other systems' messages are ignored) and, for
each kind, the component that sends the most of it (the attitude's component first):

* attitude and body rates: of ``ATTITUDE_QUATERNION`` and ``ATTITUDE``, the one the system
  sends more of (the quaternion on a tie: no Euler singularity).
* positions and velocities (as a DataFlash log's: the local estimate where its origin is
  known): ``LOCAL_POSITION_NED`` about ``GPS_GLOBAL_ORIGIN`` where the log has both; else
  ``GLOBAL_POSITION_INT`` converted about the first ``HOME_POSITION``, else the first
  ``GPS_GLOBAL_ORIGIN``, else its first fix; else ``LOCAL_POSITION_NED`` about the vehicle's
  local origin, unknown (``origin`` None). The geodetic position from
  ``GLOBAL_POSITION_INT`` wherever the system sends it (datum AMSL). Fields, units, frames:
  :mod:`.mavlink_state`.
* the clock: each message's ``time_boot_ms`` (the vehicle's boot clock; ``FlightSeries.clock``
  names the attitude message's). A telemetry link delivers late and repeated packets: each
  stream is put in ``time_boot_ms`` order and a repeated time dropped (said once per log, a
  :class:`~gimbalpin.errors.RepairedLogWarning`); a time that goes back more than
  :data:`MAX_REORDER` (a reboot) is refused.
* the gimbal (``gimbal_from_log``): ``GIMBAL_DEVICE_ATTITUDE_STATUS``, else
  ``MOUNT_ORIENTATION``, else ``MOUNT_STATUS``; slerped onto the replay's times, converted with
  the vehicle's heading there (:func:`gimbalpin.flight.mavlink.gimbal_from_reported`), rates by
  central differences (as a PX4 log's). A gimbal message from another component (a gimbal
  device has its own boot clock) or without a time (``MOUNT_STATUS``) is put on the
  vehicle's clock by its reception time: Unix time minus the median of (reception time -
  ``time_boot_ms``) over the attitude messages (:func:`unix_minus_log_time`).

Resampling and validity are the other logs' (:mod:`gimbalpin.flight.replay`): a uniform time
base over the span every stream covers, slerp for attitudes, linear interpolation for the
rest; samples that use a ``GLOBAL_POSITION_INT`` without a fix are refused unless
``allow_invalid``. The log's Unix start time: :func:`tlog_start_unix`.
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from typing import Any

import numpy as np

from ..checks.values import as_scalar
from ..errors import InputFileError, InvalidInputError, RepairedLogWarning
from ..io.reading import shown_path
from .log_checks import (
    checked_times,
    finite_samples,
    marked_times,
    refuse_invalid,
    unit_quaternions,
    used_samples,
)
from .mavlink import reported_states
from .mavlink_state import (
    ATTITUDE_TYPES,
    GIMBAL_TYPES,
    ORIGIN_TYPES,
    POSITION_TYPES,
    attitude_ned,
    gimbal_reports,
    origin_of,
    position_ned,
    states_of,
)
from .replay import slerp_series, time_base
from .series import FlightSeries
from .tlog_frames import TlogMessages, scan_tlog, tlog_start_unix

__all__ = ["MAX_REORDER", "read_tlog", "tlog_start_unix", "unix_minus_log_time"]

#: How far back [s] a message's time may be from the latest before it and still be a packet
#: delivered late (put in order); beyond, the vehicle rebooted (refused).
MAX_REORDER = 5.0
Stream = tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]


def _system(log: TlogMessages, system_id: int | None) -> int:
    senders = sorted({s for (s, _, n) in log.messages if n in ATTITUDE_TYPES})
    if system_id is not None:
        if system_id not in senders:
            raise InputFileError(log.source, f"system {system_id} sends no ATTITUDE or "
                                             "ATTITUDE_QUATERNION; the systems that do: "
                                             f"{log.listing(senders) or 'none'}")
        return system_id
    if not senders:
        raise InputFileError(log.source, "no system sends its attitude (ATTITUDE or "
                                         "ATTITUDE_QUATERNION); the log holds "
                                         f"{log.frames} packets: {log.listing() or 'none'}")
    if len(senders) > 1:
        raise InputFileError(log.source, f"{len(senders)} systems send their attitude: "
                                         f"{log.listing(senders)}; choose one with --system N "
                                         "(system_id=N)")
    return senders[0]


def _pick(log: TlogMessages, sysid: int, names: tuple[str, ...], prefer: int | None
          ) -> tuple[str, int] | None:
    """(the first of ``names`` the system sends, the component): ``prefer``'s, else the most."""
    for name in names:
        comps = {c: len(v) for (s, c, n), v in log.messages.items() if s == sysid and n == name}
        if comps:
            comp = prefer if prefer in comps else max(comps, key=lambda c: (comps[c], -c))
            return name, comp
    return None


def _attitude(log: TlogMessages, sysid: int) -> tuple[str, int]:
    """(the attitude message read, its component): the more sent; the quaternion on a tie."""
    found = [p for p in (_pick(log, sysid, (n,), None) for n in ATTITUDE_TYPES) if p]
    return max(found, key=lambda p: len(log.messages[(sysid, p[1], p[0])]))


def _columns(records: list[tuple[float, dict[str, Any]]]) -> dict[str, np.ndarray]:
    fields = [k for k in records[0][1] if k != "mavpackettype"]
    return {k: np.asarray([r[k] for _, r in records], dtype=float) for k in fields}


def _stream(log: TlogMessages, key: tuple[int, int, str], offset: float | None,
            repaired: dict[str, tuple[int, int]]) -> Stream:
    """(times [s] on the boot clock, increasing; fields; reception times) of one message.

    ``offset``: Unix minus boot time [s] to put the message on the vehicle's clock by its
    reception time (None: its own ``time_boot_ms``).
    """
    records = log.messages[key]
    name = key[2]
    cols = _columns(records)
    stamps = np.array([s for s, _ in records])
    if offset is None:
        t = cols["time_boot_ms"] * 1e-3
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise InputFileError(log.source, f"{name} message {int(bad[0])}: its time_boot_ms "
                                             "is not a number")
        back = np.maximum.accumulate(t) - t
        k = np.flatnonzero(back > MAX_REORDER)
        if k.size:
            j = int(k[0])
            raise InputFileError(log.source, f"{name} message {j}: its time_boot_ms goes back "
                                             f"{back[j]:.3f} s, to {t[j]:.3f} s (the vehicle "
                                             "rebooted?): gimbalpin replays one boot; cut the "
                                             "log there")
    else:
        t = stamps - offset
    order = np.argsort(t, kind="stable")
    keep = np.concatenate([[True], np.diff(t[order]) > 0])
    late = int(np.sum(t[1:] < np.maximum.accumulate(t)[:-1]))
    if late or not keep.all():
        repaired[name] = (late, int(np.sum(~keep)))
    idx = order[keep]
    t_us = t[idx] * 1e6
    return (checked_times(t_us, name, log.source), {c: v[idx] for c, v in cols.items()},
            stamps[idx])


def _offset(t_att: np.ndarray, stamps: np.ndarray) -> float:
    return float(np.median(stamps - t_att))


def unix_minus_log_time(path: str | os.PathLike[str], system_id: int | None = None) -> float:
    """Unix time minus the vehicle's boot clock [s]: add it to a ``log_time`` for Unix time.

    The median over the attitude messages of (reception time - ``time_boot_ms``), so within
    the link's latency (milliseconds to a ground station) of the vehicle's own Unix time.
    """
    log = scan_tlog(path)
    sysid = _system(log, system_id)
    name, comp = _attitude(log, sysid)
    t, _, stamps = _stream(log, (sysid, comp, name), None, {})
    return _offset(t, stamps)


def read_tlog(path: str | os.PathLike[str], rate: float = 50.0,
              gimbal: tuple[float, float] = (0.0, 0.0), *, gimbal_from_log: bool = False,
              allow_invalid: bool = False, system_id: int | None = None) -> FlightSeries:
    """Read a MAVLink telemetry log and resample it (module docstring) into gimbalpin's states.

    Args:
        path: the .tlog file (its content decides, not its name).
        rate: samples per second of the common time base [Hz].
        gimbal: fixed gimbal (yaw, pitch) [rad] (rates zero), unless ``gimbal_from_log``.
        gimbal_from_log: the gimbal from its reported attitude (module docstring).
        allow_invalid: replay samples that use a ``GLOBAL_POSITION_INT`` without a fix
            (marked in ``FlightSeries.invalid``); otherwise they are an error.
        system_id: the MAVLink system read (None: the one that sends its attitude).

    Returns:
        The :class:`~gimbalpin.flight.series.FlightSeries`: W east-north-up about ``origin``
        (lat, lon [deg], alt [m] AMSL; None where the local origin is not in the log), B FLU,
        ``t0`` and ``clock`` the vehicle's boot clock [s], ``geodetic`` (N, 3) where the
        system sends ``GLOBAL_POSITION_INT``.

    Raises:
        InvalidInputError: ``rate`` not a finite positive number, or too many samples.
        InputFileError: the checks of :func:`~gimbalpin.flight.tlog_frames.scan_tlog`, no or
            several systems with an attitude, a needed message absent, a time gone back (a
            reboot), a NaN or non-unit quaternion used, samples without a fix.
    """
    rate = as_scalar(rate, "rate")
    if not rate > 0:
        raise InvalidInputError("rate", "a positive rate [Hz]", repr(rate))
    shown = shown_path(path)
    log = scan_tlog(path)
    sysid = _system(log, system_id)
    att_name, comp = _attitude(log, sysid)
    repaired: dict[str, tuple[int, int]] = {}
    t_att, att, stamps = _stream(log, (sysid, comp, att_name), None, repaired)
    local, glob = (_pick(log, sysid, (n,), comp) for n in POSITION_TYPES)
    origins = {n: _pick(log, sysid, (n,), comp) for n in ORIGIN_TYPES}
    pos_pick = local if local and (origins["GPS_GLOBAL_ORIGIN"] or not glob) else glob
    if pos_pick is None:
        raise InputFileError(shown, f"system {sysid} sends no position (LOCAL_POSITION_NED or "
                                    f"GLOBAL_POSITION_INT): {log.listing([sysid])}")
    pos_name, pos_comp = pos_pick
    t_pos, pos, _ = _stream(log, (sysid, pos_comp, pos_name), None, repaired)
    origin, about = _origin(log, sysid, pos_name, pos, origins)
    ned, _, fix = position_ned(pos_name, pos, origin)
    if not fix.any():
        raise InputFileError(shown, f"GLOBAL_POSITION_INT has no fix in its {len(fix)} "
                                    "messages (lat = lon = 0 throughout): no position")
    k_fix = np.flatnonzero(fix)
    spans = [(t_att[0], t_att[-1]), (t_pos[k_fix[0]], t_pos[k_fix[-1]])]
    gim = None
    if gimbal_from_log:
        gim = _gimbal_stream(log, sysid, comp, _offset(t_att, stamps), repaired)
        spans.append((gim[1][0], gim[1][-1]))
    t = time_base(spans, rate, shown)
    invalid = _invalid(fix, t_pos, t, allow_invalid, shown)
    used = used_samples(t_pos, t)
    ned_fields = (["x", "y", "z", "vx", "vy", "vz"] if pos_name == "LOCAL_POSITION_NED" else
                  ["lat", "lon", "alt", "vx", "vy", "vz"])
    finite_samples(pos, ned_fields, t_pos, used[fix[used]], pos_name, shown)
    ned[~fix] = 0.0  # reaches only samples marked invalid
    q_src, w_src = attitude_ned(att_name, att)
    used_att = used_samples(t_att, t)
    finite_samples({"rollspeed": w_src[:, 0], "pitchspeed": w_src[:, 1],
                    "yawspeed": w_src[:, 2]}, ["rollspeed", "pitchspeed", "yawspeed"], t_att,
                   used_att, att_name, shown)
    q_src = unit_quaternions(q_src, t_att, used_att, att_name, shown)
    q = slerp_series(t_att, q_src, t)
    w_frd = np.column_stack([np.interp(t, t_att, w_src[:, j]) for j in range(3)])
    ned_t = np.column_stack([np.interp(t, t_pos, ned[:, j]) for j in range(6)])
    geodetic = None
    if glob is not None:
        tg, g, _ = ((t_pos, pos, None) if pos_name == "GLOBAL_POSITION_INT" else
                    _stream(log, (sysid, glob[1], glob[0]), None, repaired))
        _, geo, gfix = position_ned("GLOBAL_POSITION_INT", g, origin or (0.0, 0.0, 0.0))
        if gfix.sum() >= 2:
            geodetic = np.column_stack([np.interp(t, tg[gfix], geo[gfix, j]) for j in range(3)])
    states = states_of(q, w_frd, ned_t, gimbal)
    if repaired:
        said = ", ".join(f"{n}: {a} late, {b} repeated" for n, (a, b) in repaired.items())
        warnings.warn(f"{shown}: messages delivered late or twice (a telemetry link's), put in "
                      f"time_boot_ms order, the repeated times dropped: {said}",
                      RepairedLogWarning, stacklevel=2)
    series = FlightSeries(t - t[0], states, float(t[0]), source=shown, invalid=invalid,
                          clock=f"{att_name}.time_boot_ms [ms] / 1e3 (the vehicle's boot "
                                f"clock; system {sysid}, component {comp})",
                          geodetic=geodetic, datum="AMSL", origin=origin,
                          position_source=f"{pos_name} {about}")
    return series if gim is None else _with_gimbal(series, *gim)


def _origin(log: TlogMessages, sysid: int, pos_name: str, pos: dict[str, np.ndarray],
            origins: dict[str, tuple[str, int] | None]
            ) -> tuple[tuple[float, float, float] | None, str]:
    """(the origin W is about, how it was chosen) for the position message read."""
    def first(name: str) -> tuple[float, float, float]:
        _, comp = origins[name]  # type: ignore[misc]
        return origin_of(name, _columns(log.messages[(sysid, comp, name)]))

    if pos_name == "LOCAL_POSITION_NED":
        if origins["GPS_GLOBAL_ORIGIN"]:
            return first("GPS_GLOBAL_ORIGIN"), "(x, y, z, vx, vy, vz) about GPS_GLOBAL_ORIGIN"
        return None, ("(x, y, z, vx, vy, vz) about the vehicle's local origin (no "
                      "GPS_GLOBAL_ORIGIN in the log: its geodetic position unknown)")
    for name in ORIGIN_TYPES:
        if origins[name]:
            return first(name), f"(lat, lon, alt AMSL; vx, vy, vz) about the first {name}"
    fix = np.flatnonzero(~((pos["lat"] == 0) & (pos["lon"] == 0)))
    if not fix.size:
        return None, ""
    k = int(fix[0])
    return ((float(pos["lat"][k]) * 1e-7, float(pos["lon"][k]) * 1e-7,
             float(pos["alt"][k]) * 1e-3), "(lat, lon, alt AMSL; vx, vy, vz) about its first fix")


def _invalid(fix: np.ndarray, t_pos: np.ndarray, t: np.ndarray, allow: bool,
             shown: str) -> np.ndarray:
    invalid = marked_times(~fix, t_pos, t)
    if invalid.any() and not allow:
        refuse_invalid(shown, f"GLOBAL_POSITION_INT has no fix (lat = lon = 0) in "
                              f"{int((~fix).sum())} messages", invalid)
    return invalid


def _gimbal_stream(log: TlogMessages, sysid: int, comp: int, offset: float,
                   repaired: dict[str, tuple[int, int]]
                   ) -> tuple[str, np.ndarray, np.ndarray, np.ndarray]:
    """(name, times [s] on the vehicle's clock, q (M, 4) w-first, flags (M,)) of the gimbal."""
    picked = _pick(log, sysid, GIMBAL_TYPES, None)
    if picked is None:
        raise InputFileError(log.source, f"--gimbal-from-log: system {sysid} sends no "
                                         f"{', '.join(GIMBAL_TYPES)}: {log.listing([sysid])}; "
                                         "give --gimbal YAW,PITCH")
    name, gcomp = picked
    own_clock = gcomp == comp and name != "MOUNT_STATUS"
    t, cols, _ = _stream(log, (sysid, gcomp, name), None if own_clock else offset, repaired)
    q, flags = gimbal_reports(name, cols)
    how = "time_boot_ms" if own_clock else "reception time on the vehicle's clock"
    return f"{name} (system {sysid}, component {gcomp}; {how})", t, q, flags


def _with_gimbal(series: FlightSeries, name: str, t_g: np.ndarray, q_g: np.ndarray,
                 flags: np.ndarray) -> FlightSeries:
    """The series with the reported gimbal's angles and rates (module docstring)."""
    t_abs = series.log_time
    q_g = unit_quaternions(q_g, t_g, used_samples(t_g, t_abs), name.split()[0], series.source)
    q = slerp_series(t_g, q_g, t_abs) if len(t_g) > 1 else np.repeat(q_g, len(t_abs), 0)
    idx = np.clip(np.searchsorted(t_g, t_abs, side="right") - 1, 0, len(t_g) - 1)
    states = reported_states(series.states, series.t, q, flags[idx])
    return dataclasses.replace(series, states=states, gimbal_source=name)
