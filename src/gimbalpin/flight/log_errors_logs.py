"""The errors an autopilot's own log states: PX4 ULog, ArduPilot DataFlash, MAVLink telemetry.

The readers of :func:`gimbalpin.flight.log_errors.log_errors` for these formats; which message
and field means what, with sources, is that module's docstring. Each returns (block ->
:class:`~gimbalpin.flight.log_errors_blocks.Found` on the series' times, what was looked for).
The logs are read again here (bounded as the flight readers read them: the ULog pre-scan, the
DataFlash reader's message gathering, the telemetry log's frame scan).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ..errors import InputFileError
from ..io.reading import shown_path
from .dataflash_messages import read_messages
from .log_errors_blocks import (
    Found,
    accuracy_enu,
    diagonal,
    ekf_horizontal,
    enu_of_ned,
    kept_times,
    resample,
    speed_cov,
)
from .px4_gps import GPS_TOPICS
from .ulog_guard import read_ulog

__all__ = ["dataflash_errors", "tlog_errors", "ulog_errors"]

_LPOS = "vehicle_local_position"
_STATES = "estimator_states"
_SELECTOR = "estimator_selector_status"
_ULOG_LOOKED = (f"{_LPOS} (eph, epv, evh, evv), {' / '.join(GPS_TOPICS)} (eph, s_variance_m_s) "
                f"and {_STATES} (covariances, error-state layout: the attitude)")
_EKF_SOURCE = ("{topic} ({h}, {v}: EKF2's sqrt(P_NN + P_EE), sqrt(P_DD) [{u}]; diag({h}^2/2, "
               "{h}^2/2, {v}^2) in ENU)")


def _instances(ulog: Any, name: str) -> dict[int, dict[str, np.ndarray]]:
    return {d.multi_id: {k: np.asarray(v, dtype=float) for k, v in d.data.items()}
            for d in ulog.data_list if d.name == name}


def _on(t_raw: np.ndarray, cov: np.ndarray, t: np.ndarray, name: str, shown: str
        ) -> tuple[np.ndarray, str]:
    """(N, 3, 3) ``cov`` (M, 3, 3) of samples at ``t_raw`` (M,) [s] at ``t``, and a note.

    The note: :func:`~gimbalpin.flight.log_errors_blocks.kept_times`'s.
    """
    t_src, keep, note = kept_times(t_raw, name, shown)
    return resample(t_src, np.asarray(cov)[keep], t), note


def _count(data: dict[str, np.ndarray], name: str) -> int:
    return sum(1 for k in data if k.startswith(f"{name}["))


def _ulog_attitude(ulog: Any, t: np.ndarray, shown: str) -> Found | None:
    """The rotation error's variances of estimator_states' error-state layout (docstring)."""
    states = _instances(ulog, _STATES)
    if not states:
        return None
    first = next(iter(states.values()))
    n_s, n_c = _count(first, "states"), _count(first, "covariances")
    if n_c != n_s - 1 or n_c < 3:
        return None  # the quaternion layout (or another filter): no attitude
    sel = _instances(ulog, _SELECTOR).get(0)
    primary = np.zeros(len(t), dtype=int)
    how = "instance 0"
    if sel is not None and "primary_instance" in sel:
        t_sel, keep, _ = kept_times(sel["timestamp"] * 1e-6, _SELECTOR, shown)
        k = np.clip(np.searchsorted(t_sel, t, side="right") - 1, 0, len(t_sel) - 1)
        primary = sel["primary_instance"][keep][k].astype(int)
        how = f"the instance {_SELECTOR}.primary_instance names"
    out = np.full((len(t), 3, 3), np.nan)
    for inst, d in states.items():
        var = np.column_stack([d[f"covariances[{j}]"] for j in range(3)])
        cov, _ = _on(d["timestamp"] * 1e-6, enu_of_ned(diagonal(var)), t,
                     f"{_STATES} instance {inst}", shown)
        out[primary == inst] = cov[primary == inst]
    return Found(out, f"{_STATES} (covariances[0..2]: the rotation error's variances about N, "
                      f"E, D [rad^2] of the error-state EKF2, {n_s} states, {n_c} "
                      f"covariances; {how}; in ENU, about W's axes)", "world")


def ulog_errors(path: str | os.PathLike[str], t: np.ndarray, rows: np.ndarray | None
                ) -> tuple[dict[str, Found], str]:
    """A PX4 ULog's errors at times ``t`` (N,) [s, PX4's boot clock].

    ``rows``: (N,) "ekf" or "gps", each sample's horizontal source (None: the EKF's).
    """
    shown = shown_path(path)
    ulog = read_ulog(path, [_LPOS, _STATES, _SELECTOR, *GPS_TOPICS])  # pre-scanned: bounded
    found: dict[str, Found] = {}
    lp = _instances(ulog, _LPOS).get(0)
    if lp is not None and {"eph", "epv", "evh", "evv"} <= set(lp):
        t_lp = lp["timestamp"] * 1e-6
        pos, note = _on(t_lp, accuracy_enu(ekf_horizontal(lp["eph"]), lp["epv"]), t, _LPOS, shown)
        vel, _ = _on(t_lp, accuracy_enu(ekf_horizontal(lp["evh"]), lp["evv"]), t, _LPOS, shown)
        ps = _EKF_SOURCE.format(topic=_LPOS, h="eph", v="epv", u="m") + note
        vs = _EKF_SOURCE.format(topic=_LPOS, h="evh", v="evv", u="m/s") + note
        gps = next(((n, g) for n in GPS_TOPICS if (g := _instances(ulog, n).get(0)) is not None
                    and {"eph", "s_variance_m_s"} <= set(g)), None)
        use = rows == "gps" if rows is not None else np.zeros(len(t), dtype=bool)
        if gps is not None and use.any():
            name, g = gps
            hv, note = _on(g["timestamp"] * 1e-6, diagonal(np.column_stack(
                [g["eph"] ** 2, g["s_variance_m_s"] ** 2, 0.0 * g["eph"]])), t, name, shown)
            for j in (0, 1):
                pos[use, j, j] = hv[use, 0, 0]
                vel[use, j, j] = hv[use, 1, 1]
            where = f"; where the horizontal is GPS's ({int(use.sum())} of {len(t)} samples)"
            ps += f"{where}: {name} eph [m] as each horizontal axis' std{note}"
            vs += f"{where}: {name} s_variance_m_s [m/s] as each horizontal axis' std{note}"
        found["position"], found["velocity"] = Found(pos, ps), Found(vel, vs)
    att = _ulog_attitude(ulog, t, shown)
    if att is not None:
        found["attitude"] = att
    return found, _ULOG_LOOKED


# ------------------------------------------------------------------ ArduPilot DataFlash

_DF_TYPES = ("XKV1", "GPA", "UBX3", "XKF4", "NKF4", "EKF4")
_DF_LOOKED = ("XKV1 (V04..V09: EKF3's velocity and position variances), GPA (HAcc, VAcc, "
              "SAcc) or UBX3 (hAcc, vAcc, sAcc); XKF4/NKF4/EKF4 hold innovation test ratios, "
              "not variances, and are not read")
#: The receivers' accuracy messages: (message, instance column, (HAcc, VAcc, SAcc) fields).
_RECEIVERS = (("GPA", "I", ("HAcc", "VAcc", "SAcc")),
              ("UBX3", "Instance", ("hAcc", "vAcc", "sAcc")))


def _df_times(d: dict[str, np.ndarray], name: str, shown: str) -> np.ndarray:
    """A DataFlash message's times [s] on the boot clock, not yet checked.

    As the reader's message_times reads them: TimeUS [us]; older logs TimeMS [ms].
    """
    for field, scale in (("TimeUS", 1e-6), ("TimeMS", 1e-3)):
        if field in d:
            return d[field] * scale
    raise InputFileError(shown, f"{name} has no TimeUS or TimeMS column; its columns are "
                                f"{sorted(d)}")


def _receiver(msgs: dict[str, dict[str, np.ndarray]], instance: int | None, shown: str
              ) -> tuple[str, np.ndarray, dict[str, np.ndarray], tuple[str, ...]] | None:
    """(message, times [s], columns of the instance read, fields) of GPA or UBX3, or None."""
    for name, col, fields in _RECEIVERS:
        d = msgs.get(name)
        if d is None or not set(fields) <= set(d):
            continue
        if col in d:
            have = sorted({int(k) for k in d[col]})
            pick = (instance if instance is not None else 0) if len(have) > 1 else have[0]
            if pick not in have:
                raise InputFileError(shown, f"--instance {pick}: the log's {name} has instances "
                                            f"{have}")
            d = {c: v[d[col] == pick] for c, v in d.items()}
            name = f"{name} instance {pick}"
        return name, _df_times(d, name, shown), d, fields
    return None


def dataflash_errors(path: str | os.PathLike[str], t: np.ndarray, position_source: str,
                     instance: int | None) -> tuple[dict[str, Found], str]:
    """An ArduPilot log's errors at times ``t`` (N,) [s, its boot clock].

    ``position_source``: the series' (the EKF's XKF1, or GPS).
    """
    shown = shown_path(path)
    msgs = read_messages(path, _DF_TYPES)
    found: dict[str, Found] = {}
    if position_source.startswith("XKF1") and "XKV1" in msgs:
        d = msgs["XKV1"]
        t_k = _df_times(d, "XKV1", shown)
        for block, first, what in (("position", 7, "position [m^2]"),
                                   ("velocity", 4, "velocity [m^2/s^2]")):
            names = [f"V{j:02d}" for j in range(first, first + 3)]
            var = np.column_stack([d[n] for n in names])
            cov, note = _on(t_k, enu_of_ned(diagonal(var)), t, "XKV1", shown)
            found[block] = Found(cov, f"XKV1 ({', '.join(names)}: EKF3's P diagonal, {what} N, "
                                      f"E, D; in ENU{note})")
    rec = _receiver(msgs, instance, shown)
    if rec is not None and "position" not in found:
        name, t_r, d, (h, v, s) = rec
        whose = ("the receiver's, not the EKF's (the log has no XKV1)"
                 if position_source.startswith(("XKF1", "NKF1")) else "the receiver's")
        pos, note = _on(t_r, accuracy_enu(d[h] ** 2, d[v]), t, name, shown)
        vel, _ = _on(t_r, speed_cov(d[s]), t, name, shown)
        found["position"] = Found(pos, f"{name} ({h}, {v} [m] as each axis' std: diag({h}^2, "
                                       f"{h}^2, {v}^2), {whose}{note})")
        found["velocity"] = Found(vel, f"{name} ({s} [m/s] as each axis' std, {whose}{note})")
    return found, _DF_LOOKED


# ------------------------------------------------------------------ MAVLink telemetry

_TLOG_TYPES = ("ESTIMATOR_STATUS", "GPS_RAW_INT")
_TLOG_LOOKED = ("ESTIMATOR_STATUS (pos_horiz_accuracy, pos_vert_accuracy) and GPS_RAW_INT "
                "(h_acc, v_acc, vel_acc; its eph and epv are dilutions, not accuracies); "
                "EKF_STATUS_REPORT holds ArduPilot's innovation test ratios and is not read")


def _tlog_messages(path: str | os.PathLike[str], sysid: int, limit: int
                   ) -> dict[str, tuple[np.ndarray, dict[str, np.ndarray]]]:
    """Message -> (reception times [s, Unix], fields) of ``sysid``'s of _TLOG_TYPES."""
    from pymavlink import mavutil

    rows: dict[str, list[tuple[float, dict[str, Any]]]] = {n: [] for n in _TLOG_TYPES}
    conn = mavutil.mavlink_connection(os.fspath(path), dialect="ardupilotmega")
    try:
        for _ in range(limit):  # each message takes at least 17 bytes of the file
            m = conn.recv_match(type=list(_TLOG_TYPES))
            if m is None:
                break
            if m.get_srcSystem() == sysid:
                rows[m.get_type()].append((float(m._timestamp), m.to_dict()))
    finally:
        conn.close()
    out = {}
    for name, recs in rows.items():
        if recs:
            keys = [k for k in recs[0][1] if k != "mavpackettype"]
            stamps = np.array([s for s, _ in recs])
            order = np.argsort(stamps, kind="stable")
            keep = order[np.concatenate([[True], np.diff(stamps[order]) > 0])]
            out[name] = (stamps[keep], {k: np.array([float(r[k]) for _, r in recs])[keep]
                                        for k in keys})
    return out


