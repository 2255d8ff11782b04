"""How sure a footprint is: the ground ellipses of its four image corners (issue 21).

For each footprint (:mod:`gimbalpin.sensor.footprint`) whose sample has input errors
(:class:`~gimbalpin.flight.uncertain_inputs.FlightErrors`), each of the image's four corner
pixels' centres, (0, 0), (width - 1, 0), (width - 1, height - 1), (0, height - 1) (the
footprint's own corner order: top left, top right, bottom right, bottom left; the pixels of
:func:`~gimbalpin.sensor.footprint.gsd_pixels`), is located with its first-order covariance by
:func:`~gimbalpin.uncertainty.ground.locate_uncertainty` at the footprint's state, on the same
ground (the plane z = H, or the elevation model). A corner whose ray meets no ground, meets it
beyond the footprint's maximum range, or grazes it (:func:`~gimbalpin.sensor.locate.locate`
refuses it) has no ellipse (counted, said once).

As GeoJSON (:func:`ellipse_features`, RFC 7946 as :mod:`.footprint_files` writes it): one
``Feature`` a corner, ``kind`` ``"ellipse"``, whose geometry is its 95 % ellipse: a
``Polygon`` of :data:`ELLIPSE_VERTICES` + 1 positions (closed, counter-clockwise:
:meth:`~gimbalpin.uncertainty.ellipse.GroundEllipse.polygon` in east, north at the located
point's height, through :func:`~gimbalpin.earth.geodetic.geodetic_from_enu`, [lon, lat] with
:data:`~.footprint_files.DECIMALS` decimals); where its 95 % minor semi-axis is under
:data:`MIN_AXIS` (the errors move the point along one line: a ground height error alone) a
``LineString`` along its major axis, and where both are, a ``Point``. Properties: ``corner``,
``pixel`` [u, v] [px], ``footprint`` (the index of its footprint among the file's footprint
features), ``t``, ``log_time``, ``image`` (as the footprint's), ``level`` (0.95),
``semi_major_m``, ``semi_minor_m`` (1 sigma), ``semi_major_m_95``, ``semi_minor_m_95`` [m],
``azimuth_deg`` (the major axis, clockwise from north), ``std_east_m``, ``std_north_m``,
``std_up_m``, ``dominant`` (the input block of the largest share of the horizontal variance,
east + north), ``share`` (block -> its fraction of it), ``height`` [m] (the located point's, in
``height_datum``), ``first_order_trusted`` (false where the ray's grazing angle is too
uncertain for first order: :attr:`~gimbalpin.uncertainty.ground.GroundUncertainty.
first_order_trusted`; the ellipse is then doubtful).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..checks.costs import MAX_ELLIPSES
from ..earth.geodetic import GeodeticOrigin, geodetic_from_enu
from ..errors import GimbalpinError, InvalidInputError
from ..sensor.footprint import GSD_PIXELS, gsd_pixels
from ..uncertainty.ground import LOCATE_BLOCKS, GroundUncertainty, locate_uncertainty
from .footprint_files import _num, _positions

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from ..earth.terrain import Terrain
    from ..motion.engine import Rig
    from ..sensor.footprint import Footprint
    from ..state import StateBatch
    from ..uncertainty.inputs import InputErrors

__all__ = ["CORNERS", "ELLIPSE_VERTICES", "LOCATE_BLOCKS", "MAX_ELLIPSES", "MIN_AXIS",
           "CornerEllipse", "check_ellipse_cost", "corner_ellipses", "ellipse_features",
           "ellipse_summary"]

#: The corners, in the footprint's order (:data:`~gimbalpin.sensor.footprint.GSD_PIXELS`).
CORNERS = GSD_PIXELS[1:]
#: Vertices of an ellipse's ring (as ``gimbalpin locate --json``'s ``polygon_95_lon_lat``).
ELLIPSE_VERTICES = 36
#: Below this 95 % semi-axis [m] an ellipse is a line (its minor) or a point (both).
MIN_AXIS = 0.01


@dataclass(frozen=True, eq=False)
class CornerEllipse:
    """One corner's located point with its covariance.

    Attributes:
        footprint: the index of its footprint in the list given to :func:`corner_ellipses`.
        corner: its name (:data:`CORNERS`); pixel: (2,) (u, v) [px].
        located: the :class:`~gimbalpin.uncertainty.ground.GroundUncertainty` (W: east,
            north, up [m]).
    """

    footprint: int
    corner: str
    pixel: np.ndarray
    located: GroundUncertainty

    def dominant(self) -> tuple[str | None, dict[str, float]]:
        """(the block of the largest horizontal variance, block -> its share of east + north)."""
        budget = self.located.point.budget
        var = {b: float(c[0, 0] + c[1, 1]) for b, c in budget.items()}
        total = sum(var.values())
        share = {b: (v / total if total > 0 else 0.0) for b, v in var.items()}
        best = max(var, key=var.__getitem__, default=None)
        return (best if best is not None and var[best] > 0 else None), share


def check_ellipse_cost(count: int, field: str, fix: str) -> None:
    """Refuse ``count`` footprints' corner ellipses beyond :data:`MAX_ELLIPSES` (4 each)."""
    if 4 * int(count) > MAX_ELLIPSES:
        raise InvalidInputError(field, f"at most {MAX_ELLIPSES:,} corner ellipses (4 a "
                                f"footprint) with input errors; {fix}",
                                f"{count} footprint(s): {4 * count:,} ellipses")


