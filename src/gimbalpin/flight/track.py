"""Tracking a world target along a flight: gimbal commands, and an ideal gimbal following them.

From a flight series (a PX4 log: :func:`~gimbalpin.flight.replay.read_px4_log`, or a states
CSV: :func:`~gimbalpin.flight.replay.read_states_csv`; their gimbal columns are ignored) and a
target W_p_t(t) = W_p_t(0) + W_v_t t (W, [m], [m/s]; t from the series' start):

* **Commands** at ``command_rate`` [Hz]: at the first sample of each command period
  (t_k = the first sample time with floor(t rate) past the previous one), the aim
  (:func:`gimbalpin.sensor.aim.aim`: angles and feed-forward rates, the solution nearest
  the previous command) for that sample's state and the target then (all K at once over arrays,
  :mod:`.track_commands`, equal to a loop of single aims). A target beyond the joint limits is
  clamped to them (rates zero) and its command counted as out of reach; where the aim is
  singular (the target along the yaw axis) or the target beyond the gimbal's axes, the previous
  command is held (rates zero) and counted as singular.
* **An ideal gimbal** following the commands in the rig's stabilizer mode (the gimbal fields in
  the state file's meaning, so in lock mode the held heading holds): (a) ``angles_only``, the
  command's angles held until the next (what ROI modes do), rates zero; (b) ``feedforward``,
  the command's angles plus its rates integrated, angle_k + rate_k (t - t_k). Joint angles past
  the limits are clamped (the joint's rate is left as commanded: it does not enter the pixel).
* **Pixel error**: the target's distance from the principal point [px] at every sample (the
  batch path, :func:`gimbalpin.batch_motion`, and the existing projection). Samples where it is
  out of reach (a clamped command or joint), singular, behind the camera or outside the image
  are counted apart and never enter the statistics (median, 95th percentile with numpy's
  linear interpolation, maximum).
"""

from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..checks.values import as_scalar, as_vector
from ..errors import GimbalpinError, InvalidInputError
from ..motion.batch import batch_motion
from ..motion.optics import project
from ..motion.points import point_position
from .series import name_the_row
from .track_commands import track_commands
from .track_states import Commands, verify_commands, with_gimbal

if TYPE_CHECKING:
    from ..model.camera import Intrinsics
    from ..motion.engine import Rig
    from .mavlink_command import GimbalCommand
    from .replay import FlightSeries

__all__ = ["STRATEGIES", "Commands", "Simulation", "TrackResult", "track_flight",
           "write_track_csv"]

#: The two ways an ideal gimbal follows the commands (module docstring).
STRATEGIES = ("angles_only", "feedforward")
_GIMBAL = ("gimbal_yaw", "gimbal_pitch", "gimbal_yaw_rate", "gimbal_pitch_rate")


@dataclass(frozen=True, eq=False)
class Simulation:
    """An ideal gimbal following the commands one way, at every sample (arrays (N,)).

    Attributes:
        gimbal_yaw, gimbal_pitch, gimbal_yaw_rate, gimbal_pitch_rate: its state [rad, rad/s].
        pixel: (N, 2) the target's pixel (u, v) [px] (NaN behind the camera).
        pixel_error: its distance from the principal point [px].
        behind, outside, out_of_reach, singular: the excluded samples' reasons (bool).
    """

    gimbal_yaw: np.ndarray
    gimbal_pitch: np.ndarray
    gimbal_yaw_rate: np.ndarray
    gimbal_pitch_rate: np.ndarray
    pixel: np.ndarray
    pixel_error: np.ndarray
    behind: np.ndarray
    outside: np.ndarray
    out_of_reach: np.ndarray
    singular: np.ndarray

    @property
    def valid(self) -> np.ndarray:
        """(N,) the samples that enter the statistics."""
        return ~(self.behind | self.outside | self.out_of_reach | self.singular)

    def stats(self) -> dict[str, float] | None:
        """{"median", "p95", "max"} of the valid samples' pixel error [px], None if none."""
        e = self.pixel_error[self.valid]
        if e.size == 0:
            return None
        return {"median": float(np.median(e)), "p95": float(np.percentile(e, 95)),
                "max": float(np.max(e))}

    def excluded(self) -> dict[str, int]:
        """How many samples each reason excludes (a sample counts once, in this order)."""
        left = np.ones(len(self.pixel_error), dtype=bool)
        out = {}
        for name, mask in (("out_of_reach", self.out_of_reach), ("singular", self.singular),
                           ("behind_camera", self.behind), ("outside_image", self.outside)):
            out[name] = int(np.sum(mask & left))
            left &= ~mask
        return out


