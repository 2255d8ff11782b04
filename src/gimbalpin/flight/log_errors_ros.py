"""The errors a ROS 2 bag's messages state: covariance fields, PX4's variances and accuracies.

The bag reader of :func:`gimbalpin.flight.log_errors.log_errors`; which field means what, with
sources, is that module's docstring. The bag is opened, its topics' definitions found and its
messages read as the replay does (:mod:`.ros_storage`, :mod:`.ros_topics`: the same bounds).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ..errors import InputFileError
from ..io.reading import shown_path
from ..rotations import matrices_from_quaternions, xyzw
from .log_errors_blocks import (
    Found,
    accuracy_enu,
    diagonal,
    ekf_horizontal,
    enu_of_ned,
    flu_of_frd,
    full_from_rows,
    resample,
    rotated,
)
from .ros_messages import zup_from_ned_frd
from .ros_storage import open_bag, read_messages
from .ros_topics import normal_type, rank, typestore_for

__all__ = ["COVARIANCE_TYPES", "bag_errors"]

_PX4 = "px4_msgs/msg/"
#: The message types read -> the blocks each may give.
COVARIANCE_TYPES = {
    "nav_msgs/msg/Odometry": ("position", "velocity", "attitude", "body_rate"),
    "geometry_msgs/msg/PoseWithCovarianceStamped": ("position", "attitude"),
    _PX4 + "VehicleOdometry": ("position", "velocity", "attitude"),
    _PX4 + "VehicleLocalPosition": ("position", "velocity"),
    "sensor_msgs/msg/NavSatFix": ("position",),
    "sensor_msgs/msg/Imu": ("attitude", "body_rate"),
}
_LOOKED = ("px4_msgs VehicleOdometry (position_variance, velocity_variance, "
           "orientation_variance), VehicleLocalPosition (eph, epv, evh, evv), nav_msgs/Odometry "
           "and PoseWithCovarianceStamped (covariance), NavSatFix (position_covariance), Imu "
           "(orientation_covariance, angular_velocity_covariance)")


def _given(cov: np.ndarray) -> np.ndarray:
    """(M, 3, 3) with the samples all zero (what a driver that fills none writes) as NaN."""
    cov = np.array(cov, dtype=float)
    cov[np.all(cov == 0.0, axis=(1, 2))] = np.nan
    return cov


def _att(q_wxyz: np.ndarray) -> np.ndarray:
    """(M, 3, 3) R_WB of w-first quaternions (normalised; NaN where not a rotation)."""
    q = np.array(q_wxyz, dtype=float)
    norm = np.linalg.norm(q, axis=1)
    bad = ~np.isfinite(norm) | (norm < 1e-9)
    q[bad] = (1.0, 0.0, 0.0, 0.0)
    R = matrices_from_quaternions(xyzw(q / np.linalg.norm(q, axis=1)[:, None]))
    R[bad] = np.nan
    return R


def _arr(msgs: list[Any], name: str) -> np.ndarray:
    return np.array([np.asarray(getattr(m, name), dtype=float) for m in msgs])


def _px4(kind: str, m: list[Any], topic: str) -> dict[str, Found]:
    out: dict[str, Found] = {}
    if kind.endswith("VehicleLocalPosition"):
        e = {f: np.array([float(getattr(x, f)) for x in m]) for f in ("eph", "epv", "evh", "evv")}
        for block, h, v, u in (("position", "eph", "epv", "m"), ("velocity", "evh", "evv", "m/s")):
            out[block] = Found(accuracy_enu(ekf_horizontal(e[h]), e[v]),
                               f"{topic} (px4_msgs VehicleLocalPosition {h}, {v}: EKF2's "
                               f"sqrt(P_NN + P_EE), sqrt(P_DD) [{u}]; diag({h}^2/2, {h}^2/2, "
                               f"{v}^2) in ENU)")
        return out
    pose_frame = int(m[0].pose_frame)
    vel_frame = int(m[0].velocity_frame)
    what = f"{topic} (px4_msgs VehicleOdometry"
    if pose_frame in (1, 2):
        out["position"] = Found(_given(enu_of_ned(diagonal(_arr(m, "position_variance")))),
                                f"{what} position_variance [m^2], pose_frame {pose_frame}; ENU)")
    var_v = diagonal(_arr(m, "velocity_variance"))
    if vel_frame in (1, 2):
        out["velocity"] = Found(_given(enu_of_ned(var_v)),
                                f"{what} velocity_variance [m^2/s^2], NED; ENU)")
    elif vel_frame == 3:
        R = _att(zup_from_ned_frd(_arr(m, "q")))
        out["velocity"] = Found(_given(rotated(R, flu_of_frd(var_v))),
                                f"{what} velocity_variance [m^2/s^2] in body FRD; R_WB Sigma "
                                "R_WB^T in W)")
    out["attitude"] = Found(_given(flu_of_frd(diagonal(_arr(m, "orientation_variance")))),
                            f"{what} orientation_variance [rad^2]: EKF2's getRotVarBody, about "
                            "the body's axes; FRD to FLU)", "body")
    return out


def _ros(kind: str, m: list[Any], topic: str) -> dict[str, Found]:
    out: dict[str, Found] = {}
    name = kind.replace("/msg/", "/")
    first, last = slice(0, 3), slice(3, 6)
    if kind in ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseWithCovarianceStamped"):
        pose = np.array([np.asarray(x.pose.covariance, dtype=float) for x in m])
        out["position"] = Found(_given(full_from_rows(pose, 6, first, first)),
                                f"{topic} ({name} pose.covariance [0:3, 0:3] [m^2], in "
                                "header.frame_id, W)")
        out["attitude"] = Found(_given(full_from_rows(pose, 6, last, last)),
                                f"{topic} ({name} pose.covariance [3:6, 3:6] [rad^2], about the "
                                "fixed axes of header.frame_id)", "world")
    if kind == "nav_msgs/msg/Odometry":
        twist = np.array([np.asarray(x.twist.covariance, dtype=float) for x in m])
        o = [x.pose.pose.orientation for x in m]
        R = _att(np.array([[q.w, q.x, q.y, q.z] for q in o]))
        out["velocity"] = Found(_given(rotated(R, full_from_rows(twist, 6, first, first))),
                                f"{topic} ({name} twist.covariance [0:3, 0:3] [m^2/s^2] in "
                                "child_frame_id; R_WB Sigma R_WB^T in W)")
        out["body_rate"] = Found(_given(full_from_rows(twist, 6, last, last)),
                                 f"{topic} ({name} twist.covariance [3:6, 3:6] [rad^2/s^2] in "
                                 "child_frame_id, B)")
    if kind == "sensor_msgs/msg/NavSatFix":
        cov = _given(full_from_rows(_arr(m, "position_covariance"), 3, first, first))
        ok = np.array([int(x.position_covariance_type) > 0 and int(x.status.status) >= 0
                       for x in m])
        cov[~ok] = np.nan
        out["position"] = Found(cov, f"{topic} ({name} position_covariance [m^2], ENU at the "
                                     "fix; position_covariance_type > 0, a fix)")
    if kind == "sensor_msgs/msg/Imu":
        for block, field, frame, what in (
                ("attitude", "orientation_covariance", "world", "[rad^2] about fixed axes"),
                ("body_rate", "angular_velocity_covariance", "", "[rad^2/s^2], its frame B")):
            raw = _arr(m, field)
            cov = _given(full_from_rows(raw, 3, first, first))
            cov[raw[:, 0] == -1.0] = np.nan
            out[block] = Found(cov, f"{topic} ({name} {field} {what}; -1: unknown)", frame)
    return out


def _stamps(kind: str, m: list[tuple[int, Any]]) -> np.ndarray:
    """(M,) each message's own stamp [ns] (0 where absent), as the replay reads it."""
    x = m[0][1]
    if kind.startswith(_PX4):
        return np.array([int(v.timestamp) * 1000 for _, v in m], dtype=np.int64)
    if hasattr(x, "header"):
        return np.array([int(v.header.stamp.sec) * 10**9 + int(v.header.stamp.nanosec)
                         for _, v in m], dtype=np.int64)
    return np.zeros(len(m), dtype=np.int64)