def corner_ellipses(rig: Rig, states: StateBatch, samples: Sequence[int],
                    errors_at: Callable[[int], InputErrors | None], footprints: Sequence[Footprint],
                    terrain: Terrain | None = None, ground_height: float = 0.0,
                    origin: Any = None) -> tuple[list[CornerEllipse], dict[str, Any]]:
    """The corner ellipses of footprints (module docstring).

    Args:
        rig: the rig (its camera's corners).
        states: the states.
        samples: (F,) the state of each footprint (an index into ``states``).
        errors_at: the errors of a state's index (None: none there: no ellipse).
        footprints: the F footprints (their maximum ranges).
        terrain: the ground (None: the plane z = ``ground_height`` [m] in W).
        ground_height: the plane's height [m] in W (0 with a terrain).
        origin: W's origin (the latitude, longitude covariance), or None.

    Returns:
        (the ellipses, in footprint then corner order; what was left out: ``"no_errors"``
        (footprints), ``"no_ground"`` (corners: the ray meets none, or beyond the range, or
        grazing), ``"first"``: the first such corner's message or None).
    """
    pixels = gsd_pixels(rig.intrinsics)[1:]
    out: list[CornerEllipse] = []
    left = {"no_errors": 0, "no_ground": 0, "first": None}
    for k, i in enumerate(samples):
        errors = errors_at(int(i))
        if errors is None:
            left["no_errors"] += 1
            continue
        state = states[int(i)]
        for name, uv in zip(CORNERS, pixels, strict=True):
            try:
                g = locate_uncertainty(rig, state, uv, ground_height, errors, terrain=terrain,
                                       origin=origin)
            except GimbalpinError as exc:
                left["no_ground"] += 1
                left["first"] = left["first"] or f"{name} of footprint {k}: {exc}"
                continue
            if g.located.range > footprints[k].max_range:
                left["no_ground"] += 1
                left["first"] = left["first"] or (
                    f"{name} of footprint {k}: its ground {g.located.range:.1f} m away, "
                    f"beyond the maximum range {footprints[k].max_range:g} m")
                continue
            out.append(CornerEllipse(k, name, uv.copy(), g))
    return out, left


