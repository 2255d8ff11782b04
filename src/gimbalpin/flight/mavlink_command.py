"""The command a gimbal takes: MAVLink ``GIMBAL_MANAGER_SET_ATTITUDE`` (message 282).

Built from the camera's attitude itself (so that rig geometry, a mount rotation and every
stabilizer mode come out right), never from the gimbal angles:

* **q** = [w, x, y, z] (w >= 0) of the camera's FRD frame F (x along the optical axis, y right,
  z down: F's axes are O's z, x, y) relative to

  - ``"vehicle"``: the vehicle's level heading frame H, north-east-down turned by the vehicle's
    heading psi about down (flags ``ROLL_LOCK | PITCH_LOCK | YAW_IN_VEHICLE_FRAME`` = 44), or
  - ``"earth"``: north-east-down (flags ``ROLL_LOCK | PITCH_LOCK | YAW_LOCK |
    YAW_IN_EARTH_FRAME`` = 92),

  i.e. R_NED_F = R_ENU_NED R_WO R_OF and R_HF = Rz(psi)^T R_NED_F, any roll a mount gives kept.
  psi is the nose's heading, clockwise from north (:func:`gimbalpin.flight.mavlink.heading_ned_of`).
* **angular_velocity** = the rates [rad/s] of that attitude's roll, pitch and yaw (ZYX Euler
  angles, R = Rz(yaw) Ry(pitch) Rx(roll): pitch up and yaw right positive), which PX4's gimbal
  module integrates into its Euler setpoint between messages. From the optical frame's angular
  velocity omega_O (W axes): relative to H it is omega_O - psi_dot e_down, then
  :func:`gimbalpin.euler.rpy_rates_from_body_rates` in F's axes; in the earth frame the yaw rate
  includes the vehicle's turn. The Euler rates are singular where the camera looks straight
  down or up (|cos(pitch)| < ``EULER_SINGULARITY_TOL`` = 1e-6): a
  :class:`~gimbalpin.errors.SingularityError`, or NaN (MAVLink's "ignore") with ``nan``.
* **Rate limits**: given the rig, a command whose gimbal joint rates (the motion's, at the
  joints' velocity indices) exceed the rig's limits
  (:func:`gimbalpin.sensor.rate_limits.gimbal_rate_limits`) never carries them: its
  angular_velocity is NaN, MAVLink's "ignore" (the gimbal then follows the attitude alone,
  as ROI modes do), announced by a :class:`~gimbalpin.errors.GimbalRateWarning`
  (one line) and ``rates_within_limits`` False. NaN rather than clamped: a clamped Euler rate
  would feed forward a motion the aim does not ask for. On a 3-axis head the command's Euler
  rates themselves are checked too (against the fastest joint's limit): near 90 deg of
  camera pitch they grow while the joints turn slowly.

For the bundled rig in follow mode this is (yaw, pitch) = (-alpha, -beta), as
:func:`gimbalpin.flight.mavlink.reported_from_gimbal` reports it. Encoding uses pymavlink (the
``mavlink`` extra: ``pip install "gimbalpin[mavlink]"``); MAVLink's fields are float32.
A telemetry log (.tlog, :func:`write_tlog`) is each MAVLink 2 packet after its 64-bit
big-endian timestamp [us since the Unix epoch], as ground stations save them: the commands and,
as a live component sends them, a ``HEARTBEAT`` every second (:data:`HEARTBEAT_PERIOD_S`) from
the same sender, one sequence number per packet (0..255, wrapping), no signature.
The sender is the gimbal-pointing computer: by default system 1 (the vehicle's), component 191
(``MAV_COMP_ID_ONBOARD_COMPUTER``), its heartbeat ``MAV_TYPE_ONBOARD_CONTROLLER`` (18),
``MAV_AUTOPILOT_INVALID`` (8: not an autopilot), base and custom mode 0, ``MAV_STATE_ACTIVE``;
the target the gimbal manager on the autopilot, system 1 component 1.
``pymavlink.mavutil.mavlink_connection(path)`` with MAVLink 2 selected (``MAVLINK20=1``; message
282 does not exist in MAVLink 1) reads it back, and so does ``mavlogdump.py`` (CRCs checked).
"""