@dataclass(frozen=True, eq=False)
class TrackResult:
    """A tracked flight (module docstring).

    Attributes:
        series: the flight; target_w: (N, 3) the target at each sample [m];
        target_velocity_w: (3,) [m/s]; command_rate: [Hz]; commands: the :class:`Commands`;
        command_of_sample: (N,) the command each sample follows; intrinsics: the camera.
        angles_only, feedforward: the two :class:`Simulation`.
    """

    series: FlightSeries
    target_w: np.ndarray
    target_velocity_w: np.ndarray
    command_rate: float
    commands: Commands
    command_of_sample: np.ndarray
    intrinsics: Intrinsics
    angles_only: Simulation
    feedforward: Simulation

    def summary(self) -> dict[str, Any]:
        """What ``gimbalpin track --json`` prints."""
        sims = {name: getattr(self, name) for name in STRATEGIES}
        return {
            "samples": len(self.series.t), "commands": len(self.commands),
            "pixel_error": {name: s.stats() for name, s in sims.items()},
            "excluded": {name: s.excluded() for name, s in sims.items()},
            "out_of_reach_commands": int(np.sum(self.commands.out_of_reach)),
            "singular_commands": int(np.sum(self.commands.singular)),
            "command_rate": self.command_rate,
            "target": {"position": self.target_w[0].tolist(),
                       "velocity": self.target_velocity_w.tolist()},
            "units": "pixel_error: the target's distance from the principal point [px]; "
                     "command_rate [Hz]; target in W [m, m/s] at the series' start",
        }

    def __repr__(self) -> str:
        return (f"TrackResult(samples={len(self.series.t)}, commands={len(self.commands)}, "
                f"command_rate={self.command_rate:g} Hz)")

    def mavlink_commands(self, frame: str = "vehicle") -> list[GimbalCommand]:
        """Each command as a ``GIMBAL_MANAGER_SET_ATTITUDE`` (NaN rates where singular)."""
        from .mavlink_command import gimbal_command

        return [gimbal_command(m, frame, at_singularity="nan") for m in self.commands.motions]


def _command_samples(t: np.ndarray, rate: float) -> np.ndarray:
    tick = np.floor((t - t[0]) * rate + 1e-9)
    return np.flatnonzero(np.concatenate([[True], tick[1:] > tick[:-1]]))


def track_flight(rig: Rig, series: FlightSeries, target_w: Any, target_velocity_w: Any = None,
                 command_rate: float = 10.0) -> TrackResult:
    """Commands and both simulations along a flight (module docstring).

    Args:
        rig: the rig (its mode, limits and camera).
        series: the flight (its gimbal columns are ignored).
        target_w: (3,) the target W_p_t at the series' start [m].
        target_velocity_w: (3,) its constant velocity in W [m/s]; None: static.
        command_rate: commands per second [Hz].

    Returns:
        A :class:`TrackResult`.

    Raises:
        InvalidInputError: a malformed target or rate.
        SingularityError: the stabilizer's singularity at a sample.
    """
    p0 = as_vector(target_w, "target.position")
    v = np.zeros(3) if target_velocity_w is None else as_vector(target_velocity_w,
                                                                "target.velocity")
    rate = as_scalar(command_rate, "command_rate")
    if not rate > 0:
        raise InvalidInputError("command_rate", "a positive rate [Hz]", repr(command_rate))
    t = np.asarray(series.t, dtype=float)
    targets = p0 + t[:, None] * v
    commands = track_commands(rig, series, targets, v, _command_samples(t, rate), verify=False)
    of = np.searchsorted(commands.index, np.arange(len(t)), side="right") - 1
    dt = t - commands.t[of]
    cmd = {k: getattr(commands, k)[of] for k in _GIMBAL}
    zero = np.zeros(len(t))
    fields = {
        "angles_only": (cmd["gimbal_yaw"], cmd["gimbal_pitch"], zero, zero),
        "feedforward": (cmd["gimbal_yaw"] + cmd["gimbal_yaw_rate"] * dt,
                        cmd["gimbal_pitch"] + cmd["gimbal_pitch_rate"] * dt,
                        cmd["gimbal_yaw_rate"], cmd["gimbal_pitch_rate"]),
    }
    k = rig.intrinsics
    sims, optical = {}, {}
    for name, f in fields.items():
        sims[name], optical[name] = _simulate(rig, series, f, targets,
                                              commands.out_of_reach[of], commands.singular[of], k)
    # the feedforward gimbal at a command's sample is the commanded state: the aims' check
    verify_commands(commands, optical["feedforward"], commands.index, targets[commands.index],
                    v)
    return TrackResult(series=series, target_w=targets, target_velocity_w=v, command_rate=rate,
                       commands=commands, command_of_sample=of, intrinsics=k, **sims)


