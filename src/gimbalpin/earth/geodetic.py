"""Geodetic positions and a local east-north-up frame about an origin: WGS-84, through pymap3d.

A GPS reports latitude and longitude [deg] on WGS-84 and a height [m], above mean sea level
(AMSL: ArduPilot's ``GPS.Alt``, PX4's ``altitude_msl_m``, MAVLink's ``GLOBAL_POSITION_INT.alt``)
or above the ellipsoid (PX4's ``altitude_ellipsoid_m``, ROS's ``NavSatFix.altitude``). A
flight's world frame W is the local ENU frame at an origin (latitude, longitude, height): x
east, y north, z up, the tangent plane at the origin; NED is the same frame with
R_ENU_NED (:mod:`gimbalpin.conventions`). The conversions (geodetic <-> ECEF <-> ENU) are
pymap3d's (``geodetic2enu``, ``enu2geodetic``, ``geodetic2ecef``), exact to rounding at any
distance (round trips within 1e-8 m over 50 km, tests/earth).

**Heights.** The ellipsoidal height h and the height above mean sea level H differ by the
geoid's undulation N (h = H + N; N is between about -106 m and +85 m on the Earth, a few metres
to tens of metres where most people fly). gimbalpin has no geoid model: every height of one
flight or one command is taken in ONE datum, the origin's (``datum``: ``"AMSL"`` or
``"ellipsoid"``), and converted as if it were ellipsoidal. Treating AMSL heights so shifts the
geoid surface onto the ellipsoid: every horizontal distance is scaled by (R + N) / R (below
2e-5: 2 mm over 100 m) and heights above the origin are right; mixing datums (an AMSL target
with an ellipsoidal origin) would put the target N metres too high or low, so a height's datum
is always stated beside it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from ..optional import require

__all__ = ["DATUMS", "WGS84_A", "WGS84_F", "GeodeticOrigin", "ecef_from_geodetic",
           "enu_from_geodetic", "geodetic_from_enu", "geodetic_jacobian"]

#: WGS-84's semi-major axis [m] and flattening (the ellipsoid pymap3d uses by default).
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
#: The heights' datums: above mean sea level, or above the WGS-84 ellipsoid.
DATUMS = ("AMSL", "ellipsoid")


def _pymap3d() -> Any:
    return require("pymap3d", "geodetic coordinates")


@dataclass(frozen=True)
class GeodeticOrigin:
    """The origin of a local ENU frame W: a WGS-84 point and the datum of its height.

    Attributes:
        lat: latitude [deg], within [-90, 90] (not at a pole, where east is undefined).
        lon: longitude [deg], within [-180, 360).
        height: its height [m] in ``datum``.
        datum: ``"AMSL"`` or ``"ellipsoid"`` (module docstring: every height given with this
            origin is taken in this datum).

    Raises:
        InvalidInputError: naming ``origin.lat``, ``origin.lon``, ``origin.height`` or
            ``origin.datum``.
    """

    lat: float
    lon: float
    height: float
    datum: str = "AMSL"

    def __post_init__(self) -> None:
        for name, lo, hi in (("lat", -90.0, 90.0), ("lon", -180.0, 360.0),
                             ("height", -12000.0, 1.0e5)):
            x = getattr(self, name)
            try:
                v = float(x)
            except (TypeError, ValueError):
                raise InvalidInputError(f"origin.{name}", "a number", repr(x)) from None
            if isinstance(x, bool) or not (np.isfinite(v) and lo <= v <= hi):
                unit = "m" if name == "height" else "deg"
                raise InvalidInputError(f"origin.{name}", f"a finite number within [{lo:g}, "
                                        f"{hi:g}] {unit}", repr(x))
            object.__setattr__(self, name, v)
        if abs(self.lat) > 90.0 - 1e-9:
            raise InvalidInputError("origin.lat", "a latitude off the poles (east and north are "
                                    "undefined there)", repr(self.lat))
        if self.datum not in DATUMS:
            raise InvalidInputError("origin.datum", "AMSL or ellipsoid", repr(self.datum))

    @classmethod
    def of(cls, value: Any, datum: str = "AMSL") -> GeodeticOrigin:
        """An origin from itself, a (lat, lon, height) sequence, or a mapping with those keys."""
        if isinstance(value, GeodeticOrigin):
            return value
        if isinstance(value, dict):
            return cls(value.get("lat", value.get("latitude")),
                       value.get("lon", value.get("longitude")),
                       value.get("height", value.get("alt", value.get("altitude"))),
                       value.get("datum", datum))
        try:
            lat, lon, height = value
        except (TypeError, ValueError):
            raise InvalidInputError("origin", "(latitude [deg], longitude [deg], height [m])",
                                    repr(value)[:60]) from None
        return cls(lat, lon, height, datum)

    def as_tuple(self) -> tuple[float, float, float]:
        """(lat [deg], lon [deg], height [m])."""
        return (self.lat, self.lon, self.height)


def ecef_from_geodetic(lat_deg: Any, lon_deg: Any, h: Any) -> np.ndarray:
    """(N, 3) ECEF positions [m] of latitudes, longitudes [deg] and heights [m], each (N,).

    The heights are taken as ellipsoidal (module docstring, *Heights*).
    """
    x, y, z = _pymap3d().geodetic2ecef(np.asarray(lat_deg, dtype=float),
                                       np.asarray(lon_deg, dtype=float),
                                       np.asarray(h, dtype=float))
    return np.column_stack([np.ravel(x), np.ravel(y), np.ravel(z)])


def enu_from_geodetic(lat_deg: Any, lon_deg: Any, h: Any, origin: Any) -> np.ndarray:
    """(N, 3) east, north, up [m] in W about ``origin`` of geodetic points.

    Args:
        lat_deg: (N,) WGS-84 latitude [deg].
        lon_deg: (N,) WGS-84 longitude [deg].
        h: (N,) height [m], in the origin's datum.
        origin: a :class:`GeodeticOrigin`, or (latitude [deg], longitude [deg], height [m]).
    """
    o = GeodeticOrigin.of(origin)
    e, n, u = _pymap3d().geodetic2enu(np.asarray(lat_deg, dtype=float),
                                      np.asarray(lon_deg, dtype=float),
                                      np.asarray(h, dtype=float), o.lat, o.lon, o.height)
    return np.column_stack([np.ravel(e), np.ravel(n), np.ravel(u)])


def geodetic_from_enu(p_w: Any, origin: Any) -> np.ndarray:
    """(N, 3) (latitude [deg], longitude [deg], height [m]) of points (N, 3) (or (3,)) in W.

    The inverse of :func:`enu_from_geodetic`; the heights are in the origin's datum. One point
    (3,) gives (3,).
    """
    o = GeodeticOrigin.of(origin)
    p = np.asarray(p_w, dtype=float)
    single = p.ndim == 1
    p = np.atleast_2d(p)
    if p.ndim != 2 or p.shape[1] != 3 or not np.isfinite(p).all():
        raise InvalidInputError("point in W", "finite (3,) or (N, 3) values [m]",
                                f"shape {np.shape(p_w)}")
    lat, lon, h = _pymap3d().enu2geodetic(p[:, 0], p[:, 1], p[:, 2], o.lat, o.lon, o.height)
    out = np.column_stack([np.ravel(lat), np.ravel(lon), np.ravel(h)])
    return out[0] if single else out


def _enu_rows(lat_deg: float, lon_deg: float) -> np.ndarray:
    """R (3, 3) taking ECEF directions to the ENU axes at (lat, lon) (rows: east, north, up)."""
    p, l_ = np.radians(lat_deg), np.radians(lon_deg)
    sp, cp, sl, cl = np.sin(p), np.cos(p), np.sin(l_), np.cos(l_)
    return np.array([[-sl, cl, 0.0], [-sp * cl, -sp * sl, cp], [cp * cl, cp * sl, sp]])


def geodetic_jacobian(p_w: Any, origin: Any) -> np.ndarray:
    """(3, 3) d(latitude [deg], longitude [deg], height [m]) / d(p_W [m]) at a point of W.

    Exact, in closed form: W's ENU axes (at the origin) turned into the point's own ENU axes
    (through ECEF), then north over the meridian radius of curvature M + h and east over the
    parallel's radius (N + h) cos(lat) (WGS-84; N the prime vertical radius), in degrees.
    """
    o = GeodeticOrigin.of(origin)
    lat, lon, h = geodetic_from_enu(np.asarray(p_w, dtype=float), o)
    e2 = WGS84_F * (2.0 - WGS84_F)
    s = np.sin(np.radians(lat))
    w = np.sqrt(1.0 - e2 * s * s)
    N = WGS84_A / w
    M = WGS84_A * (1.0 - e2) / w**3
    turn = _enu_rows(lat, lon) @ _enu_rows(o.lat, o.lon).T  # W's axes -> the point's ENU
    scale = np.diag([np.degrees(1.0 / (M + h)), np.degrees(1.0 / ((N + h) * np.cos(np.radians(
        lat)))), 1.0])
    return scale @ turn[[1, 0, 2]]
