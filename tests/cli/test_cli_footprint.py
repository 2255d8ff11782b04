"""``gimbalpin footprint`` and ``locate --dem``: the files checked by the test's own reading of
RFC 7946 (closed rings, counter-clockwise exteriors, [lon, lat] order, no crossing) and of KML,
their corners the located corners of the image (the library's locate, converted by pymap3d),
per photo at a log's triggers or every S seconds, on an SRTM tile against the exact
intersection, both files or neither, and one-line errors."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pymap3d
import pytest

import gimbalpin as gp
from ardupilot_data import LOG171, needs_log171
from cli_runs import one_line_error, write
from dataflash_logs import KNOWN_ORIGIN, write_known_log
from dem_files import geodetic_truth, relief_tile
from gimbalpin.cli import main
from gimbalpin.earth.dem import DemTerrain
from gimbalpin.earth.geodetic import GeodeticOrigin
from gimbalpin.earth.srtm import read_hgt
from gimbalpin.flight.sources import read_flight
from gimbalpin.flight.triggers import read_camera_triggers
from gimbalpin.scenario import load_scenario
from gimbalpin.sensor.footprint import footprint
from gimbalpin.sensor.locate import locate

ORIGIN = (47.397742, 8.545594, 488.0)
STATE = {"body": {"position": [40.0, -25.0, 90.0], "rpy": [0.05, -0.02, 0.7],
                  "linear_velocity": [6.1, 5.1, 0.5], "angular_velocity": [0.05, -0.02, 0.15]},
         "gimbal": {"yaw": 0.3, "pitch": 0.9, "yaw_rate": 0.2, "pitch_rate": -0.1},
         "point": {"position": [60.0, 10.0, 0.0]},
         "origin": {"lat": ORIGIN[0], "lon": ORIGIN[1], "height": ORIGIN[2], "datum": "AMSL"}}
KML = "{http://www.opengis.net/kml/2.2}"
try:
    from shapely.geometry import shape
except ImportError:  # pragma: no cover - not a test dependency
    shape = None


# ------------------------------------------------------------------ RFC 7946, the test's own


def _position(p, three):
    assert isinstance(p, list) and len(p) == (3 if three else 2), p
    assert all(isinstance(x, int | float) and not isinstance(x, bool) for x in p), p
    assert -180.0 <= p[0] <= 180.0 and -90.0 <= p[1] <= 90.0, p  # [lon, lat]
    assert all(round(x, 9) == x for x in p[:2]), p  # at most 9 decimals, as written


def _crossings(ring):
    def side(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    m, n = len(ring), 0
    for i in range(m):
        for j in range(i + 2, m):
            if i == 0 and j == m - 1:
                continue
            a, b, c, d = ring[i], ring[(i + 1) % m], ring[j], ring[(j + 1) % m]
            n += side(a, b, c) * side(a, b, d) < 0 and side(c, d, a) * side(c, d, b) < 0
    return n


def check_rfc7946(doc, three=False):
    """RFC 7946's rules as this test reads them; returns the features by kind."""
    assert doc["type"] == "FeatureCollection" and "crs" not in doc  # 7946 drops "crs"
    by = {}
    for f in doc["features"]:
        assert f["type"] == "Feature" and isinstance(f["properties"], dict)
        g = f["geometry"]
        if g["type"] == "Polygon":
            assert len(g["coordinates"]) == 1  # an exterior, no holes
            ring = g["coordinates"][0]
            assert len(ring) >= 4 and ring[0] == ring[-1]  # a closed linear ring
            for p in ring:
                _position(p, three)
            xy = np.array([p[:2] for p in ring[:-1]])
            area = 0.5 * np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1)
                                * xy[:, 1])
            assert area > 0, "the exterior ring is counter-clockwise (right-hand rule)"
            assert _crossings(xy) == 0
            if shape is not None:  # a second opinion where shapely (GEOS) is installed
                geometry = shape(g)
                assert geometry.is_valid and geometry.exterior.is_ccw
        elif g["type"] == "LineString":
            assert len(g["coordinates"]) >= 2
            for p in g["coordinates"]:
                _position(p, three)
        else:
            assert g["type"] == "Point"
            _position(g["coordinates"], three)
        by.setdefault(f["properties"]["kind"], []).append(f)
    return by


