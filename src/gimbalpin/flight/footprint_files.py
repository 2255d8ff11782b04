"""Footprint files: the camera's footprints, the flight path and the target as GeoJSON and KML.

**GeoJSON** (RFC 7946; QGIS, geojson.io): one ``FeatureCollection`` whose features are

* one ``Polygon`` a footprint (:class:`~gimbalpin.sensor.footprint.Footprint`), its exterior
  ring closed (its first position repeated last) and counter-clockwise (the right-hand rule:
  the ring is checked again after rounding, reversed if its signed area in longitude and
  latitude is not positive), with its properties: ``kind`` ``"footprint"``, ``t`` [s from the
  flight's start] and ``log_time`` [s, the log's clock] (null for a state file), ``image``
  (a photo's name, at triggers), ``gsd_centre``, ``gsd_top_left``, ``gsd_top_right``,
  ``gsd_bottom_right``, ``gsd_bottom_left`` [m/px] (null where that pixel sees no ground),
  ``clipped`` (vertices on the max-range arc), ``max_range_m``, ``simple`` (false where the
  polygon crosses itself: relief hiding ground; :mod:`gimbalpin.sensor.footprint`),
  ``area_m2`` (horizontal), ``terrain``, ``camera_lat``, ``camera_lon``, ``camera_height``
  (O's origin) and ``heights`` (the vertices' [m], in ``height_datum``);
* a ``LineString``, ``kind`` ``"flight_path"``: the body's positions (a flight's samples, at
  most :data:`MAX_PATH_POINTS`, evenly thinned), with their ``heights``;
* a ``Point``, ``kind`` ``"target"`` (where one is given), with its ``height``;
* with input errors (``gimbalpin footprint --uncertainty``), a feature ``kind`` ``"ellipse"``
  a corner of each footprint: its 95 % ground ellipse (:mod:`.uncertain_footprint`).

Positions are [longitude, latitude] [deg, WGS-84] with :data:`DECIMALS` decimals (1e-9 deg:
0.1 mm), longitudes of a ring or a line made continuous and within -180..180 (a feature that
crosses the antimeridian or winds round a pole is refused: gimbalpin does not cut it in two,
RFC 7946 3.1.9's SHOULD). RFC 7946 takes a position's third number
as the height above the WGS-84 ellipsoid: it is written there only where the heights are
ellipsoidal (the origin's datum ``"ellipsoid"``); heights above mean sea level (a log's: AMSL)
are in the properties only (``heights``, ``height_datum``: ``"AMSL"``). The collection carries
a foreign member ``gimbalpin`` (W's origin, the datum).

**KML** (Google Earth; OGC KML 2.2, namespace ``http://www.opengis.net/kml/2.2``): the same
features as placemarks (``Placemark``) in one ``Document``: each footprint a ``Polygon`` (its
ring closed and counter-clockwise, ``tessellate`` so that Google Earth drapes it on its own
terrain, clamped to the ground: a polygon computed on another ground model would otherwise
float or sink), its properties as ``ExtendedData``; the flight path a ``LineString`` and the
target a ``Point`` at their heights (``altitudeMode`` ``absolute``: KML's altitudes are above
sea level) where those are AMSL, clamped to the ground where they are ellipsoidal; an ellipse
a ``Polygon`` (or its ``LineString``, ``Point``) clamped to the ground as the footprints, in red.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from ..earth.geodetic import GeodeticOrigin, geodetic_from_enu
from ..errors import InvalidInputError

if TYPE_CHECKING:
    from ..sensor.footprint import Footprint

__all__ = ["DECIMALS", "MAX_PATH_POINTS", "footprint_collection", "geojson_text", "kml_text"]

#: Decimals of a longitude or a latitude [deg] (1e-9 deg: 0.11 mm or less).
DECIMALS = 9
#: Most positions of the flight path (a longer flight is thinned evenly, its last kept).
MAX_PATH_POINTS = 20_000
_GSD = ("gsd_centre", "gsd_top_left", "gsd_top_right", "gsd_bottom_right", "gsd_bottom_left")


def _num(x: Any, decimals: int) -> float | None:
    v = float(x)
    return round(v, decimals) if math.isfinite(v) else None


def _continuous(lon: np.ndarray) -> np.ndarray:
    """Longitudes [deg] without a jump of more than 180 deg between neighbours, in -180..180.

    RFC 7946's range: the whole feature shifted by whole turns; unchanged where neither is
    needed. A feature that cannot lie within that range (it crosses
    the antimeridian, or winds round a pole) is an InvalidInputError: RFC 7946 would cut it
    in two, which gimbalpin does not.
    """
    turns = np.concatenate([[0.0], np.cumsum(-360.0 * np.round(np.diff(lon) / 360.0))])
    out = lon + turns
    if out.size:
        out = out - 360.0 * np.round(0.5 * (out.min() + out.max()) / 360.0)
        if out.min() < -180.0 or out.max() > 180.0:
            raise InvalidInputError("footprint", "a feature within longitudes -180..180 "
                                    "(RFC 7946): this one crosses the antimeridian or winds "
                                    "round a pole, which gimbalpin does not cut in two",
                                    f"longitudes {out.min():.6f}..{out.max():.6f} deg")
    return out


def _positions(geo: np.ndarray, three: bool) -> list[list[float]]:
    """[[lon, lat(, h)], ...] of (K, 3) latitude, longitude, height, rounded."""
    lon = np.round(_continuous(geo[:, 1]), DECIMALS)
    lat = np.round(geo[:, 0], DECIMALS)
    if three:
        return np.column_stack([lon, lat, np.round(geo[:, 2], 4)]).tolist()
    return np.column_stack([lon, lat]).tolist()


def _oriented(geo: np.ndarray) -> np.ndarray:
    """(K, 3) the ring's vertices counter-clockwise in (lon, lat) as written (module docstring)."""
    lon = np.round(_continuous(geo[:, 1]), DECIMALS)
    lat = np.round(geo[:, 0], DECIMALS)
    area = float(np.dot(lon, np.roll(lat, -1)) - np.dot(np.roll(lon, -1), lat))
    return geo[::-1] if area < 0 else geo


