"""The ground the camera saw: footprints of a real ArduPilot flight on a map-like plot.

    python examples/footprints.py [OUT.png]

reads the shared ArduPilot log (``../shared/data/ardupilot/log171.bin`` beside the checkout, or
the folder named by ``GIMBALPIN_ARDUPILOT_DATA``; see its README), puts the default rig's
camera on it, pitched 63 deg down from the level (the log has no mount messages: the gimbal is
held), and computes the camera's footprint every 5 s while the copter is airborne (above 3 m)
and upright, on the ground plane at the origin's height (the log's first 3-D GPS fix; there is
no elevation model in the repository: ``gimbalpin footprint ... --dem`` takes SRTM tiles).
How sure (README "How sure"): each footprint's four corner pixels are located with their
first-order covariance, from the log's own receiver accuracies (UBX3 hAcc, vAcc: position) and
the errors of ERRORS for what the log does not state (its attitude, the gimbal's encoders),
and their 95 % ground ellipses drawn at the corners.
With a path, it draws them (the README's figure, docs/img/footprints.png): longitude and
latitude axes with equal metres (the aspect 1 / cos(latitude)), no web tiles; the flight path,
each footprint coloured by its time, the corners' 95 % ellipses, and the ground sample
distance at the image's centre. The same footprints and ellipses as files: ``gimbalpin
footprint LOG --gimbal 0,1.1 --every 5 --geojson f.geojson --kml f.kml --uncertainty
errors.json --uncertainty-from-log`` (errors.json: ERRORS below as a JSON object).
"""

import os
import sys
from pathlib import Path

import numpy as np

import gimbalpin as gp
from gimbalpin.earth.geodetic import GeodeticOrigin, geodetic_from_enu
from gimbalpin.errors import GimbalpinError
from gimbalpin.flight.geotag import states_at
from gimbalpin.flight.sources import read_flight
from gimbalpin.flight.uncertain_footprint import corner_ellipses
from gimbalpin.flight.uncertain_inputs import flight_errors
from gimbalpin.sensor.footprint import footprints
from gimbalpin.uncertainty import errors_from_mapping

DATA = Path(os.environ.get("GIMBALPIN_ARDUPILOT_DATA")
            or Path(__file__).resolve().parents[2] / "shared" / "data" / "ardupilot")
LOG = DATA / "log171.bin"
if not LOG.is_file():
    sys.exit(f"no {LOG}: set GIMBALPIN_ARDUPILOT_DATA to the folder of the shared ArduPilot "
             "log (log171.bin)")

GIMBAL = (0.0, 1.1)  # yaw, pitch [rad] relative to S: 63 deg below the level
EVERY = 5.0  # [s]
#: What the log does not state: its attitude (0.5 deg level, 2 deg heading), the encoders.
ERRORS = {"attitude": {"std": [0.5, 0.5, 2.0], "units": "deg"},
          "gimbal": {"std": 0.2, "units": "deg"}}
rig = gp.Rig.default()
series = read_flight(LOG, gimbal=GIMBAL)
origin = GeodeticOrigin.of(series.origin, series.datum)
t = np.arange(series.t[0], series.t[-1], EVERY)
states = states_at(series, series.t0 + t)
upright = states.R_wb[:, 2, 2] > 0.5  # the body's z within 60 deg of up (the log ends in a flip)
airborne = (states.p_b_w[:, 2] > 3.0) & upright
got = footprints(rig, states, ground_height=0.0, origin=origin, skip_errors=True)
keep = [i for i in np.flatnonzero(airborne) if not isinstance(got[i], GimbalpinError)]
fps = [got[i] for i in keep]
gsd = np.array([f.gsd[0] for f in fps])
area = np.array([f.area for f in fps])
print(f"footprints of the ArduPilot flight: {len(fps)} every {EVERY:g} s over "
      f"{t[keep[0]]:.0f}..{t[keep[-1]]:.0f} s, {series.datum} origin {origin.lat:.6f}, "
      f"{origin.lon:.6f}; ground sample distance at the centre {gsd.min() * 100:.2f} to "
      f"{gsd.max() * 100:.2f} cm/px; areas {area.min():.0f} to {area.max():.0f} m^2; "
      f"{sum(not f.simple for f in fps)} crossing themselves")
