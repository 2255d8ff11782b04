"""Geodetic positions to a local east-north-up frame about an origin: WGS-84, exactly.

A GPS reports latitude and longitude [deg] on WGS-84 and an altitude [m], above mean sea level
(AMSL: ArduPilot's ``GPS.Alt``, PX4's ``altitude_msl_m``) or above the ellipsoid. The local
frame is gimbalpin's W for a log: x east, y north, z up, its origin at one geodetic point
(e.g. the first 3-D fix), its axes the tangent plane there. The conversion goes through
Earth-centred Earth-fixed coordinates (ECEF) on WGS-84: p_enu = R_enu_ecef (ecef(p) -
ecef(origin)), exact to rounding at any distance.

An AMSL altitude is used as the height above the ellipsoid (the geoid's undulation, under 110 m
anywhere, is unknown to the log): that scales the local frame by (1 + N / 6.4e6), below 2e-5,
i.e. 2 mm over 100 m, and does not move the origin; z is then the altitude above the origin's,
in the datum the log gives.
"""

from __future__ import annotations

import numpy as np

__all__ = ["WGS84_A", "WGS84_F", "ecef_from_geodetic", "enu_from_geodetic"]

#: WGS-84's semi-major axis [m] and flattening.
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
_E2 = WGS84_F * (2.0 - WGS84_F)


def ecef_from_geodetic(lat_deg: np.ndarray, lon_deg: np.ndarray, h: np.ndarray) -> np.ndarray:
    """(N, 3) ECEF positions [m] of latitudes, longitudes [deg] and heights [m], each (N,)."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    h = np.asarray(h, dtype=float)
    n = WGS84_A / np.sqrt(1.0 - _E2 * np.sin(lat) ** 2)  # the prime vertical's radius
    return np.column_stack([(n + h) * np.cos(lat) * np.cos(lon),
                            (n + h) * np.cos(lat) * np.sin(lon),
                            (n * (1.0 - _E2) + h) * np.sin(lat)])


def enu_from_geodetic(lat_deg: np.ndarray, lon_deg: np.ndarray, h: np.ndarray,
                      origin: tuple[float, float, float]) -> np.ndarray:
    """(N, 3) east, north, up [m] about ``origin`` of geodetic points (module docstring).

    Args:
        lat_deg: (N,) WGS-84 latitude [deg].
        lon_deg: (N,) WGS-84 longitude [deg].
        h: (N,) altitude [m] (the same datum as the origin's).
        origin: (latitude [deg], longitude [deg], altitude [m]) of the local frame's origin.
    """
    lat0, lon0, h0 = (float(x) for x in origin)
    d = (ecef_from_geodetic(np.asarray(lat_deg, dtype=float), np.asarray(lon_deg, dtype=float), h)
         - ecef_from_geodetic(np.array([lat0]), np.array([lon0]), np.array([h0])))
    sl, cl = np.sin(np.radians(lat0)), np.cos(np.radians(lat0))
    so, co = np.sin(np.radians(lon0)), np.cos(np.radians(lon0))
    R_enu_ecef = np.array([[-so, co, 0.0], [-sl * co, -sl * so, cl], [cl * co, cl * so, sl]])
    return d @ R_enu_ecef.T