def _order(topics: list[str], kinds: dict[str, str], position_source: str) -> list[str]:
    """The topics in the order they are read: the series' own first.

    Then the vehicle's outputs before its inputs (rank), then by type in
    :data:`COVARIANCE_TYPES`' order (a full covariance before an accuracy).
    """
    types = list(COVARIANCE_TYPES)
    return sorted(topics, key=lambda t: (f"{t}: " not in position_source, rank(t),
                                         types.index(kinds[t]), t))


def bag_errors(path: str | os.PathLike[str], t: np.ndarray, clock: str, position_source: str,
               msg_dir: str | os.PathLike[str] | None) -> tuple[dict[str, Found], str]:
    """A bag's errors at times ``t`` (N,) [s] on the series' ``clock``.

    ``clock``: the series' (the messages' stamps, or the bag's receive times; "": stamps where
    every message has one); ``position_source``: the series' (its topics are read first).
    """
    shown = shown_path(path)
    reader = open_bag(path, shown)
    skipped = []
    try:
        conns = list(reader.connections)
        kinds = {c.topic: normal_type(c.msgtype) for c in conns}
        cands = _order(sorted({c.topic for c in conns if c.msgcount
                               and normal_type(c.msgtype) in COVARIANCE_TYPES}), kinds,
                       position_source)
        usable = []
        for topic in cands:  # a type without a definition: that topic is left out, said
            try:
                typestore_for(conns, [topic], msg_dir, shown)
                usable.append(topic)
            except InputFileError:
                skipped.append(topic)
        store = typestore_for(conns, usable, msg_dir, shown) if usable else None
        msgs = read_messages(reader, usable, store, shown) if usable else {}
    finally:
        reader.close()
    receive = clock.startswith("the bag's receive time")
    stamps_clock = clock.startswith("the messages' stamps")
    found: dict[str, Found] = {}
    for topic in usable:
        m = msgs[topic]
        if not m:
            continue
        kind = kinds[topic]
        own = _stamps(kind, m)
        use_stamps = not receive and (stamps_clock or bool((own > 0).all()))
        ns = own if use_stamps else np.array([int(s) for s, _ in m], dtype=np.int64)
        order = np.argsort(ns, kind="stable")
        keep = order[np.concatenate([[True], np.diff(ns[order]) > 0])]
        t_src = ns[keep].astype(float) * 1e-9
        blocks = (_px4 if kind.startswith(_PX4) else _ros)(kind, [x for _, x in m], topic)
        for block, f in blocks.items():
            if block in found:
                continue
            cov = resample(t_src, f.cov[keep], t)
            if np.isfinite(cov).all(axis=(1, 2)).any():
                found[block] = Found(cov, f.source, f.frame)
    note = f" (left out, their types undefined: {', '.join(skipped)})" if skipped else ""
    return found, _LOOKED + note