def read_geojson(path):
    def no_constant(name):
        raise AssertionError(f"{name} is not JSON")

    return json.loads(path.read_text(), parse_constant=no_constant)


def check_kml(path):
    """The KML's placemarks: (name, kind, (K, 2 or 3) coordinates) each; rings checked."""
    root = ET.parse(path).getroot()
    assert root.tag == f"{KML}kml"
    out = []
    for pm in root.iter(f"{KML}Placemark"):
        name = pm.find(f"{KML}name").text
        for kind in ("Polygon", "LineString", "Point"):
            g = pm.find(f".//{KML}{kind}")
            if g is not None:
                text = g.find(f".//{KML}coordinates").text.split()
                c = np.array([[float(x) for x in t.split(",")] for t in text])
                if kind == "Polygon":
                    assert np.array_equal(c[0], c[-1]) and len(c) >= 4
                    xy = c[:-1, :2]
                    assert np.sum(xy[:, 0] * np.roll(xy[:, 1], -1)
                                  - np.roll(xy[:, 0], -1) * xy[:, 1]) > 0
                out.append((name, kind, c))
    return out


def image_corners(k):
    u1, v1 = np.nextafter(k.width - 0.5, 0.0), np.nextafter(k.height - 0.5, 0.0)
    return [(-0.5, -0.5), (u1, -0.5), (u1, v1), (-0.5, v1)]


# ------------------------------------------------------------------ the command


def test_a_state_files_footprint_is_valid_geojson_whose_corners_are_located(tmp_path, capsys):
    path = write(tmp_path, STATE)
    out, kml = tmp_path / "f.geojson", tmp_path / "f.kml"
    assert main(["footprint", path, "--geojson", str(out), "--kml", str(kml)]) == 0
    said = capsys.readouterr()
    assert said.out.startswith(f"wrote {out} and {kml}: 1 footprint(s) on the plane z = 0 m")
    by = check_rfc7946(read_geojson(out))
    assert sorted(by) == ["footprint", "target"]
    poly = np.array(by["footprint"][0]["geometry"]["coordinates"][0])
    rig = gp.Rig.default()
    state = load_scenario(path).state
    # each corner of the image, located on the same ground, is a vertex of the written ring
    for uv in image_corners(rig.intrinsics):
        p = locate(rig, state, uv).point_w
        lat, lon, _ = pymap3d.enu2geodetic(*p, *ORIGIN)
        gap = np.min(np.hypot(poly[:, 0] - lon, poly[:, 1] - lat))
        assert gap <= 1e-9, gap  # the file's 9 decimals
    props = by["footprint"][0]["properties"]
    f = footprint(rig, state)
    assert props["gsd_centre"] == pytest.approx(f.gsd[0], abs=1e-6)
    assert props["gsd_bottom_left"] == pytest.approx(f.gsd[4], abs=1e-6)
    assert props["t"] is None and props["simple"] is True and props["clipped"] == 0
    assert props["height_datum"] == "AMSL" and len(props["heights"]) == len(poly)
    tlat, tlon, _ = pymap3d.enu2geodetic(60.0, 10.0, 0.0, *ORIGIN)  # the state's point
    assert by["target"][0]["geometry"]["coordinates"] == pytest.approx([tlon, tlat], abs=1e-9)
    placemarks = check_kml(kml)
    assert [k for _, k, _ in placemarks] == ["Polygon", "Point"]
    assert np.max(np.abs(placemarks[0][2] - poly)) == 0.0  # the same ring in both files