def footprint_collection(footprints: Sequence[Footprint], origin: Any, *,
                         t: Sequence[float] | None = None,
                         log_time: Sequence[float] | None = None,
                         images: Sequence[str] | None = None, path_w: Any = None,
                         target_w: Any = None) -> dict[str, Any]:
    """The GeoJSON FeatureCollection (module docstring) as a dict.

    Args:
        footprints: the footprints (W about ``origin``).
        origin: W's origin (a :class:`~gimbalpin.earth.geodetic.GeodeticOrigin` or (lat,
            lon, height)).
        t: (N,) each footprint's time from the flight's start [s], or None.
        log_time: (N,) its time on the log's clock [s], or None.
        images: (N,) the photos' names, or None.
        path_w: (K, 3) the flight path in W [m] (K >= 2), or None.
        target_w: (3,) the target in W [m], or None.

    Raises:
        InvalidInputError: lengths that differ from the footprints'.
    """
    o = GeodeticOrigin.of(origin)
    n = len(footprints)
    for name, seq in (("t", t), ("log_time", log_time), ("images", images)):
        if seq is not None and len(seq) != n:
            raise InvalidInputError(name, f"one per footprint ({n})", f"{len(seq)}")
    three = o.datum == "ellipsoid"
    rings = [f.ring_w for f in footprints]
    extra = [np.asarray(f.camera_w, float)[None] for f in footprints]
    path = None if path_w is None else np.asarray(path_w, dtype=float)
    if path is not None and len(path) > MAX_PATH_POINTS:
        keep = np.unique(np.r_[np.linspace(0, len(path) - 1, MAX_PATH_POINTS).astype(int)])
        path = path[keep]
    target = None if target_w is None else np.asarray(target_w, dtype=float).reshape(1, 3)
    parts = rings + extra + ([path] if path is not None else []) + (
        [target] if target is not None else [])
    geo = geodetic_from_enu(np.concatenate(parts), o) if parts else np.empty((0, 3))
    cut = np.cumsum([len(p) for p in parts])[:-1]
    pieces = np.split(geo, cut) if parts else []
    features = []
    for k, f in enumerate(footprints):
        ring, cam = _oriented(pieces[k]), pieces[n + k][0]
        ring = np.concatenate([ring, ring[:1]])  # closed: the first position repeated
        props: dict[str, Any] = {
            "kind": "footprint",
            "t": None if t is None else _num(t[k], 6),
            "log_time": None if log_time is None else _num(log_time[k], 6),
            "image": None if images is None else str(images[k]),
            **{key: _num(g, 6) for key, g in zip(_GSD, f.gsd, strict=True)},
            "clipped": int(np.count_nonzero(f.clipped)), "max_range_m": _num(f.max_range, 3),
            "simple": bool(f.simple), "area_m2": _num(f.area, 3), "terrain": f.terrain,
            "camera_lat": _num(cam[0], DECIMALS), "camera_lon": _num(cam[1], DECIMALS),
            "camera_height": _num(cam[2], 4), "height_datum": o.datum,
            "heights": [_num(h, 4) for h in ring[:, 2]],
        }
        pos = _positions(ring, three)
        pos[-1] = pos[0]
        features.append({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [
            pos]}, "properties": props})
    at = 2 * n
    if path is not None:
        line = pieces[at]
        at += 1
        features.append({"type": "Feature", "geometry": {
            "type": "LineString", "coordinates": _positions(line, three)},
            "properties": {"kind": "flight_path", "height_datum": o.datum,
                           "heights": [_num(h, 4) for h in line[:, 2]]}})
    if target is not None:
        p = pieces[at]
        features.append({"type": "Feature", "geometry": {
            "type": "Point", "coordinates": _positions(p, three)[0]},
            "properties": {"kind": "target", "height_datum": o.datum,
                           "height": _num(p[0, 2], 4)}})
    return {"type": "FeatureCollection",
            "gimbalpin": {"origin": {"lat": o.lat, "lon": o.lon, "height": o.height},
                          "height_datum": o.datum,
                          "positions": "[lon, lat] deg WGS-84" + (
                              ", height m above the ellipsoid" if three else
                              "; heights in the properties")},
            "features": features}


