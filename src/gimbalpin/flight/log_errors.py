"""The errors a flight log states of its own estimates, as input covariances (issue 21).

:func:`log_errors` reads what a flight log (its format by content, as
:func:`gimbalpin.flight.sources.read_flight` decides) states as the standard deviation or
covariance of the body's position, velocity, attitude and rates, and resamples it onto the
flight series' times. :meth:`LogErrors.at` gives sample i as an
:class:`~gimbalpin.uncertainty.inputs.InputErrors`: ``position`` [m] and ``velocity`` [m/s] in
W (east-north-up about the flight's origin), ``attitude`` [rad] on the tangent space
``attitude_frame`` says, ``body_rate`` [rad/s] in B (FLU). Covariances are SI (m^2, ...).

Only a stated standard deviation or (co)variance is read. Never read, being dimensionless:
ArduPilot's ``XKF4``/``NKF4``/``EKF4`` ``SV, SP, SH, SM, SVT`` (normalised innovation test
ratios, whatever their names: libraries/AP_NavEKF3/LogStructure.h calls them "Squared
Innovation Test Ratios"; Log_Write_XKF4 fills them from getVariances, the roots of the test
ratios), the MAVLink ``EKF_STATUS_REPORT`` ArduPilot fills from the same getVariances, and
``GPS_RAW_INT.eph``/``epv`` (HDOP, VDOP x 100).

PX4 ULog:

* ``vehicle_local_position`` ``eph, epv`` [m], ``evh, evv`` [m/s]: EKF2's
  ``Ekf::get_ekf_lpos_accuracy`` and ``get_ekf_vel_accuracy`` (src/modules/ekf2/EKF/
  ekf_helper.cpp) set ``eph = sqrt(P_NN + P_EE)`` (``P(7,7) + P(8,8)`` of the 24-state
  filter; ``P.trace<2>(State::pos.idx)`` of the error-state one; raised to the GNSS
  innovation's size after dead reckoning too long), ``epv = sqrt(P_DD)``, ``evh = sqrt(P_vN +
  P_vE)``, ``evv = sqrt(P_vD)``: the root of the horizontal covariance's trace, not a per-axis
  std. So position = diag(eph^2/2, eph^2/2, epv^2) in ENU (the trace kept and shared equally:
  the log gives the sum alone; the east-north correlation, unknown, 0); velocity likewise. On
  the shared v1.13 log eph^2 = P[7] + P[8] of ``estimator_states`` at the same timestamps.
* where the replay took a sample's horizontal from GPS (``FlightSeries.position_rows``
  ``"gps"``), the horizontal is the GPS's: ``vehicle_gps_position`` (else ``sensor_gps``)
  ``eph`` [m] and ``s_variance_m_s`` [m/s] (a std despite its name: SensorGps.msg "GPS speed
  accuracy estimate, (metres/sec)"), each the std of each horizontal axis as EKF2 fuses them
  (aid_sources/gnss/gps_control.cpp: ``pos_obs_var = (sq(pos_noise), sq(pos_noise))``,
  ``pos_noise = max(hacc, gps_pos_noise)``); the vertical stays the EKF's, as the replay's z.
* ``estimator_states`` ``covariances``, the diagonal of EKF2's P, laid out as the message's
  array sizes say (PX4 PR #22262, "EKF2: Error-State Kalman Filter"): as many as ``states``
  (24: q0..q3, vel, pos, ...) gives quaternion components' variances, which become a rotation
  vector's only through the full 4x4 block: no attitude. One fewer (24/23: v1.15; 25/24: with
  the terrain state): the first three are the rotation error's variances about N, E, D,
  ``Ekf::getRotVarNed`` returning them as stored (ekf_helper.cpp; the error a rotation in NED
  since PR #22927, "re-define the quaternion error as a small perturbation in the NED frame"):
  attitude diag(var_E, var_N, var_D), ``attitude_frame`` "world". Development builds between
  those two PRs held a body-frame error in the same layout, which the log does not tell
  apart. The instance read: ``estimator_selector_status.primary_instance`` at each time (0
  where not logged).

ArduPilot DataFlash (binary or text):

* ``XKV1`` ``V04..V06``, ``V07..V09``: EKF3's P diagonal, primary core (LogStructure.h: "EKF3
  State variances"; Log_Write_State_Variances writes ``P[i][i]``), velocity and position N, E,
  D (AP_NavEKF3_core.h ``state_elements``: quat 0..3, velocity 4..6, position 7..9) [m^2/s^2,
  m^2]: ENU by C Sigma C^T, C = R_ENU_NED, where the replay's positions are XKF1's.
  ``V00..V03`` are quaternion variances: no attitude.
* ``GPA`` ``HAcc, VAcc`` [m], ``SAcc`` [m/s] (older logs: ``UBX3`` ``hAcc, vAcc, sAcc``): the
  receiver's accuracies, each axis' std as EKF3 fuses them (AP_NavEKF3_PosVelFusion.cpp:
  ``R_OBS[3] = R_OBS[4] = sq(gpsPosAccuracy)``, ``R_OBS[0..2]`` of ``gpsSpdAccuracy``):
  diag(HAcc^2, HAcc^2, VAcc^2), SAcc^2 I. For a replay from GPS; for one from the EKF where
  the log has no XKV (the source says so: the receiver's, not the EKF's).

MAVLink telemetry log: ``ESTIMATOR_STATUS`` ``pos_horiz_accuracy, pos_vert_accuracy`` [m]
(PX4's estimator_status, filled by get_ekf_lpos_accuracy: eph, epv; read as eph, epv), else
``GPS_RAW_INT`` ``h_acc, v_acc`` [mm], ``vel_acc`` [mm/s] (MAVLink 2 extensions; 0 or absent:
not given; read as GPA's), on the vehicle's clock by their reception times
(:func:`gimbalpin.flight.tlog.unix_minus_log_time`, as the tlog reader places MOUNT_STATUS).

ROS 2 bag (the series' own pose topic first, then others as :mod:`.ros_topics` ranks them,
then by type in this order; a covariance all zero, or NaN, is not given):

* ``nav_msgs/Odometry``: ``pose.covariance`` (6x6 row-major: x, y, z and rotations about the
  fixed X, Y, Z axes of ``header.frame_id``, W): position [0:3, 0:3], attitude [3:6, 3:6]
  "world"; ``twist.covariance`` in ``child_frame_id`` (B): linear R_WB Sigma R_WB^T,
  angular the body rate's. ``PoseWithCovarianceStamped``: its pose's, likewise.
* px4_msgs ``VehicleOdometry``: ``position_variance`` (NED, or world FRD read as NED, as the
  replay does) in ENU; ``velocity_variance`` (NED: ENU; body FRD: R_WB diag R_WB^T);
  ``orientation_variance``, which EKF2 fills with ``getRotVarBody`` (diag(R^T Sigma_NED R)):
  the body-frame variances, ``attitude_frame`` "body" (FRD to FLU: the same diagonal).
  ``VehicleLocalPosition`` ``eph, epv, evh, evv``: as the ULog's.
* ``sensor_msgs/NavSatFix`` ``position_covariance`` (ENU [m^2] at the fix, row-major) where
  ``position_covariance_type`` > 0 and the status a fix; ``sensor_msgs/Imu``
  ``orientation_covariance`` (about fixed axes: "world"; element 0 of -1: unknown) and
  ``angular_velocity_covariance`` (its frame the body's, as the replay takes it).
* times on the series' clock: the messages' stamps, or the bag's receive times.

Resampling (:func:`gimbalpin.flight.log_errors_blocks.resample`): each element linear between
the two samples around a time; outside a source's samples, NaN (the log says nothing); a time
a message repeats keeps its first sample (said in the source). Times are float64 seconds on
the log's clock: on a Unix-time clock (a bag's) they resolve 2.4e-7 s.
Bounded as the readers are (the same file size and message limits; the arrays' memory checked
before they are made). A log with none of these is an InputFileError naming what was looked for.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..checks.costs import check_memory
from ..errors import InputFileError, InvalidInputError
from ..io.reading import shown_path
from ..uncertainty.inputs import InputErrors
from .log_errors_blocks import Found
from .log_errors_logs import dataflash_errors, tlog_errors, ulog_errors
from .log_errors_ros import bag_errors
from .series import FlightSeries
from .sources import detect_format, read_flight

__all__ = ["LOG_BLOCKS", "LogErrors", "log_errors"]

#: The blocks a log may give, in :data:`gimbalpin.uncertainty.inputs.BLOCKS` order.
LOG_BLOCKS = ("attitude", "position", "velocity", "body_rate")


@dataclass(frozen=True, eq=False)
class LogErrors:
    """A log's own errors on a series' times (module docstring).

    Attributes:
        t: (N,) times [s] from the series' start (``FlightSeries.t``).
        t0: the log's clock at t = 0 [s] (``FlightSeries.t0``).
        path: the log, as messages name it.
        position: (N, 3, 3) covariance of W_p_B [m^2] in W (ENU), or None (not logged).
        velocity: (N, 3, 3) covariance of W_v_B [m^2/s^2] in W, or None.
        attitude: (N, 3, 3) covariance of the attitude's rotation vector [rad^2] on the tangent
            space ``attitude_frame`` ("world": about W's east, north, up; "body": about B's
            axes), or None.
        body_rate: (N, 3, 3) covariance of B_omega_B [rad^2/s^2] in B (FLU), or None.
        attitude_frame: "world" or "body".
        source: block -> the message and fields read, and what they mean.

    A NaN sample: the log gives none there (outside its samples, or not logged).
    """

    t: np.ndarray
    t0: float
    path: str
    position: np.ndarray | None = None
    velocity: np.ndarray | None = None
    attitude: np.ndarray | None = None
    body_rate: np.ndarray | None = None
    attitude_frame: str = "world"
    source: dict[str, str] = field(default_factory=dict)

    @property
    def blocks(self) -> tuple[str, ...]:
        """The blocks the log gives, in :data:`LOG_BLOCKS` order."""
        return tuple(b for b in LOG_BLOCKS if getattr(self, b) is not None)

    def at(self, i: int, missing: str = "raise") -> InputErrors:
        """Sample ``i``'s errors: each block the log gives, in SI units.

        Args:
            i: the sample (an index into ``t``).
            missing: where a block has no finite covariance at ``i`` (NaN): "raise", or "omit"
                the block.

        Raises:
            InputFileError: a block with no covariance at ``i`` (``missing="raise"``), or one
                that is not a covariance (asymmetric, negative, too large), naming the log,
                the block's source and the sample's time.
        """
        if missing not in ("raise", "omit"):
            raise InvalidInputError("missing", "'raise' or 'omit'", repr(missing))
        n = len(self.t)
        if isinstance(i, bool) or not isinstance(i, int | np.integer) or not -n <= i < n:
            raise InvalidInputError("i", f"a sample index in 0..{n - 1}", repr(i))
        when = (f"t = {float(self.t[i]):.6f} s ({float(self.t0 + self.t[i]):.6f} s on the "
                "log's clock)")
        covs = {}
        for b in self.blocks:
            c = np.asarray(getattr(self, b)[i])
            if not np.isfinite(c).all():
                if missing == "omit":
                    continue
                raise InputFileError(self.path, f"{self.source[b]}: no {b} error at {when} "
                                                "(outside the log's samples, not logged, or "
                                                "logged as NaN or infinite there)")
            covs[b] = c
        try:
            return InputErrors(covs, self.attitude_frame)
        except InvalidInputError as exc:
            b = exc.field.split(".")[-1] if isinstance(getattr(exc, "field", None), str) else ""
            raise InputFileError(self.path, f"{self.source.get(b, 'the log')} at {when}: "
                                            f"{exc}") from None


def _times(path: Any, kind: str, t: Any, t0: float | None, options: dict[str, Any]
           ) -> tuple[np.ndarray, float, FlightSeries | None, bool]:
    """(times [s] from the start, the log's clock at 0, the series, whether t is its own)."""
    if t0 is not None and (t is None or isinstance(t, FlightSeries)):
        raise InvalidInputError("t0", "no t0 but with times t (a series has its own)", repr(t0))
    if isinstance(t, FlightSeries):
        return np.asarray(t.t, dtype=float), float(t.t0), t, True
    series = None
    if t is None or t0 is None:
        series = read_flight(path, format=kind, **options)
    if t is None:
        assert series is not None
        return np.asarray(series.t, dtype=float), float(series.t0), series, True
    times = np.asarray(t, dtype=float)
    if times.ndim != 1 or not times.size or not np.all(np.isfinite(times)):
        raise InvalidInputError("t", "(N,) finite times [s] from the series' start, N >= 1",
                                f"shape {times.shape}")
    start = float(t0) if t0 is not None else float(series.t0)  # type: ignore[union-attr]
    if not np.isfinite(start):
        raise InvalidInputError("t0", "a finite time [s] on the log's clock", repr(t0))
    return times, start, series, False


def log_errors(path: str | os.PathLike[str], t: Any = None, *, t0: float | None = None,
               format: str | None = None, **options: Any) -> LogErrors:  # noqa: A002
    """The errors the log states of its estimates, on a series' times (module docstring).

    Args:
        path: the flight log (ULog, DataFlash .bin/.log, MAVLink .tlog, ROS 2 bag).
        t: None: the times of ``read_flight(path, **options)``; a
            :class:`~gimbalpin.flight.series.FlightSeries` read from this log: its ``t``, ``t0``
            and per-sample position sources; or (N,) times [s] after ``t0`` (a PX4 log's
            horizontal then taken as the EKF's throughout).
        t0: with times ``t``: the log's clock [s] at t = 0 (a series' ``t0``; None: that of
            ``read_flight(path, **options)``).
        format: the format, as :func:`~gimbalpin.flight.sources.read_flight` takes it (None:
            by content).
        options: :func:`~gimbalpin.flight.sources.read_flight`'s (``rate``,
            ``allow_invalid``, ``instance``, ``system_id``, ``topics``, ``msg_dir``), for the
            series where it is read, and to choose the log's streams as the reader does.

    Returns:
        The :class:`LogErrors` (frames and units in its attributes).

    Raises:
        InputFileError: the log is unreadable, a states CSV (it states no errors), or states
            none of the errors read here (the message names the messages looked for).
        InvalidInputError: malformed ``t``, ``t0`` or options; arrays that would not fit in
            memory.
    """
    shown = shown_path(path)
    kind = detect_format(path) if format is None else format
    if kind == "csv":
        raise InputFileError(shown, "a states CSV states no errors of its own; give the flight "
                                    "log it came from")
    rel, start, series, own = _times(path, kind, t, t0, options)
    check_memory(len(rel) * 9 * 8 * 12, "t", f"the log's covariances at {len(rel)} times",
                 "fewer times (a lower --rate)")
    t_abs = rel + start
    rows = series.position_rows if own and series is not None else None
    source = series.position_source if series is not None else ""
    if kind == "ulog":
        found, looked = ulog_errors(path, t_abs, rows)
    elif kind in ("dataflash", "dataflash-text"):
        found, looked = dataflash_errors(path, t_abs, source, options.get("instance"))
    elif kind == "tlog":
        found, looked = tlog_errors(path, t_abs, options.get("system_id"))
    elif kind == "rosbag2":
        clock = series.clock if series is not None else ""
        found, looked = bag_errors(path, t_abs, clock, source, options.get("msg_dir"))
    else:
        raise InvalidInputError("format", "a flight log's format (ulog, dataflash, "
                                "dataflash-text, tlog, rosbag2)", repr(kind))
    found = {b: f for b, f in found.items() if np.isfinite(f.cov).all(axis=(1, 2)).any()}
    if not found:
        raise InputFileError(shown, f"states no errors gimbalpin reads: looked for {looked}")
    att: Found | None = found.get("attitude")
    return LogErrors(rel, start, shown, **{b: f.cov for b, f in found.items()},
                     attitude_frame=att.frame if att is not None else "world",
                     source={b: f.source for b, f in found.items()})