errors = flight_errors(errors_from_mapping(ERRORS), "ERRORS", LOG, series, series.t0 + t)
ellipses, _ = corner_ellipses(rig, states, keep, errors.at, fps, origin=origin)
a95 = np.array([e.located.ellipse.scale() * e.located.ellipse.semi_major for e in ellipses])
print(f"corner ellipses (95 %): {len(ellipses)}, semi-major {np.median(a95):.2f} m median, "
      f"{a95.max():.2f} m max; position (the log's UBX3) from "
      f"{np.median([e.located.point.share()['position'][0] for e in ellipses]) * 100:.0f} % "
      "of the east variance (median)")

if len(sys.argv) > 1:
    from gimbalpin.plotting import plot_format, pyplot, save

    plt = pyplot("the footprints figure")
    from matplotlib.collections import PolyCollection

    try:
        fmt = plot_format(sys.argv[1])
    except GimbalpinError:  # a name without an image suffix: PNG
        fmt = "png"
    path = geodetic_from_enu(series.states.p_b_w, origin)
    fig, ax = plt.subplots(figsize=(7.0, 8.0), constrained_layout=True)
    cmap = plt.get_cmap("viridis")
    when = t[keep]
    norm = plt.Normalize(when.min(), when.max())
    rings = [f.geodetic[:, [1, 0]] for f in fps]  # (lon, lat)
    ax.add_collection(PolyCollection(rings, facecolors=cmap(norm(when), alpha=0.15),
                                     edgecolors=cmap(norm(when)), linewidths=1.0))
    ax.plot(path[:, 1], path[:, 0], color="0.25", lw=1.0, label="flight path (body)")
    for n, e in enumerate(ellipses):
        en = e.located.ellipse.polygon(0.95, 36)
        ring = geodetic_from_enu(np.column_stack([en, np.full(len(en), e.located.point.value[2])]),
                                 origin)
        ax.plot(ring[:, 1], ring[:, 0], color="tab:red", lw=0.6, alpha=0.8,
                label="95 % ellipses of the image's corners" if n == 0 else None)
    cams = np.array([geodetic_from_enu(f.camera_w, origin) for f in fps])
    ax.scatter(cams[:, 1], cams[:, 0], c=when, cmap=cmap, norm=norm, s=14, zorder=3,
               edgecolors="k", linewidths=0.4, label="camera at each footprint")
    ax.plot(origin.lon, origin.lat, "k+", ms=10, label="origin (first 3-D fix)")
    lon = np.concatenate([r[:, 0] for r in rings] + [path[:, 1]])
    lat = np.concatenate([r[:, 1] for r in rings] + [path[:, 0]])
    pad = 0.05 * max(np.ptp(lon), np.ptp(lat))
    ax.set_xlim(lon.min() - pad, lon.max() + pad)
    ax.set_ylim(lat.min() - pad, lat.max() + pad)
    ax.set_aspect(1.0 / np.cos(np.radians(origin.lat)))  # equal metres east and north
    from matplotlib.ticker import FormatStrFormatter, MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(4))
    ax.xaxis.set_major_formatter(FormatStrFormatter("%.4f"))
    ax.yaxis.set_major_formatter(FormatStrFormatter("%.4f"))
    ax.set_xlabel("longitude [deg]")
    ax.set_ylabel("latitude [deg]")
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax, label="time from the log's start [s]", shrink=0.8)
    # a 10 m scale bar, east from the lower left corner
    x0, y0 = ax.get_xlim()[0] + pad, ax.get_ylim()[0] + pad / 2
    e10 = geodetic_from_enu(np.array([10.0, 0.0, 0.0]), origin)[1] - origin.lon
    ax.plot([x0, x0 + e10], [y0, y0], "k-", lw=3)
    ax.text(x0 + e10 / 2, y0 + pad / 6, "10 m", ha="center", va="bottom")
    ax.set_title(f"camera footprints every {EVERY:g} s, ArduPilot log171\ncamera "
                 f"{np.degrees(GIMBAL[1]):.0f} deg down, ground plane at the origin's height\n"
                 f"GSD at the image's centre {gsd.min() * 100:.1f} to {gsd.max() * 100:.1f} "
                 "cm/px\ncorners' 95 % ellipses: the log's GPS accuracy, 0.5/2 deg attitude, "
                 "0.2 deg encoders", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    print(f"wrote {save(fig, sys.argv[1], dpi=110, fmt=fmt)}")
