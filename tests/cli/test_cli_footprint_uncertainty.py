"""``gimbalpin footprint`` with input errors: each footprint's corner ellipses in the GeoJSON
(valid by the suite's own RFC 7946 reading) and the KML, equal to the library's
locate_uncertainty at the corner pixels' centres on the same ground (plane, SRTM tile), the
95 % ring GroundEllipse.polygon through geodetic_from_enu to the file's 1e-9 deg; a flight's
own errors (--uncertainty-from-log) read as log_errors gives them, the file's filling the rest;
malformed inputs refused in one line."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_cli_footprint import check_kml, check_rfc7946, read_geojson

import gimbalpin as gp
from ardupilot_data import LOG171, needs_log171
from cli_runs import one_line_error, write
from dem_files import relief_tile
from gimbalpin.cli import main
from gimbalpin.earth.dem import DemTerrain
from gimbalpin.earth.geodetic import GeodeticOrigin, geodetic_from_enu
from gimbalpin.earth.srtm import read_hgt
from gimbalpin.flight.geotag import states_at
from gimbalpin.flight.log_errors import log_errors
from gimbalpin.flight.log_errors_blocks import resample
from gimbalpin.flight.sources import read_flight
from gimbalpin.scenario import load_scenario
from gimbalpin.uncertainty import InputErrors, errors_from_mapping, locate_uncertainty
from log_error_logs import write_px4
from px4_data import DATA, needs_logs

ORIGIN = (47.397742, 8.545594, 488.0)
BLOCK = {"attitude": {"std": [0.2, 0.2, 2.0], "units": "deg"},
         "position": {"std": [1.5, 1.5, 3.0]}, "gimbal": {"std": 0.1, "units": "deg"},
         "intrinsics": {"std": [4, 4, 1, 1]}}
STATE = {"body": {"position": [40.0, -25.0, 90.0], "rpy": [0.05, -0.02, 0.7]},
         "gimbal": {"yaw": 0.3, "pitch": 0.9}, "point": {"position": [60.0, 10.0, 0.0]},
         "origin": {"lat": ORIGIN[0], "lon": ORIGIN[1], "height": ORIGIN[2], "datum": "AMSL"},
         "uncertainty": BLOCK}
S95 = np.sqrt(-2.0 * np.log(0.05))


def corners(k):
    return [(0.0, 0.0), (k.width - 1.0, 0.0), (k.width - 1.0, k.height - 1.0),
            (0.0, k.height - 1.0)]


def check_ellipse(f, ref, origin):
    """The feature is the 95 % ellipse of the library's located corner, to the file's 9
    decimals (the ring) and 6 (the semi-axes)."""
    en = ref.ellipse.polygon(0.95, 36)
    geo = geodetic_from_enu(np.column_stack([en, np.full(len(en), ref.point.value[2])]), origin)
    ring = np.array(f["geometry"]["coordinates"][0])
    assert f["geometry"]["type"] == "Polygon" and ring.shape == (37, 2)
    assert np.max(np.abs(ring - geo[:, [1, 0]])) <= 5.000001e-10
    p = f["properties"]
    assert p["semi_major_m"] == pytest.approx(ref.ellipse.semi_major, abs=1e-6)
    assert p["semi_minor_m"] == pytest.approx(ref.ellipse.semi_minor, abs=1e-6)
    assert p["semi_major_m_95"] == pytest.approx(S95 * ref.ellipse.semi_major, abs=1e-6)
    assert p["azimuth_deg"] == pytest.approx(ref.ellipse.azimuth_deg, abs=1e-6)
    assert p["level"] == 0.95


def test_a_state_files_block_gives_four_corner_ellipses_valid_in_both_files(tmp_path, capsys):
    path = write(tmp_path, STATE)
    out, kml = tmp_path / "f.geojson", tmp_path / "f.kml"
    assert main(["footprint", path, "--geojson", str(out), "--kml", str(kml)]) == 0
    said = capsys.readouterr().out
    assert "4 corner ellipse(s) (95 %): semi-major median" in said
    doc = read_geojson(out)
    by = check_rfc7946(doc)
    assert sorted(by) == ["ellipse", "footprint", "target"]
    rig = gp.Rig.default()
    state = load_scenario(path).state
    errors = errors_from_mapping(BLOCK)
    for f, uv, name in zip(by["ellipse"], corners(rig.intrinsics),
                           ("top_left", "top_right", "bottom_right", "bottom_left"), strict=True):
        assert f["properties"]["corner"] == name and f["properties"]["pixel"] == list(uv)
        ref = locate_uncertainty(rig, state, uv, 0.0, errors, origin=ORIGIN)
        check_ellipse(f, ref, GeodeticOrigin.of(ORIGIN, "AMSL"))
        assert f["properties"]["t"] is None and f["properties"]["footprint"] == 0
    u = doc["gimbalpin"]["uncertainty"]
    assert set(u["sources"]) == set(BLOCK) and u["ellipses"] == 4
    placemarks = check_kml(kml)
    assert [k for _, k, _ in placemarks] == ["Polygon", "Point"] + ["Polygon"] * 4
    for (name, _, c), f in zip(placemarks[2:], by["ellipse"], strict=True):
        assert name.startswith(f["properties"]["corner"] + " 95 % ellipse")
        assert np.max(np.abs(c - np.array(f["geometry"]["coordinates"][0]))) == 0.0


def test_uncertainty_file_replaces_the_state_files_blocks(tmp_path, capsys):
    path = write(tmp_path, STATE)
    over = write(tmp_path, {"position": {"std": 10.0}}, "u.json")
    out = tmp_path / "o.geojson"
    assert main(["footprint", path, "--geojson", str(out), "--uncertainty", over]) == 0
    f = check_rfc7946(read_geojson(out))["ellipse"][2]
    errors = errors_from_mapping({**BLOCK, "position": {"std": 10.0}})
    rig = gp.Rig.default()
    ref = locate_uncertainty(rig, load_scenario(path).state, corners(rig.intrinsics)[2], 0.0,
                             errors, origin=ORIGIN)
    check_ellipse(f, ref, GeodeticOrigin.of(ORIGIN, "AMSL"))
    assert f["properties"]["dominant"] == "position"
    assert read_geojson(out)["gimbalpin"]["uncertainty"]["sources"]["position"].startswith(
        f"--uncertainty {over} over the state file's block")


def test_on_an_srtm_tile_the_corners_are_located_on_the_model(tmp_path, capsys):
    tile, _ = relief_tile(tmp_path, 47, 8, 1201,
                          lambda la, lo: 400.0 + 300.0 * (la - 47.5) + 40.0 * np.sin(lo * 300))
    origin = GeodeticOrigin(47.5, 8.49, 420.0)
    data = dict(STATE, origin={"lat": 47.5, "lon": 8.49, "height": 420.0})
    data["body"] = dict(STATE["body"], position=[0.0, 0.0, 300.0])
    path = write(tmp_path, data)
    out = tmp_path / "d.geojson"
    assert main(["footprint", path, "--dem", str(tile), "--geojson", str(out),
                 "--per-side", "8"]) == 0
    by = check_rfc7946(read_geojson(out))
    rig = gp.Rig.default()
    state = load_scenario(path).state
    terrain = DemTerrain(read_hgt(tile), origin)
    for f, uv in zip(by["ellipse"], corners(rig.intrinsics), strict=True):
        ref = locate_uncertainty(rig, state, uv, 0.0, errors_from_mapping(BLOCK),
                                 terrain=terrain, origin=origin)
        check_ellipse(f, ref, origin)
        assert f["properties"]["height"] == pytest.approx(
            geodetic_from_enu(ref.point.value, origin)[2], abs=1e-4)


def _log_truth(path, series, log_time, file_errors):
    """The merged errors at each time, built here: log_errors on the series, linear between
    its samples (the states' interpolation), its blocks over the file's."""
    le = log_errors(path, series)
    out = []
    for lt in log_time:
        covs = dict(file_errors.covariances) if file_errors is not None else {}
        for b in le.blocks:
            c = resample(series.log_time, getattr(le, b), [lt])[0]
            if np.isfinite(c).all():
                covs[b] = c
        out.append(InputErrors(covs, le.attitude_frame if le.attitude is not None else "world"))
    return le, out


def test_a_flights_own_errors_with_the_files_filling_the_rest(tmp_path, capsys):
    pytest.importorskip("pyulog")
    log = write_px4(tmp_path / "k.ulg")  # attitude, position, velocity errors of its own
    extra = write(tmp_path, {"position": {"std": 100.0}, "gimbal": {"std": 0.2, "units": "deg"}},
                  "u.json")
    out, kml = tmp_path / "l.geojson", tmp_path / "l.kml"
    assert main(["footprint", str(log), "--gimbal", "0,1.2", "--every", "1", "--geojson",
                 str(out), "--kml", str(kml), "--uncertainty", extra,
                 "--uncertainty-from-log"]) == 0, capsys.readouterr().err
    doc = read_geojson(out)
    by = check_rfc7946(doc)
    check_kml(kml)
    series = read_flight(log, gimbal=(0.0, 1.2))
    fps = by["footprint"]
    log_time = np.array([f["properties"]["log_time"] for f in fps])
    assert len(fps) == 4 and len(by["ellipse"]) == 16
    le, truth = _log_truth(log, series, log_time, errors_from_mapping(json.load(open(extra))))
    assert le.blocks == ("attitude", "position", "velocity")
    states = states_at(series, log_time)
    rig = gp.Rig.default()
    origin = GeodeticOrigin.of(series.origin, series.datum)
    for f in by["ellipse"]:
        k = f["properties"]["footprint"]
        assert f["properties"]["log_time"] == log_time[k]
        e = truth[k]
        # the log's own sigmas (not the file's 100 m), the file's gimbal
        assert np.sqrt(e.covariances["position"][0, 0]) < 2.0
        assert e.covariances["gimbal"][0, 0] == pytest.approx(np.radians(0.2) ** 2)
        ref = locate_uncertainty(rig, states[k], f["properties"]["pixel"], 0.0, e,
                                 origin=origin)
        check_ellipse(f, ref, origin)
    src = doc["gimbalpin"]["uncertainty"]["sources"]
    assert src["position"].startswith(f"{log}: vehicle_local_position (eph, epv")
    assert src["position"].endswith(f"where the log gives none, --uncertainty {extra}")
    assert src["gimbal"] == f"--uncertainty {extra}"


def test_refused_in_one_line(tmp_path, capsys):
    path = write(tmp_path, STATE)
    out = str(tmp_path / "x.geojson")
    base = ["footprint", path, "--geojson", out]
    one_line_error(capsys, [*base, "--uncertainty-from-log"], "--uncertainty-from-log")
    bad = write(tmp_path, {"gimbal": {"std": [0.1, 0.1, 0.1]}}, "b.json")
    one_line_error(capsys, [*base, "--uncertainty", bad], "uncertainty.gimbal")
    one_line_error(capsys, [*base, "--uncertainty", write(tmp_path, {"positoin": {"std": 1}},
                                                          "c.json")], "uncertainty")
    one_line_error(capsys, [*base, "--uncertainty", write(tmp_path, {"position": {"std": -1}},
                                                          "d.json")], "uncertainty.position.std")
    only = dict(STATE, uncertainty={"velocity": {"std": 1.0}})
    one_line_error(capsys, ["footprint", write(tmp_path, only, "v.json"), "--geojson", out],
                   "--uncertainty: expected errors of an input the results depend on")
    csv_path = tmp_path / "s.csv"  # a states CSV states no errors of its own
    csv_path.write_text("t,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz,gimbal_yaw,gimbal_pitch,"
                        "gimbal_yaw_rate,gimbal_pitch_rate\n" + "".join(
                            f"{t},{t},0,50,0,0,0,1,1,0,0,0,0,0,0,1.2,0,0\n" for t in range(3)))
    one_line_error(capsys, ["footprint", str(csv_path), "--geojson", out, "--origin", "47",
                            "8", "400", "--uncertainty-from-log"], "states no errors")
    assert not (tmp_path / "x.geojson").exists()


def test_the_ellipses_bound_is_refused_before_any_ray(tmp_path, capsys, monkeypatch):
    pytest.importorskip("pyulog")
    import gimbalpin.flight.uncertain_footprint as uf

    monkeypatch.setattr(uf, "MAX_ELLIPSES", 12)
    log = write_px4(tmp_path / "k.ulg")
    one_line_error(capsys, ["footprint", str(log), "--gimbal", "0,1.2", "--every", "1",
                            "--geojson", str(tmp_path / "x.geojson"), "--uncertainty-from-log"],
                   "--every: expected at most 12 corner ellipses")


@needs_log171
def test_log171s_own_receiver_accuracies(tmp_path, capsys):
    out = tmp_path / "a.geojson"
    assert main(["footprint", str(LOG171), "--gimbal", "0,1.1", "--every", "20", "--geojson",
                 str(out), "--uncertainty-from-log"]) == 0
    doc = read_geojson(out)
    by = check_rfc7946(doc)
    series = read_flight(LOG171, gimbal=(0.0, 1.1))
    fps = by["footprint"]
    log_time = np.array([f["properties"]["log_time"] for f in fps])
    le, truth = _log_truth(LOG171, series, log_time, None)
    assert le.source["position"].startswith("UBX3 instance 0 (hAcc, vAcc")
    assert doc["gimbalpin"]["uncertainty"]["sources"]["position"].startswith(
        f"{LOG171}: UBX3 instance 0")
    states = states_at(series, log_time)
    rig = gp.Rig.default()
    origin = GeodeticOrigin.of(series.origin, series.datum)
    assert len(by["ellipse"]) >= 20
    for f in by["ellipse"][::3]:
        k = f["properties"]["footprint"]
        ref = locate_uncertainty(rig, states[k], f["properties"]["pixel"], 0.0, truth[k],
                                 origin=origin)
        check_ellipse(f, ref, origin)
        assert f["properties"]["dominant"] == "position"  # the only block a point depends on


@needs_logs
def test_a_shared_px4_logs_own_errors(tmp_path, capsys):
    log = DATA / "sample_log_small.ulg"
    out = tmp_path / "p.geojson"
    code = main(["footprint", str(log), "--gimbal", "0,1.3", "--every", "1", "--geojson",
                 str(out), "--ground-height", "-30", "--uncertainty-from-log"])
    assert code == 0, capsys.readouterr().err
    doc = read_geojson(out)
    by = check_rfc7946(doc)
    series = read_flight(log, gimbal=(0.0, 1.3))
    log_time = np.array([f["properties"]["log_time"] for f in by["footprint"]])
    le, truth = _log_truth(log, series, log_time, None)
    # the replay took its horizontal from GPS: the receiver's eph, the EKF's epv
    assert "vehicle_gps_position eph" in doc["gimbalpin"]["uncertainty"]["sources"]["position"]
    states = states_at(series, log_time)
    rig = gp.Rig.default()
    origin = GeodeticOrigin.of(series.origin, series.datum)
    assert len(by["ellipse"]) == 4 * len(log_time) >= 20
    for f in by["ellipse"]:
        k = f["properties"]["footprint"]
        ref = locate_uncertainty(rig, states[k], f["properties"]["pixel"], -30.0, truth[k],
                                 origin=origin)
        check_ellipse(f, ref, origin)