def _geometry(e: CornerEllipse, o: GeodeticOrigin, three: bool) -> dict[str, Any]:
    ell = e.located.ellipse
    s = ell.scale()
    up = float(e.located.point.value[2])
    if s * ell.semi_minor >= MIN_AXIS:
        en = ell.polygon(0.95, ELLIPSE_VERTICES)
        kind = "Polygon"
    elif s * ell.semi_major >= MIN_AXIS:
        az = np.radians(ell.azimuth_deg)
        axis = s * ell.semi_major * np.array([np.sin(az), np.cos(az)])
        en, kind = np.array([ell.center - axis, ell.center + axis]), "LineString"
    else:
        en, kind = ell.center[None], "Point"
    geo = geodetic_from_enu(np.column_stack([en, np.full(len(en), up)]), o)
    pos = _positions(geo, three)
    if kind == "Polygon":
        pos[-1] = pos[0]  # closed exactly (the polygon's last vertex is its first)
        return {"type": kind, "coordinates": [pos]}
    return {"type": kind, "coordinates": pos if kind == "LineString" else pos[0]}


def ellipse_features(ellipses: Sequence[CornerEllipse], origin: Any, *,
                     t: Sequence[float] | None = None, log_time: Sequence[float] | None = None,
                     images: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """The ellipses as GeoJSON features (module docstring).

    Args:
        ellipses: from :func:`corner_ellipses`.
        origin: W's origin.
        t: (F,) each footprint's time from the flight's start [s] (an ellipse's
            ``footprint`` indexes it), or None.
        log_time: (F,) its time on the log's clock [s], or None.
        images: (F,) its photo's name, or None.
    """
    o = GeodeticOrigin.of(origin)
    three = o.datum == "ellipsoid"
    out = []
    for e in ellipses:
        ell, p = e.located.ellipse, e.located.point
        s = ell.scale()
        dominant, share = e.dominant()
        k = e.footprint
        props = {
            "kind": "ellipse", "corner": e.corner, "pixel": [float(x) for x in e.pixel],
            "footprint": k,
            "t": None if t is None else _num(t[k], 6),
            "log_time": None if log_time is None else _num(log_time[k], 6),
            "image": None if images is None else str(images[k]),
            "level": 0.95, "semi_major_m": _num(ell.semi_major, 6),
            "semi_minor_m": _num(ell.semi_minor, 6), "semi_major_m_95": _num(s * ell.semi_major, 6),
            "semi_minor_m_95": _num(s * ell.semi_minor, 6),
            "azimuth_deg": _num(ell.azimuth_deg, 6),
            **{f"std_{c}_m": _num(x, 6) for c, x in zip(("east", "north", "up"), p.std,
                                                          strict=True)},
            "dominant": dominant, "share": {b: _num(x, 6) for b, x in share.items()},
            "height": _num(geodetic_from_enu(p.value, o)[2], 4), "height_datum": o.datum,
            "first_order_trusted": bool(e.located.first_order_trusted),
        }
        out.append({"type": "Feature", "geometry": _geometry(e, o, three), "properties": props})
    return out


def ellipse_summary(ellipses: Sequence[CornerEllipse]) -> dict[str, Any]:
    """The ellipses in brief, for the summary.

    {"ellipses", "semi_major_m_95": {"median", "max"}, "dominant": {block: count},
    "first_order_doubtful": how many}.
    """
    a = np.array([e.located.ellipse.scale() * e.located.ellipse.semi_major for e in ellipses])
    dom: dict[str, int] = {}
    doubtful = sum(not e.located.first_order_trusted for e in ellipses)
    for e in ellipses:
        d = e.dominant()[0]
        if d is not None:
            dom[d] = dom.get(d, 0) + 1
    return {"ellipses": len(ellipses),
            "semi_major_m_95": None if not a.size else {"median": float(np.median(a)),
                                                       "max": float(np.max(a))},
            "dominant": dict(sorted(dom.items(), key=lambda x: -x[1])),
            "first_order_doubtful": doubtful}

