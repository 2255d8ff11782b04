"""A track's per-sample CSV: the commands followed and every simulated gimbal's columns."""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .track_states import STRATEGIES, with_gimbal

if TYPE_CHECKING:
    from ..earth.geodetic import GeodeticOrigin
    from .track import TrackResult
    from .uncertain_track import TrackUncertainty

__all__ = ["camera_positions", "geodetic_track_columns", "simulation_columns",
           "write_track_csv"]

_GIMBAL = ("gimbal_yaw", "gimbal_pitch", "gimbal_yaw_rate", "gimbal_pitch_rate")
_ROLL = ("gimbal_roll", "gimbal_roll_rate")


def write_track_csv(path: str | os.PathLike[str], result: TrackResult,
                    origin: GeodeticOrigin | None = None,
                    uncertainty: TrackUncertainty | None = None) -> Path:
    """Write one row per sample, atomically (an empty cell for NaN).

    Columns: ``t`` [s]; ``x, y, z`` (W_p_B [m]); ``target_x, target_y, target_z`` [m]; ``command``
    (1 at a command's sample); ``command_gimbal_yaw``, ... (the command followed, state-file meaning
    [rad, rad/s]); per strategy ``S`` in :data:`STRATEGIES`: ``S_gimbal_yaw``, ``S_gimbal_pitch``
    [rad] (a 3-axis head's ``command_gimbal_roll``, ``command_gimbal_roll_rate`` and
    ``S_gimbal_roll`` too), ``S_pixel_u``, ``S_pixel_v``, ``S_pixel_error`` [px] (through the
    rig's lens; empty where it does not image the target: behind the camera, or outside the
    image beyond the lens's valid radius), ``S_behind_camera``, ``S_outside_image``,
    ``S_out_of_reach``, ``S_singular`` (1/0) of the ideal
    gimbal; with a limited gimbal (:func:`simulation_columns`), the same of it as ``S_limited_...``,
    with its rates ``S_limited_gimbal_yaw_rate``, ... [rad/s] and per axis role ``R``
    ``S_limited_R_rate_limited_s``, ``S_limited_R_acceleration_limited_s``: the time of the interval
    since the previous sample it was saturated so [s]; ``log_time``: the sample's time on the
    source's own clock [s] (a log's; a CSV's ``t``); with W's ``origin``, then the target's
    and the camera's geodetic positions (:func:`geodetic_track_columns`); with the commands'
    ``uncertainty`` (:mod:`.uncertain_track`), its columns ``command_pixel_u_std``, ...,
    ``command_gimbal_yaw_std``, ... (:meth:`~.uncertain_track.TrackUncertainty.columns`) on
    the command rows, empty on the others and where a command's could not be computed.
    """
    from ..io.writing import atomic_write

    s, of = result.series, result.command_of_sample
    is_cmd = np.zeros(len(s.t))
    is_cmd[result.commands.index] = 1.0
    cols: dict[str, np.ndarray] = {"t": s.t}
    for i, name in enumerate("xyz"):
        cols[name] = s.states.p_b_w[:, i]
    for i, name in enumerate("xyz"):
        cols[f"target_{name}"] = result.target_w[:, i]
    cols["command"] = is_cmd
    for key in _GIMBAL + _ROLL:  # (a 3-axis head's roll: its commands have it)
        if getattr(result.commands, key, None) is not None:
            cols[f"command_{key}"] = getattr(result.commands, key)[of]
    cols.update(simulation_columns(result)[0])
    cols["log_time"] = s.log_time  # the source's own clock [s]
    if origin is not None:
        cols.update(geodetic_track_columns(result, origin))
    if uncertainty is not None:
        cols.update(uncertainty.columns(len(s.t))[0])
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(cols))
    table = np.column_stack([np.asarray(c, dtype=float) for c in cols.values()])
    for row in table:
        w.writerow([repr(float(x)) if math.isfinite(x) else "" for x in row])
    atomic_write(path, buf.getvalue())
    return Path(path)