from __future__ import annotations

import contextlib
import math
import os
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..conventions import R_ENU_NED
from ..errors import InputFileError, InvalidInputError, MissingDependencyError, SingularityError
from ..euler import rpy_rates_from_body_rates
from ..rotations import quaternion_xyzw, rpy_from_matrix, wxyz
from ..sensor.rate_limits import gimbal_rate_limits, gimbal_roles, warn_rates, within_limits
from .mavlink import heading_ned_of

if TYPE_CHECKING:
    from ..motion.engine import Rig
    from ..motion.kinematics import CameraMotion

__all__ = [
    "FLAGS",
    "GIMBAL_MANAGER_FLAGS_PITCH_LOCK",
    "GIMBAL_MANAGER_FLAGS_ROLL_LOCK",
    "GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME",
    "GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME",
    "GIMBAL_MANAGER_FLAGS_YAW_LOCK",
    "HEADING_SINGULARITY_TOL",
    "HEARTBEAT",
    "HEARTBEAT_PERIOD_S",
    "MSG_ID_GIMBAL_MANAGER_SET_ATTITUDE",
    "R_OF",
    "SOURCE_COMPONENT",
    "SOURCE_SYSTEM",
    "GimbalCommand",
    "decode_set_attitude",
    "encode_heartbeat",
    "encode_set_attitude",
    "gimbal_command",
    "heartbeat_times",
    "write_tlog",
]

MSG_ID_GIMBAL_MANAGER_SET_ATTITUDE = 282
GIMBAL_MANAGER_FLAGS_ROLL_LOCK = 4
GIMBAL_MANAGER_FLAGS_PITCH_LOCK = 8
GIMBAL_MANAGER_FLAGS_YAW_LOCK = 16
GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME = 32
GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME = 64
#: frame -> the flags of a command in it (module docstring).
FLAGS = {
    "vehicle": (GIMBAL_MANAGER_FLAGS_ROLL_LOCK | GIMBAL_MANAGER_FLAGS_PITCH_LOCK
                | GIMBAL_MANAGER_FLAGS_YAW_IN_VEHICLE_FRAME),
    "earth": (GIMBAL_MANAGER_FLAGS_ROLL_LOCK | GIMBAL_MANAGER_FLAGS_PITCH_LOCK
              | GIMBAL_MANAGER_FLAGS_YAW_LOCK | GIMBAL_MANAGER_FLAGS_YAW_IN_EARTH_FRAME),
}
#: The camera's FRD frame F in O: x_F = z_O, y_F = x_O, z_F = y_O (p_O = R_OF p_F).
R_OF = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
R_OF.setflags(write=False)
#: The sender's default ids: the vehicle's system, ``MAV_COMP_ID_ONBOARD_COMPUTER``.
SOURCE_SYSTEM, SOURCE_COMPONENT = 1, 191
#: The HEARTBEAT's fields (module docstring): MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID,
#: base_mode, custom_mode, MAV_STATE_ACTIVE.
HEARTBEAT = {"type": 18, "autopilot": 8, "base_mode": 0, "custom_mode": 0, "system_status": 4}
#: Seconds between two heartbeats (MAVLink's 1 Hz).
HEARTBEAT_PERIOD_S = 1.0
#: Smallest accepted horizontal part of the vehicle's nose (its heading is undefined below).
HEADING_SINGULARITY_TOL = 1e-6


@dataclass(frozen=True)
class GimbalCommand:
    """One ``GIMBAL_MANAGER_SET_ATTITUDE`` (module docstring).

    Attributes:
        q: (4,) [w, x, y, z], w >= 0: the camera's FRD frame in H (vehicle) or NED (earth).
        angular_velocity: (3,) [roll, pitch, yaw] rates of that attitude [rad/s] (NaN: ignore).
        flags: the MAVLink gimbal manager flags.
        frame: ``"vehicle"`` or ``"earth"``.
        rates_within_limits: False where the gimbal's joint rates were beyond the rig's limits
            (``angular_velocity`` is then NaN); True also where no rig was given to check.
    """

    q: np.ndarray
    angular_velocity: np.ndarray
    flags: int
    frame: str
    rates_within_limits: bool = True

    def as_dict(self) -> dict[str, Any]:
        """JSON form: {"q", "angular_velocity" (None for NaN), "flags", "frame"}."""
        return {"q": self.q.tolist(),
                "angular_velocity": [None if math.isnan(x) else float(x)
                                     for x in self.angular_velocity],
                "flags": int(self.flags), "frame": self.frame}