def test_an_ellipsoidal_origin_writes_heights_as_the_third_coordinate(tmp_path, capsys):
    data = dict(STATE, origin={"lat": 64.1, "lon": -21.9, "height": 35.0, "datum": "ellipsoid"})
    out = tmp_path / "e.geojson"
    assert main(["footprint", write(tmp_path, data), "--geojson", str(out),
                 "--ground-height", "-2.5"]) == 0
    by = check_rfc7946(read_geojson(out), three=True)
    ring = np.array(by["footprint"][0]["geometry"]["coordinates"][0])
    assert np.allclose(ring[:, 2], 35.0 - 2.5, atol=2.0)  # on the plane, curving below W's
    assert "heights m" not in capsys.readouterr().out


def test_per_photo_at_a_logs_triggers_and_every_s_seconds(tmp_path, capsys):
    pytest.importorskip("pymavlink")
    log = write_known_log(tmp_path / "k.bin")
    out, kml = tmp_path / "t.geojson", tmp_path / "t.kml"
    assert main(["footprint", str(log), "--at-triggers", "--gimbal-from-log",
                 "--geojson", str(out), "--kml", str(kml), "--target-geo",
                 str(KNOWN_ORIGIN[0]), str(KNOWN_ORIGIN[1]), "590", "--ground-height",
                 "-20"]) == 0
    said = capsys.readouterr()
    assert "1 trigger(s) left out" in said.err  # the known log's trigger past its end
    by = check_rfc7946(read_geojson(out))
    trig = read_camera_triggers(log)
    series = read_flight(log, gimbal_from_log=True)
    inside = trig.t[(trig.t >= series.log_time[0]) & (trig.t <= series.log_time[-1])]
    fps = by["footprint"]
    assert len(fps) == len(inside) == 10
    assert [f["properties"]["image"] for f in fps] == [f"IMG_{i:04d}.JPG" for i in
                                                        range(1, 11)]
    assert np.allclose([f["properties"]["log_time"] for f in fps], inside, atol=1e-6)
    assert np.allclose([f["properties"]["t"] for f in fps], inside - series.t0, atol=1e-6)
    path = np.array(by["flight_path"][0]["geometry"]["coordinates"])
    lat, lon, _ = pymap3d.enu2geodetic(*series.states.p_b_w.T, *series.origin)
    assert np.max(np.abs(path - np.column_stack([lon, lat]))) <= 6e-10
    assert by["target"][0]["geometry"]["coordinates"] == pytest.approx(
        [KNOWN_ORIGIN[1], KNOWN_ORIGIN[0]], abs=1e-9)
    kinds = [k for _, k, _ in check_kml(kml)]
    assert kinds == ["Polygon"] * 10 + ["LineString", "Point"]
    line = next(c for _, k, c in check_kml(kml) if k == "LineString")
    assert line.shape[1] == 3  # AMSL: KML's absolute altitudes
    every = tmp_path / "e.geojson"
    assert main(["footprint", str(log), "--every", "2.5", "--gimbal-from-log",
                 "--geojson", str(every), "--ground-height", "-20"]) == 0
    t = [f["properties"]["t"] for f in check_rfc7946(read_geojson(every))["footprint"]]
    assert t == pytest.approx(np.arange(len(t)) * 2.5, abs=1e-9) and len(t) == 4