def simulation_columns(result: TrackResult) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The per-sample CSV's columns of every simulated gimbal (:func:`write_track_csv`).

    Returns:
        (name -> (N,) values, name -> (N,) bool: where the value is NaN by design, a target the
        lens does not image: behind the camera, or beyond its valid radius).
    """
    cols: dict[str, np.ndarray] = {}
    undefined: dict[str, np.ndarray] = {}
    gimbals = [(name, getattr(result, name)) for name in STRATEGIES]
    gimbals += [(f"{n}_limited", sim) for n, sim in (result.limited or {}).items()]
    for p, sim in gimbals:
        cols.update({f"{p}_gimbal_yaw": sim.gimbal_yaw, f"{p}_gimbal_pitch": sim.gimbal_pitch})
        if sim.gimbal_roll is not None:
            cols[f"{p}_gimbal_roll"] = sim.gimbal_roll
        if sim.axes is not None:
            cols.update({f"{p}_{r}_rate": a.rate for r, a in sim.axes.items()})
        cols.update({f"{p}_pixel_u": sim.pixel[:, 0], f"{p}_pixel_v": sim.pixel[:, 1],
                     f"{p}_pixel_error": sim.pixel_error, f"{p}_behind_camera": sim.behind,
                     f"{p}_outside_image": sim.outside, f"{p}_out_of_reach": sim.out_of_reach,
                     f"{p}_singular": sim.singular})
        unseen = sim.behind if sim.beyond is None else sim.behind | sim.beyond
        undefined.update({f"{p}_{c}": unseen for c in ("pixel_u", "pixel_v", "pixel_error")})
        for r, a in (sim.axes or {}).items():
            cols[f"{p}_{r}_rate_limited_s"] = a.rate_limited
            cols[f"{p}_{r}_acceleration_limited_s"] = a.acceleration_limited
    return cols, undefined


def camera_positions(result: TrackResult) -> np.ndarray:
    """(N, 3) W_p_O [m]: the camera's (the optical frame's origin) at each sample, in W.

    With the reported feed-forward gimbal's angles (:meth:`TrackResult.reported`: the limited
    gimbal's where there is one, else the ideal's; clamped as it was), one pass of the batch
    path.
    """
    from ..motion.batch import batch_motion

    sim = result.reported("feedforward")
    roll = () if sim.gimbal_roll is None else (sim.gimbal_roll, 0.0)
    batch = with_gimbal(result.series.states, None, sim.gimbal_yaw, sim.gimbal_pitch, 0.0, 0.0,
                        *roll, joints=result.commands.head_joints is not None)
    motion = batch_motion(result.commands.rig, batch, frames=("optical",), limits="ignore")
    return np.asarray(motion.optical.p_f_w, dtype=float)


def geodetic_track_columns(result: TrackResult, origin: GeodeticOrigin) -> dict[str, np.ndarray]:
    """The target's and the camera's WGS-84 positions at each sample, (N,) columns.

    ``target_latitude``, ``target_longitude`` [deg], ``target_altitude_amsl`` (or
    ``target_altitude_ellipsoid``: the origin's datum, :func:`~gimbalpin.flight.series.
    geodetic_columns`) [m], and the same ``camera_...`` of :func:`camera_positions`; from W
    about ``origin`` by :func:`gimbalpin.earth.geodetic.geodetic_from_enu`.
    """
    from ..earth.geodetic import geodetic_from_enu
    from .series import geodetic_columns

    names = geodetic_columns(origin.datum)
    cols: dict[str, np.ndarray] = {}
    for who, p_w in (("target", result.target_w), ("camera", camera_positions(result))):
        g = geodetic_from_enu(p_w, origin)
        cols.update({f"{who}_{n}": g[:, i] for i, n in enumerate(names)})
    return cols