def gimbal_command(motion: CameraMotion, frame: str = "vehicle",
                   at_singularity: str = "raise", *, rig: Rig | None = None,
                   warn: bool = True) -> GimbalCommand:
    """The ``GIMBAL_MANAGER_SET_ATTITUDE`` that holds the camera as ``motion`` has it.

    Args:
        motion: the reference path's motion of the aimed state (``aim(...).motion``): its
            optical frame's attitude R_WO and angular velocity omega_O (W axes), and the body's
            R_WB and angular velocity (for the vehicle's heading and its rate).
        frame: ``"vehicle"`` (yaw from the vehicle's heading) or ``"earth"`` (from north).
        at_singularity: ``"raise"`` or ``"nan"`` (NaN angular velocity where its Euler rates are
            singular: the camera straight down or up).
        rig: the rig of ``motion``: its gimbal joint rates checked against the rig's rate
            limits (beyond them: NaN angular velocity, module docstring); None: unchecked.
        warn: the :class:`~gimbalpin.errors.GimbalRateWarning` of rates beyond the
            limits (False: the caller announces them; the NaN rates and the field stay).

    Raises:
        SingularityError: the Euler rates at the camera's pitch +-90 deg (with ``"raise"``), or
            the vehicle's heading undefined (its nose vertical).
    """
    if frame not in FLAGS:
        raise InvalidInputError("frame", "'vehicle' or 'earth'", repr(frame))
    if at_singularity not in ("raise", "nan"):
        raise InvalidInputError("at_singularity", "'raise' or 'nan'", repr(at_singularity))
    R_ned_f = R_ENU_NED @ motion.optical.R_wf @ R_OF
    omega_ned = R_ENU_NED @ motion.optical.omega_f_w
    if frame == "vehicle":
        nose = motion.body.R_wf[:, 0]  # (east, north, up) in W
        h2 = float(nose[0] ** 2 + nose[1] ** 2)
        if h2 < HEADING_SINGULARITY_TOL ** 2:
            raise SingularityError("the vehicle's heading", math.sqrt(h2),
                                   HEADING_SINGULARITY_TOL, "the vehicle's nose points straight "
                                   "up or down; use the earth frame")
        nose_dot = np.cross(motion.body.omega_f_w, nose)
        psi_dot = (nose[1] * nose_dot[0] - nose[0] * nose_dot[1]) / h2
        psi = heading_ned_of(motion.body.R_wf)
        c, s = math.cos(psi), math.sin(psi)
        R_ned_h = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        R_xf = R_ned_h.T @ R_ned_f
        omega_ned = omega_ned - np.array([0.0, 0.0, psi_dot])
    else:
        R_xf = R_ned_f
    q = wxyz(quaternion_xyzw(R_xf))
    q = -q if q[0] < 0 else q
    rpy = rpy_from_matrix(R_xf)
    try:
        rates = rpy_rates_from_body_rates(rpy, R_ned_f.T @ omega_ned)
    except SingularityError:
        if at_singularity == "raise":
            raise
        rates = np.full(3, math.nan)
    ok = True
    if rig is not None:
        v = np.asarray(motion.v, dtype=float)
        joint = tuple(float(v[rig.joints[role].idx_v]) for role in gimbal_roles(rig))
        limits = gimbal_rate_limits(rig)
        ok = joints_ok = within_limits(joint, limits)
        if ok and rig.head == "3-axis" and np.all(np.isfinite(rates)):
            # a head's Euler rates are not its joints' (they grow as the camera nears 90 deg
            # of pitch while the joints turn slowly): neither may exceed the fastest joint
            ok = within_limits(tuple(float(r) for r in rates), (max(limits),) * 3)
        if not ok:
            euler = "" if not joints_ok else (
                "; its Euler rates (roll, pitch, yaw) " + ", ".join(f"{r:.4g}" for r in rates)
                + " rad/s exceed the fastest joint's limit")
            rates = np.full(3, math.nan)
            if warn:
                warn_rates("the MAVLink command", joint, limits, f"{euler}: its angular_velocity "
                           "is NaN (MAVLink's 'ignore': the gimbal follows the attitude alone)")
    return GimbalCommand(q=q, angular_velocity=np.asarray(rates, dtype=float),
                         flags=FLAGS[frame], frame=frame, rates_within_limits=ok)