def geojson_text(collection: dict[str, Any]) -> str:
    """The collection as GeoJSON text (no NaN: JSON's null stands for none)."""
    return json.dumps(collection, allow_nan=False, separators=(",", ":")) + "\n"


def _coords(positions: Sequence[Sequence[float]], heights: Sequence[Any] | None) -> str:
    if heights is None:
        return " ".join(f"{p[0]!r},{p[1]!r}" for p in positions)
    return " ".join(f"{p[0]!r},{p[1]!r},{h!r}" for p, h in zip(positions, heights,
                                                               strict=True))


def _data(props: dict[str, Any]) -> str:
    rows = "".join(f"<Data name={quoteattr(k)}><value>"
                   f"{escape(json.dumps(v) if isinstance(v, dict | list) else str(v))}</value>"
                   "</Data>" for k, v in props.items()
                   if k not in ("heights", "kind") and v is not None)
    return f"<ExtendedData>{rows}</ExtendedData>"


def _ellipse_placemark(g: dict[str, Any], p: dict[str, Any]) -> str:
    """A corner's 95 % ellipse as a placemark, clamped to the ground (module docstring)."""
    when = p["image"] or (f"t = {p['t']:.3f} s" if p["t"] is not None else "")
    label = f"{p['corner']} 95 % ellipse" + (f", {when}" if when else "")
    head = f"<Placemark><name>{escape(label)}</name><styleUrl>#ellipse</styleUrl>{_data(p)}"
    if g["type"] == "Polygon":
        ring = [c[:2] for c in g["coordinates"][0]]
        return (f"{head}<Polygon><tessellate>1</tessellate><outerBoundaryIs><LinearRing>"
                f"<coordinates>{_coords(ring, None)}</coordinates></LinearRing>"
                "</outerBoundaryIs></Polygon></Placemark>")
    if g["type"] == "LineString":
        pos = [c[:2] for c in g["coordinates"]]
        return (f"{head}<LineString><tessellate>1</tessellate><coordinates>"
                f"{_coords(pos, None)}</coordinates></LineString></Placemark>")
    return (f"{head}<Point><coordinates>{_coords([g['coordinates'][:2]], None)}</coordinates>"
            "</Point></Placemark>")


def kml_text(collection: dict[str, Any], name: str = "gimbalpin footprints") -> str:
    """The collection (:func:`footprint_collection`) as a KML document (module docstring)."""
    amsl = collection["gimbalpin"]["height_datum"] == "AMSL"
    mode = "<altitudeMode>absolute</altitudeMode>" if amsl else ""
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           '<kml xmlns="http://www.opengis.net/kml/2.2">', "<Document>",
           f"<name>{escape(name)}</name>",
           '<Style id="footprint"><LineStyle><color>ff00a5ff</color><width>2</width>'
           "</LineStyle><PolyStyle><color>4000a5ff</color></PolyStyle></Style>",
           '<Style id="flight_path"><LineStyle><color>ffff5000</color><width>3</width>'
           "</LineStyle></Style>",
           '<Style id="ellipse"><LineStyle><color>ff2020e0</color><width>1</width>'
           "</LineStyle><PolyStyle><color>302020e0</color></PolyStyle></Style>"]
    for f in collection["features"]:
        g, p = f["geometry"], f["properties"]
        if p["kind"] == "footprint":
            label = p["image"] or (f"t = {p['t']:.3f} s" if p["t"] is not None else "footprint")
            ring = [c[:2] for c in g["coordinates"][0]]
            out.append(f"<Placemark><name>{escape(label)}</name><styleUrl>#footprint</styleUrl>"
                       f"{_data(p)}<Polygon><tessellate>1</tessellate><outerBoundaryIs>"
                       f"<LinearRing><coordinates>{_coords(ring, None)}</coordinates>"
                       "</LinearRing></outerBoundaryIs></Polygon></Placemark>")
        elif p["kind"] == "ellipse":
            out.append(_ellipse_placemark(g, p))
        elif p["kind"] == "flight_path":
            pos = [c[:2] for c in g["coordinates"]]
            out.append("<Placemark><name>flight path</name><styleUrl>#flight_path</styleUrl>"
                       f"<LineString><tessellate>1</tessellate>{mode}<coordinates>"
                       f"{_coords(pos, p['heights'] if amsl else None)}</coordinates>"
                       "</LineString></Placemark>")
        else:
            pos = [g["coordinates"][:2]]
            out.append(f"<Placemark><name>target</name><Point>{mode}<coordinates>"
                       f"{_coords(pos, [p['height']] if amsl else None)}</coordinates>"
                       "</Point></Placemark>")
    out += ["</Document>", "</kml>", ""]
    return "\n".join(out)
