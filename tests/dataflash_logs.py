"""Small DataFlash (.bin) logs written byte by byte, for tests: FMT messages, then messages.

A binary DataFlash message is 0xA3 0x95, its type id, then its fields packed little-endian;
``FMT`` (id 0x80, 89 bytes) declares a type: id, length, name (4), format (16), columns (64).
pymavlink scales the legacy formats itself ('L': int32 x 1e-7 deg); 'f' stays float32.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

_STRUCT = {"Q": "Q", "f": "f", "d": "d", "B": "B", "L": "i", "I": "I", "H": "H", "b": "b"}
HEAD = b"\xa3\x95"


class LogWriter:
    """Collects formats and messages; :meth:`bytes` gives the log."""

    def __init__(self) -> None:
        self.out = bytearray()
        self.types: dict[str, tuple[int, str]] = {}

    def fmt(self, name: str, fmt: str, columns: str) -> None:
        type_id = 0x81 + len(self.types)
        length = 3 + struct.calcsize("<" + "".join(_STRUCT[c] for c in fmt))
        self.types[name] = (type_id, fmt)
        self.out += HEAD + b"\x80" + struct.pack("<BB4s16s64s", type_id, length, name.encode(),
                                                 fmt.encode(), columns.encode())

    def msg(self, name: str, *values: float) -> None:
        type_id, fmt = self.types[name]
        self.out += HEAD + bytes([type_id]) + struct.pack(
            "<" + "".join(_STRUCT[c] for c in fmt), *values)

    def bytes(self) -> bytes:
        return bytes(self.out)


def motion(t: np.ndarray) -> dict[str, np.ndarray]:
    """A known flight at times t [s]: NED attitude [deg], geodetic track, rates, velocities."""
    return {"roll": 20 * np.sin(0.7 * t), "pitch": -15 * np.cos(0.5 * t),
            "yaw": np.mod(40 * t + 30, 360.0), "gx": 0.1 * np.sin(t), "gy": -0.2 * np.cos(t),
            "gz": 0.3 + 0.0 * t, "lat": -35.3623714 + 2e-5 * t, "lng": 149.1658533 + 3e-5 * t,
            "alt": 590.0 + 0.5 * t, "spd": 3.0 + 0.0 * t, "crs": 60.0 + 0.0 * t,
            "vz": -0.5 + 0.0 * t}


def write_log(path: Path, seconds: float = 10.0, *, gps: bool = True, imu: bool = True,
              ekf: bool = False, no_fix: tuple[float, float] | None = None,
              edit: dict | None = None) -> Path:
    """A DataFlash log of :func:`motion`: ATT at 10 Hz, IMU at 50 Hz, GPS at 5 Hz (TimeUS).

    ``ekf``: XKF1 (core 0 and a core 1 of other numbers) and ORGN too. ``no_fix``: GPS Status
    1 in that span [s]. ``edit``: {(type, sample index, field index): value} to corrupt.
    """
    w = LogWriter()
    w.fmt("ATT", "Qfff", "TimeUS,Roll,Pitch,Yaw")
    w.fmt("IMU", "QBfff", "TimeUS,I,GyrX,GyrY,GyrZ")
    w.fmt("GPS", "QBBLLffff", "TimeUS,I,Status,Lat,Lng,Alt,Spd,GCrs,VZ")
    w.fmt("XKF1", "QBffffff", "TimeUS,C,VN,VE,VD,PN,PE,PD")
    w.fmt("ORGN", "QBLLf", "TimeUS,Type,Lat,Lng,Alt")
    edit = edit or {}
    rows = []
    t0 = 12.0
    for rate, name in ((10, "ATT"), (50, "IMU"), (5, "GPS"), (10, "XKF1")):
        for k, t in enumerate(np.arange(0.0, seconds + 1e-9, 1.0 / rate)):
            rows.append((t0 + t, name, k))
    rows.sort(key=lambda r: (r[0], r[1]))
    if ekf:
        w.msg("ORGN", int(t0 * 1e6), 0, int(-35.3623714e7), int(149.1658533e7), 590.0)
    for t_abs, name, k in rows:
        m = {key: float(v[0]) for key, v in motion(np.array([t_abs - t0])).items()}
        us = int(round(t_abs * 1e6))
        if name == "ATT":
            vals = [us, m["roll"], m["pitch"], m["yaw"]]
        elif name == "IMU" and imu:
            vals = [us, 0, m["gx"], m["gy"], m["gz"]]
        elif name == "GPS" and gps:
            fix = 1 if no_fix and no_fix[0] <= t_abs - t0 <= no_fix[1] else 3
            vals = [us, 0, fix, int(round(m["lat"] * 1e7)), int(round(m["lng"] * 1e7)),
                    m["alt"], m["spd"], m["crs"], m["vz"]]
        elif name == "XKF1" and ekf:
            s = t_abs - t0
            vals = [us, 0, 1.0, 2.0, -0.5, 1.0 * s, 2.0 * s, -0.5 * s]
        else:
            continue
        for (kind, index, field), value in edit.items():
            if kind == name and index == k:
                vals[field] = value
        w.msg(name, *vals)
        if name == "IMU" and imu:  # a second IMU, other numbers: never the one read
            w.msg(name, us, 1, 9.0, 9.0, 9.0)
        if name == "XKF1" and ekf:
            w.msg(name, us, 1, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0)
    path.write_bytes(w.bytes())
    return path