def test_on_an_srtm_tile_locate_and_the_footprint_meet_the_exact_ground(tmp_path, capsys):
    def relief(lat, lon):  # a ridge 200 m high across the tile's middle, on a slope
        return 400.0 + 300.0 * (lat - 47.5) + 200.0 * np.exp(-((lon - 8.5) / 0.01) ** 2)

    tile, _ = relief_tile(tmp_path, 47, 8, 1201, relief)
    origin = GeodeticOrigin(47.5, 8.49, 420.0)
    data = dict(STATE, origin={"lat": 47.5, "lon": 8.49, "height": 420.0})
    data["body"] = dict(STATE["body"], position=[0.0, 0.0, 300.0])
    path = write(tmp_path, data)
    dem = read_hgt(tile)
    rig = gp.Rig.default()
    state = load_scenario(path).state
    m = gp.camera_motion(rig, state)
    o = m.optical.p_f_w
    got = json.loads(_stdout(capsys, ["locate", path, "--pixel", "900", "700", "--dem",
                                      str(tile), "--json"]))
    lib = locate(rig, state, (900, 700), terrain=DemTerrain(dem, origin))
    assert np.max(np.abs(np.array(got["point"]["position"]) - lib.point_w)) <= 1e-9
    t = geodetic_truth(dem, origin, o, lib.ray_w, 3000.0, step=1.0)
    assert abs(got["range"] - t) <= 1e-6  # the must-hold is 1 cm
    assert got["terrain"].startswith("the elevation model N47E008.hgt")
    assert got["ground_height"] == got["point"]["position"][2]
    out = tmp_path / "d.geojson"
    assert main(["footprint", path, "--dem", str(tile), "--geojson", str(out),
                 "--per-side", "8"]) == 0
    assert "on the elevation model N47E008.hgt" in capsys.readouterr().out
    ring = np.array(check_rfc7946(read_geojson(out))["footprint"][0]["geometry"][
        "coordinates"][0])[:-1]
    heights = read_geojson(out)["features"][0]["properties"]["heights"][:-1]
    worst = 0.0
    for lon, lat, h in zip(ring[:, 0], ring[:, 1], heights, strict=True):
        p = np.array(pymap3d.geodetic2enu(lat, lon, h, *origin.as_tuple()))
        d = (p - o) / np.linalg.norm(p - o)
        worst = max(worst, abs(np.linalg.norm(p - o) - geodetic_truth(dem, origin, o, d, 3000.0,
                                                                       step=1.0)))
    assert len(ring) == 32 and worst <= 1e-3  # the file's 9 decimals (0.1 mm) and heights


def _stdout(capsys, argv):
    assert main(argv) == 0, capsys.readouterr().err
    return capsys.readouterr().out


def test_errors_are_one_line_and_write_neither_file(tmp_path, capsys):
    path = write(tmp_path, STATE)
    out, kml = tmp_path / "x.geojson", tmp_path / "x.kml"
    files = ["--geojson", str(out), "--kml", str(kml)]
    one_line_error(capsys, ["footprint", path, "--every", "2", *files], "--every",
                   "a flight")
    no_origin = {k: v for k, v in STATE.items() if k != "origin"}
    one_line_error(capsys, ["footprint", write(tmp_path, no_origin, "n.json"), *files],
                   "--geojson", "--origin")
    one_line_error(capsys, ["footprint", path, *files, "--dem-datum", "AMSL"], "--dem-datum")
    relief_tile(tmp_path, 47, 8, 1201, lambda la, lo: 0.0 * la + 400.0)
    for command in (["footprint", path, *files], ["locate", path, "--pixel", "9", "7"]):
        one_line_error(capsys, [*command, "--dem", str(tmp_path / "N47E008.hgt"),
                                "--dem-datum", "ellipsoid"], "--dem-datum", "AMSL for SRTM")
    up = dict(STATE, gimbal={"yaw": 0.0, "pitch": -0.5})
    one_line_error(capsys, ["footprint", write(tmp_path, up, "u.json"), *files],
                   "sees no ground")
    one_line_error(capsys, ["footprint", path, "--geojson", str(out), "--kml",
                            str(tmp_path / "none" / "x.kml")], "--kml")
    one_line_error(capsys, ["footprint", path, "--geojson", str(out), "--kml", str(out)],
                   "x.geojson")
    assert not out.exists() and not kml.exists()
    pytest.importorskip("pymavlink")
    log = write_known_log(tmp_path / "k.bin")
    one_line_error(capsys, ["footprint", str(log), *files], "--gimbal")
    one_line_error(capsys, ["locate", path, "--pixel", "900", "700", "--dem",
                            str(tmp_path / "none.hgt")], "none.hgt")
    one_line_error(capsys, ["locate", write(tmp_path, no_origin, "n.json"), "--pixel", "9",
                            "7", "--dem", str(tmp_path / "none.hgt")], "--dem", "--origin")
    assert not out.exists() and not kml.exists()