def _mavlink2() -> Any:
    try:
        from pymavlink.dialects.v20 import common
    except ImportError:
        raise MissingDependencyError("MAVLink commands", "pymavlink", "mavlink") from None
    return common


_ID_NAMES = ("target_system", "target_component", "gimbal_device_id", "source_system",
             "source_component", "sequence")


#: A sender's ids are 1..255 (0 addresses every system or component: a target only).
_SENDER = ("source_system", "source_component")


def _ids(*values: int, names: tuple[str, ...] = _ID_NAMES) -> None:
    for name, x in zip(names, values, strict=False):
        low = 1 if name in _SENDER else 0
        if not (isinstance(x, int) and not isinstance(x, bool) and low <= x <= 255):
            raise InvalidInputError(name, f"an integer {low}..255", repr(x))


def encode_set_attitude(command: GimbalCommand, target_system: int = 1,
                        target_component: int = 1, gimbal_device_id: int = 0,
                        source_system: int = SOURCE_SYSTEM,
                        source_component: int = SOURCE_COMPONENT, sequence: int = 0) -> bytes:
    """One MAVLink 2 packet of the command (pymavlink, the common dialect).

    Args:
        command: the command.
        target_system: the gimbal manager's system id (default the autopilot's, 1).
        target_component: its component id (default 1).
        gimbal_device_id: 0 for every gimbal of the manager.
        source_system: the sender's system id (default the vehicle's, 1).
        source_component: the sender's component id (default 191, an onboard computer).
        sequence: the packet's sequence number (0..255).

    Raises:
        MissingDependencyError: pymavlink is not installed (the ``mavlink`` extra).
    """
    common = _mavlink2()
    _ids(target_system, target_component, gimbal_device_id, source_system, source_component,
         sequence)
    mav = common.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
    mav.seq = sequence
    msg = mav.gimbal_manager_set_attitude_encode(
        target_system, target_component, int(command.flags), gimbal_device_id,
        [float(x) for x in command.q], *(float(x) for x in command.angular_velocity))
    return bytes(msg.pack(mav))


def encode_heartbeat(source_system: int = SOURCE_SYSTEM,
                     source_component: int = SOURCE_COMPONENT, sequence: int = 0) -> bytes:
    """One MAVLink 2 ``HEARTBEAT`` packet of the sender (fields :data:`HEARTBEAT`).

    Raises:
        InvalidInputError: an id or the sequence outside 0..255.
        MissingDependencyError: pymavlink is not installed (the ``mavlink`` extra).
    """
    common = _mavlink2()
    _ids(source_system, source_component, sequence, names=("source_system",
                                                            "source_component", "sequence"))
    mav = common.MAVLink(None, srcSystem=source_system, srcComponent=source_component)
    mav.seq = sequence
    h = HEARTBEAT
    msg = mav.heartbeat_encode(h["type"], h["autopilot"], h["base_mode"], h["custom_mode"],
                               h["system_status"])
    return bytes(msg.pack(mav))


def decode_set_attitude(packet: bytes) -> dict[str, Any]:
    """The fields of one encoded ``GIMBAL_MANAGER_SET_ATTITUDE`` packet (float32 values).

    Raises:
        InvalidInputError: not such a packet (a bad checksum, another message).
    """
    common = _mavlink2()
    mav = common.MAVLink(None)
    try:
        msg = mav.decode(bytearray(packet))
    except common.MAVError as exc:
        raise InvalidInputError("packet", "a MAVLink 2 GIMBAL_MANAGER_SET_ATTITUDE packet",
                                str(exc)) from None
    if msg.get_msgId() != MSG_ID_GIMBAL_MANAGER_SET_ATTITUDE:
        raise InvalidInputError("packet", "a GIMBAL_MANAGER_SET_ATTITUDE packet (id 282)",
                                f"message {msg.get_type()}")
    return msg.to_dict()