def _simulate(rig: Rig, series: FlightSeries, fields: tuple[np.ndarray, ...],
              targets: np.ndarray, out_of_reach: np.ndarray, singular: np.ndarray,
              k: Intrinsics) -> tuple[Simulation, Any]:
    """One strategy's gimbal at every sample, clamped to the limits, its pixel error, and O.

    Returns (the :class:`Simulation`, the batch path's O at every sample). The limits are the
    configuration core's ``"clamp"`` policy where the rig enforces them (the joints' angles
    clipped, which ones reported), else ignored.
    """
    states = series.states
    yaw, pitch, yaw_rate, pitch_rate = fields
    batch = with_gimbal(states, None, yaw, pitch, yaw_rate, pitch_rate)
    policy = "clamp" if rig.settings.enforce_limits else "ignore"
    try:
        motion = batch_motion(rig, batch, frames=("camera", "optical"), limits=policy)
    except GimbalpinError as exc:  # name the CSV line or the log's sample, not the index
        raise name_the_row(series, exc) from None
    conf = motion.configuration
    clamped = conf.any_clamped
    if clamped.any():  # the state-file angles of the clipped joints
        solver = rig.engine.solver
        yaw = np.where(clamped, solver.yaw_for_joint(batch, conf.angles["gimbal_yaw"]), yaw)
        pitch = np.where(clamped, conf.angles["gimbal_pitch"], pitch)
    P = point_position(motion, targets, "optical")
    uv, _ = project(k, P)
    err = np.hypot(uv[:, 0] - k.cx, uv[:, 1] - k.cy)
    behind = P[:, 2] <= 0
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < k.width) & (uv[:, 1] >= 0) & (uv[:, 1] < k.height)
    return Simulation(gimbal_yaw=np.asarray(yaw, dtype=float), gimbal_pitch=np.asarray(pitch),
                      gimbal_yaw_rate=np.asarray(yaw_rate), gimbal_pitch_rate=pitch_rate,
                      pixel=uv, pixel_error=err, behind=behind, outside=~behind & ~inside,
                      out_of_reach=out_of_reach | clamped, singular=singular), motion.optical


def write_track_csv(path: str | os.PathLike[str], result: TrackResult) -> Path:
    """Write one row per sample, atomically (an empty cell for NaN).

    Columns: ``t`` [s]; ``x, y, z`` (W_p_B [m]); ``target_x, target_y, target_z`` [m];
    ``command`` (1 at a command's sample); ``command_gimbal_yaw``, ... (the command followed,
    state-file meaning [rad, rad/s]); per strategy ``S`` in :data:`STRATEGIES`:
    ``S_gimbal_yaw``, ``S_gimbal_pitch`` [rad], ``S_pixel_u``, ``S_pixel_v``, ``S_pixel_error``
    [px], ``S_behind_camera``, ``S_outside_image``, ``S_out_of_reach``, ``S_singular`` (1/0);
    ``log_time``: the sample's time on the source's own clock [s] (a log's; a CSV's ``t``).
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
    for key in _GIMBAL:
        cols[f"command_{key}"] = getattr(result.commands, key)[of]
    for name in STRATEGIES:
        sim: Simulation = getattr(result, name)
        cols.update({f"{name}_gimbal_yaw": sim.gimbal_yaw, f"{name}_gimbal_pitch":
                     sim.gimbal_pitch, f"{name}_pixel_u": sim.pixel[:, 0],
                     f"{name}_pixel_v": sim.pixel[:, 1], f"{name}_pixel_error": sim.pixel_error,
                     f"{name}_behind_camera": sim.behind, f"{name}_outside_image": sim.outside,
                     f"{name}_out_of_reach": sim.out_of_reach, f"{name}_singular": sim.singular})
    cols["log_time"] = s.log_time  # the source's own clock [s]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(cols))
    table = np.column_stack([np.asarray(c, dtype=float) for c in cols.values()])
    for row in table:
        w.writerow([repr(float(x)) if math.isfinite(x) else "" for x in row])
    atomic_write(path, buf.getvalue())
    return Path(path)