def test_a_run_costlier_than_its_bound_is_refused_naming_its_options(tmp_path, capsys,
                                                                     monkeypatch):
    """--every 0.0021 on log171 wrote 96 366 footprints in 116 s and 5.4 GB: the footprints
    times the border points are bounded, refused after the log is read and before any ray,
    naming --every and --per-side; no file."""
    import gimbalpin.sensor.footprint as fp

    out, kml = tmp_path / "x.geojson", tmp_path / "x.kml"
    files = ["--geojson", str(out), "--kml", str(kml)]
    monkeypatch.setattr(fp, "MAX_BORDER_POINTS", 4 * 25 * 2 - 1)  # two default footprints
    assert main(["footprint", write(tmp_path, STATE), *files]) == 0  # one is within
    out.unlink()
    kml.unlink()
    pytest.importorskip("pymavlink")
    log = write_known_log(tmp_path / "k.bin")
    one_line_error(capsys, ["footprint", str(log), "--gimbal-from-log", "--every", "0.5",
                            *files], "--every with --per-side", "a larger --every",
                   "footprint(s) of 25 a side")
    monkeypatch.setattr(fp, "MAX_BORDER_POINTS", 4 * 25 - 1)
    one_line_error(capsys, ["footprint", write(tmp_path, STATE), *files], "--per-side",
                   "a smaller --per-side", "1 footprint(s) of 25 a side")
    assert not out.exists() and not kml.exists()


def test_the_geojson_of_a_footprint_past_the_horizon_follows_the_arc(tmp_path, capsys):
    data = dict(STATE, gimbal={"yaw": 0.0, "pitch": 0.1})
    out = tmp_path / "h.geojson"
    assert main(["footprint", write(tmp_path, data), "--geojson", str(out), "--max-range",
                 "500"]) == 0
    f = check_rfc7946(read_geojson(out))["footprint"][0]
    assert f["properties"]["clipped"] > 0 and f["properties"]["gsd_top_left"] is None
    ring = np.array(f["geometry"]["coordinates"][0])
    h = np.array(f["properties"]["heights"])
    p = np.column_stack(pymap3d.geodetic2enu(ring[:, 1], ring[:, 0], h, *ORIGIN))
    o = gp.camera_motion(gp.Rig.default(), load_scenario(write(tmp_path, data)).state
                         ).optical.p_f_w
    assert np.max(np.abs(p[:, 2])) <= 1e-4  # on the plane z = 0
    r = np.linalg.norm(p - o, axis=1)  # from the camera
    assert np.sum(np.abs(r[:-1] - 500.0) <= 1e-3) == f["properties"]["clipped"]
    assert r.max() <= 500.0 + 1e-3


@needs_log171
def test_the_shared_ardupilot_flight_every_five_seconds(tmp_path, capsys):
    out, kml = tmp_path / "a.geojson", tmp_path / "a.kml"
    assert main(["footprint", str(LOG171), "--gimbal", "0,1.1", "--every", "5", "--geojson",
                 str(out), "--kml", str(kml)]) == 0
    said = capsys.readouterr()
    by = check_rfc7946(read_geojson(out))
    n = len(by["footprint"])
    # the samples on the ground before take-off, the camera below W's plane, are left out
    assert "without a footprint, left out" in said.err and 30 <= n <= 42
    assert f"{n} footprint(s) on the plane z = 0 m" in said.out
    series = read_flight(LOG171, gimbal=(0.0, 1.1))
    lon0, lat0 = series.origin[1], series.origin[0]
    for f in by["footprint"]:  # within 100 m of the origin: the flight is 80 m x 35 m
        ring = np.array(f["geometry"]["coordinates"][0])
        assert np.all(np.hypot((ring[:, 0] - lon0) * 91_000, (ring[:, 1] - lat0) * 111_000)
                      < 150.0)
    assert len(check_kml(kml)) == n + 1