def heartbeat_times(times_s: Sequence[float], period_s: float = HEARTBEAT_PERIOD_S
                    ) -> np.ndarray:
    """The heartbeats' times [s] beside commands at ``times_s``: every ``period_s`` from the first.

    Up to the last command; none without commands.

    Raises:
        InvalidInputError: ``period_s`` is not a positive number.
    """
    if not (isinstance(period_s, (int, float)) and math.isfinite(period_s) and period_s > 0):
        raise InvalidInputError("heartbeat_period_s", "a positive number of seconds",
                                repr(period_s))
    t = np.asarray(times_s, dtype=float)
    if not len(t):
        return np.zeros(0)
    return t[0] + period_s * np.arange(int(math.floor((t[-1] - t[0]) / period_s + 1e-9)) + 1)


def write_tlog(path: str | os.PathLike[str], commands: Sequence[GimbalCommand],
               times_s: Sequence[float], *, heartbeat_period_s: float | None = HEARTBEAT_PERIOD_S,
               target_system: int = 1, target_component: int = 1, gimbal_device_id: int = 0,
               source_system: int = SOURCE_SYSTEM, source_component: int = SOURCE_COMPONENT
               ) -> Path:
    """Write the commands, and the sender's heartbeats, as a telemetry log (module docstring).

    Every packet is timestamped with its time as microseconds since the Unix epoch (big-endian
    uint64), in time order; the sequence number counts the sender's packets from 0 (mod 256).
    Heartbeats are at ``times_s[0] + k * heartbeat_period_s`` up to the last command (a
    heartbeat and a command at the same time: the heartbeat first), as a live sender's timer
    sends them.

    Args:
        path: the .tlog file, written atomically (a temporary file renamed).
        commands: the commands, in time order.
        times_s: each command's Unix time [s] (:mod:`gimbalpin.flight.wall_clock` gives a log's).
        heartbeat_period_s: seconds between heartbeats (None: no heartbeat).
        target_system: the gimbal manager's system id (0..255; 0: every system).
        target_component: its component id (0..255; 0: every component).
        gimbal_device_id: 0 for every gimbal of the manager.
        source_system: the sender's system id (1..255).
        source_component: the sender's component id (1..255).

    Returns:
        The path written.

    Raises:
        InvalidInputError: as many times as commands, finite, non-negative and not decreasing;
            an id out of range; a period that is not a positive number.
        InputFileError: the file cannot be written.
    """
    t = np.asarray(times_s, dtype=float)
    if t.shape != (len(commands),) or not np.all(np.isfinite(t)) or np.any(t < 0) or np.any(
            np.diff(t) < 0):
        raise InvalidInputError("times_s", f"{len(commands)} finite, non-negative, "
                                "non-decreasing times [s]", f"shape {t.shape}")
    _ids(target_system, target_component, gimbal_device_id, source_system, source_component)
    beats = np.zeros(0) if heartbeat_period_s is None else heartbeat_times(t, heartbeat_period_s)
    # (time, 0 heartbeat / 1 command, index): heartbeats first at a tie
    order = sorted([(float(b), 0, k) for k, b in enumerate(beats)]
                   + [(float(tk), 1, k) for k, tk in enumerate(t)])
    sender = {"source_system": source_system, "source_component": source_component}
    chunks = []
    for seq, (tk, kind, k) in enumerate(order):
        chunks.append(struct.pack(">Q", int(round(tk * 1e6))))
        chunks.append(encode_heartbeat(**sender, sequence=seq % 256) if kind == 0 else
                      encode_set_attitude(commands[k], target_system, target_component,
                                          gimbal_device_id, **sender, sequence=seq % 256))
    p = Path(path)
    tmp = p.with_name(f".{p.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            fh.write(b"".join(chunks))
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise InputFileError(str(p), f"cannot be written ({exc.strerror or exc})") from None
    return p