def tlog_errors(path: str | os.PathLike[str], t: np.ndarray, system_id: int | None
                ) -> tuple[dict[str, Found], str]:
    """A telemetry log's errors at times ``t`` (N,) [s, the vehicle's boot clock]."""
    from .mavlink_state import ATTITUDE_TYPES
    from .tlog import unix_minus_log_time
    from .tlog_frames import scan_tlog

    log = scan_tlog(path)  # checks every frame: the walk below meets no damaged one
    senders = sorted({s for (s, _, n) in log.messages if n in ATTITUDE_TYPES})
    sysid = system_id if system_id is not None else (senders[0] if len(senders) == 1 else None)
    offset = unix_minus_log_time(path, sysid)  # refuses no or several systems, naming them
    assert sysid is not None
    msgs = _tlog_messages(path, sysid, log.frames + 1)
    found: dict[str, Found] = {}
    if "ESTIMATOR_STATUS" in msgs:
        stamps, d = msgs["ESTIMATOR_STATUS"]
        cov = accuracy_enu(ekf_horizontal(d["pos_horiz_accuracy"]), d["pos_vert_accuracy"])
        found["position"] = Found(resample(stamps - offset, cov, t),
                                  "ESTIMATOR_STATUS (pos_horiz_accuracy, pos_vert_accuracy [m]: "
                                  "PX4's eph, epv; diag(h^2/2, h^2/2, v^2) in ENU)")
    if "GPS_RAW_INT" in msgs:
        stamps, d = msgs["GPS_RAW_INT"]
        given = {k: np.where(d[k] > 0, d[k] * 1e-3, np.nan) for k in ("h_acc", "v_acc", "vel_acc")
                 if k in d}
        if "position" not in found and {"h_acc", "v_acc"} <= set(given):
            found["position"] = Found(resample(stamps - offset, accuracy_enu(
                given["h_acc"] ** 2, given["v_acc"]), t), "GPS_RAW_INT (h_acc, v_acc [mm] as "
                "each axis' std: the receiver's; 0: not given)")
        if "vel_acc" in given:
            found["velocity"] = Found(resample(stamps - offset, speed_cov(given["vel_acc"]), t),
                                      "GPS_RAW_INT (vel_acc [mm/s] as each axis' std: the "
                                      "receiver's; 0: not given)")
    found = {b: f for b, f in found.items() if np.isfinite(f.cov).all(axis=(1, 2)).any()}
    return found, _TLOG_LOOKED
