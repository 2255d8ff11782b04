"""Commands on the Earth (gimbalpin.cli.geo): ``aim --target-geo`` is the aim at the same point
given in W; ``locate``'s geodetic answer is its W answer converted independently (the WGS-84
closed form by hand, not pymap3d); ``track``'s geodetic columns are its W columns converted, the
existing columns unchanged; W's origin from --origin, a state file's or a flight's own; one-line
errors naming the option."""

from __future__ import annotations

import csv
import json

import numpy as np
import pymap3d
import pytest

import gimbalpin as gp
from cli_runs import one_line_error, run_json, write
from gimbalpin.bench.track_cases import orbit_flight
from gimbalpin.cli import main
from gimbalpin.conventions import R_ENU_NED
from gimbalpin.flight.series import STATE_COLUMNS, state_columns
from gimbalpin.flight.sources import read_flight

A, F = 6378137.0, 1.0 / 298.257223563  # WGS-84 (stated by the standard, not imported)
ORIGINS = [(47.397742, 8.545594, 488.0, "AMSL"), (-35.3632621, 149.1652374, 584.0, "AMSL"),
           (64.1, -21.9, 35.0, "ellipsoid"), (0.3, 179.99, -12.0, "AMSL")]
STATE = {"body": {"position": [400.0, -250.0, 120.0], "rpy": [0.17, 0.09, 0.70],
                  "linear_velocity": [6.1, 5.1, 0.5], "angular_velocity": [0.05, -0.02, 0.15]},
         "gimbal": {"yaw": 0.3, "pitch": 0.6, "yaw_rate": 0.2, "pitch_rate": -0.1}}


def ecef(lat, lon, h):
    """(N, 3) ECEF [m] of the ellipsoid's closed form."""
    e2 = F * (2 - F)
    lat, lon, h = np.radians(np.atleast_1d(lat)), np.radians(np.atleast_1d(lon)), np.atleast_1d(h)
    n = A / np.sqrt(1 - e2 * np.sin(lat) ** 2)
    return np.column_stack([(n + h) * np.cos(lat) * np.cos(lon), (n + h) * np.cos(lat)
                            * np.sin(lon), (n * (1 - e2) + h) * np.sin(lat)])


def ecef_of_w(p_w, origin):
    """(N, 3) ECEF [m] of points in W (ENU about ``origin``): the origin's plus R^T p."""
    lat, lon = np.radians(origin[0]), np.radians(origin[1])
    sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
    R = np.array([[-so, co, 0.0], [-sl * co, -sl * so, cl], [cl * co, cl * so, sl]])
    return ecef(*origin[:3]) + np.atleast_2d(p_w) @ R


def txt(values):
    """Numbers as the command line takes them, exactly (repr of each float)."""
    return [repr(float(x)) for x in values]


def origin_block(o):
    return {"lat": o[0], "lon": o[1], "height": o[2], "datum": o[3]}


def numbers(x, path=""):
    """Every number of a JSON value, by its path (None and strings kept as they are)."""
    if isinstance(x, dict):
        return {k: v for key, val in x.items() for k, v in numbers(val, f"{path}.{key}").items()}
    if isinstance(x, list):
        return {k: v for i, val in enumerate(x) for k, v in numbers(val, f"{path}[{i}]").items()}
    return {path: x}


# ------------------------------------------------------------------ aim


@pytest.mark.parametrize("origin", ORIGINS)
def test_aim_target_geo_is_the_aim_at_the_same_point_in_w(tmp_path, capsys, origin):
    rng = np.random.default_rng(int(abs(origin[1]) * 100))
    for _ in range(3):
        # ahead of the body (heading 0.70 rad from east), below it: within the gimbal's reach
        bearing, distance = 0.70 + rng.uniform(-0.8, 0.8), rng.uniform(200, 3000)
        east, north = 400 + distance * np.cos(bearing), -250 + distance * np.sin(bearing)
        geo = pymap3d.enu2geodetic(east, north, rng.uniform(-80, 20), *origin[:3])
        speed = rng.uniform(-5, 5, 3).tolist()
        given = ["--target-geo", *txt(geo), "--target-velocity", *txt(speed)]
        # the file's origin, or --origin (--datum): the same aim
        in_file = write(tmp_path, dict(STATE, origin=origin_block(origin)))
        a = run_json(capsys, ["aim", in_file, *given, "--json"])
        b = run_json(capsys, ["aim", write(tmp_path, STATE, "bare.json"), *given, "--origin",
                              *txt(origin[:3]), "--datum", origin[3], "--json"])
        assert a == b
        # the point in W, placed independently (pymap3d called here; and by hand below)
        p_w = np.array(pymap3d.geodetic2enu(*geo, *origin[:3]), dtype=float)
        in_w = dict(STATE, origin=origin_block(origin),
                    point={"position": p_w.tolist(), "velocity": speed})
        c = run_json(capsys, ["aim", write(tmp_path, in_w, "w.json"), "--json"])
        na, nc = numbers(a), numbers(c)
        assert na.keys() == nc.keys()
        for key in na:
            if isinstance(na[key], float):
                tol = 1e-9 if key.endswith("geodetic.height") else 1e-12  # (its round trip)
                assert abs(na[key] - nc[key]) <= tol, (key, na[key], nc[key])
            else:
                assert na[key] == nc[key], key
        np.testing.assert_allclose(ecef_of_w(a["target"]["position"], origin),
                                   ecef(*geo), rtol=0, atol=1e-6)
        g = a["target"]["geodetic"]
        assert g["datum"] == origin[3]
        np.testing.assert_allclose([g["lat"], g["lon"]], geo[:2], rtol=0, atol=1e-11)
        assert abs(g["height"] - geo[2]) < 1e-6


def test_aim_without_an_origin_and_its_errors(tmp_path, capsys):
    with_point = dict(STATE, point={"position": [420.0, -230.0, 0.0]})
    res = run_json(capsys, ["aim", write(tmp_path, with_point), "--json"])
    assert res["target"]["geodetic"] is None  # no origin: W only
    assert main(["aim", write(tmp_path, with_point)]) == 0
    assert "on the Earth" not in capsys.readouterr().out
    placed = dict(with_point, origin=origin_block(ORIGINS[0]))
    assert main(["aim", write(tmp_path, placed)]) == 0
    assert "target on the Earth: latitude +47.39" in capsys.readouterr().out
    bare = write(tmp_path, STATE, "bare.json")
    one_line_error(capsys, ["aim", bare, "--target-geo", "47.4", "8.5", "480"],
                   "--target-geo", "pass --origin LAT LON ALT")
    one_line_error(capsys, ["aim", bare, "--target-geo", "95", "8.5", "480", "--origin",
                            "47.4", "8.5", "400"], "--target-geo", "latitude within [-90, 90]")
    one_line_error(capsys, ["aim", bare, "--target-geo", "47.4", "8.5", "480", "--origin",
                            "47.4", "400", "400"], "--origin", "LON")
    one_line_error(capsys, ["aim", bare, "--target-geo", "47.4", "8.5", "480", "--datum",
                            "AMSL"], "--datum", "given with --origin")
    one_line_error(capsys, ["aim", write(tmp_path, with_point, "p.json"), "--target-velocity",
                            "1", "0", "0"], "--target-velocity", "given with --target-geo")
    one_line_error(capsys, ["aim", bare, "--target-geo", "47.4", "8.5", "480", "--origin",
                            "47.4", "8.5", "400", "--datum", "geoid"], "--datum")


def test_a_user_origin_other_than_the_files_is_used_and_said(tmp_path, capsys):
    path = write(tmp_path, dict(STATE, origin=origin_block(ORIGINS[0])))
    given = ["--target-geo", "47.4", "8.55", "480"]
    assert main(["aim", path, *given, "--origin", "47.398", "8.545594", "488", "--json"]) == 0
    out = capsys.readouterr()
    res = json.loads(out.out)
    lines = out.err.strip().splitlines()
    assert len(lines) == 1 and "--origin (47.3980000 deg" in lines[0] and (
        "W is taken about --origin" in lines[0]), out.err
    expected = pymap3d.geodetic2enu(47.4, 8.55, 480.0, 47.398, 8.545594, 488.0)
    np.testing.assert_allclose(res["target"]["position"], expected, rtol=0, atol=1e-9)
    assert main(["aim", path, *given, "--origin", *map(str, ORIGINS[0][:3]), "--json"]) == 0
    assert capsys.readouterr().err == ""  # the same origin: nothing said


# ------------------------------------------------------------------ locate


@pytest.mark.parametrize("origin", ORIGINS)
def test_locate_on_the_earth_is_the_local_answer_converted(tmp_path, capsys, origin):
    path = write(tmp_path, dict(STATE, origin=origin_block(origin)))
    rng = np.random.default_rng(int(abs(origin[0]) * 10))
    for _ in range(4):
        pixel = [repr(float(x)) for x in (rng.uniform(100, 1800), rng.uniform(600, 1000))]
        height = repr(float(rng.uniform(-30, 30)))
        res = run_json(capsys, ["locate", path, "--pixel", *pixel, "--pixel-rate", "12", "-7",
                                "--ground-height", height, "--json"])
        local = run_json(capsys, ["locate", write(tmp_path, STATE, "bare.json"), "--pixel",
                                  *pixel, "--pixel-rate", "12", "-7", "--ground-height", height,
                                  "--json"])
        assert local["geodetic"] is None and local["velocity_ned"] is None
        assert {k: res[k] for k in local if local[k] is not None} == {
            k: v for k, v in local.items() if v is not None}  # the W answer unchanged
        for key, p_w in (("geodetic", res["point"]["position"]),
                         ("camera_geodetic", res["camera_position"])):
            g = res[key]
            assert g["datum"] == origin[3]
            gap = np.linalg.norm(ecef(g["lat"], g["lon"], g["height"]) - ecef_of_w(p_w, origin))
            assert gap < 1e-6, (key, gap)  # the must-hold is 1 mm
        v = np.array(res["point"]["velocity"])
        assert res["velocity_enu"] == v.tolist()
        assert res["velocity_ned"] == [v[1], v[0], -v[2]]
        np.testing.assert_array_equal(R_ENU_NED @ v, res["velocity_ned"])


def test_locate_ground_amsl_is_the_plane_below_the_origin(tmp_path, capsys):
    origin = ORIGINS[0]
    path = write(tmp_path, dict(STATE, origin=origin_block(origin)))
    amsl = run_json(capsys, ["locate", path, "--pixel", "900", "800", "--ground-amsl", "470.5",
                             "--json"])
    in_w = run_json(capsys, ["locate", path, "--pixel", "900", "800", "--ground-height",
                             repr(470.5 - origin[2]), "--json"])
    assert amsl["ground_amsl"] == 470.5 and in_w["ground_amsl"] is None
    assert {k: v for k, v in amsl.items() if k != "ground_amsl"} == {
        k: v for k, v in in_w.items() if k != "ground_amsl"}
    assert amsl["ground_height"] == 470.5 - origin[2]
    # W's plane is tangent at the origin: the point's height AMSL is above 470.5 by d^2 / (2 R)
    d = np.hypot(*amsl["point"]["position"][:2])
    assert amsl["geodetic"]["height"] - 470.5 == pytest.approx(d * d / (2 * 6.371e6), rel=0.01)
    assert main(["locate", path, "--pixel", "900", "800", "--ground-amsl", "470.5"]) == 0
    text = capsys.readouterr().out.splitlines()
    assert len(text) == 2 and text[1].startswith("  on the Earth: latitude +47.")
    bare = write(tmp_path, STATE, "bare.json")
    one_line_error(capsys, ["locate", bare, "--pixel", "900", "800", "--ground-amsl", "470"],
                   "--ground-amsl", "pass --origin")
    one_line_error(capsys, ["locate", bare, "--pixel", "900", "800", "--ground-amsl", "470",
                            "--origin", "47.4", "8.5", "480", "--datum", "ellipsoid"],
                   "--ground-amsl", "AMSL", "no geoid model")
    one_line_error(capsys, ["locate", bare, "--pixel", "900", "800", "--ground-amsl", "470",
                            "--ground-height", "2"], "not allowed with")


@pytest.mark.parametrize(("block", "field"), [
    ('{"lat": 47.4, "lon": 8.5}', "origin.height"),
    ('{"lat": 47.4, "lon": 8.5, "height": 400, "alt": 3}', "origin.alt"),
    ('{"lat": true, "lon": 8.5, "height": 400}', "origin.lat"),
    ('{"lat": "47.4", "lon": 8.5, "height": 400}', "origin.lat"),
    ('{"lat": 47.4, "lon": 8.5, "height": 1e400}', "origin.height"),
    ('{"lat": 47.4, "lon": 8.5, "lon": 8.6, "height": 400}', "origin.lon"),
    ('{"lat": 91.0, "lon": 8.5, "height": 400}', "origin.lat"),
    ('{"lat": 47.4, "lon": 8.5, "height": 400, "datum": "WGS84"}', "origin.datum"),
    ('{"lat": 47.4, "lon": 8.5, "height": 400, "datum": 1}', "origin.datum"),
    ("[47.4, 8.5, 400]", "origin")])
def test_a_bad_origin_block_is_one_line_naming_its_field(tmp_path, capsys, block, field):
    path = tmp_path / "o.json"
    path.write_text(json.dumps(dict(STATE, origin=0)).replace('"origin": 0', f'"origin": {block}'))
    for argv in (["locate", str(path), "--pixel", "900", "800"],
                 ["aim", str(path), "--target-geo", "47.4", "8.5", "400"]):
        err = one_line_error(capsys, argv, field)
        assert f"error: {field}" in err, err


# ------------------------------------------------------------------ track


def states_csv(tmp_path, series):
    """The series as a states CSV (its gimbal columns: ignored by track)."""
    cols = state_columns(series)
    path = tmp_path / "states.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(STATE_COLUMNS)
        w.writerows(zip(*(cols[c] for c in STATE_COLUMNS), strict=True))
    return str(path)


def test_track_geodetic_columns_are_the_w_columns_converted(tmp_path, capsys):
    origin = ORIGINS[1]
    series = orbit_flight(120)
    flight = states_csv(tmp_path, series)
    plain, geo_csv = tmp_path / "plain.csv", tmp_path / "geo.csv"
    target_geo = pymap3d.enu2geodetic(2.0, 3.0, 0.0, *origin[:3])
    p_w = np.array(pymap3d.geodetic2enu(*target_geo, *origin[:3]), dtype=float)
    a = run_json(capsys, ["track", flight, "--target", *txt(p_w.tolist()), "--out",
                          str(plain), "--json"])
    assert a["geodetic"] is None  # a states CSV has no origin
    b = run_json(capsys, ["track", flight, "--target-geo", *txt(target_geo), "--origin",
                          *txt(origin[:3]), "--out", str(geo_csv), "--json"])
    assert {k: v for k, v in a.items() if k != "geodetic"} == {
        k: v for k, v in b.items() if k != "geodetic"}
    rows_a, rows_b = (list(csv.DictReader(p.open())) for p in (plain, geo_csv))
    names = ["target_latitude", "target_longitude", "target_altitude_amsl", "camera_latitude",
             "camera_longitude", "camera_altitude_amsl"]
    assert list(rows_b[0]) == [*rows_a[0], *names]  # appended, the rest unchanged
    assert all(ra == {k: rb[k] for k in ra} for ra, rb in zip(rows_a, rows_b, strict=True))
    g = np.array([[float(r[n]) for n in names] for r in rows_b])
    target = np.array([[float(r[f"target_{c}"]) for c in "xyz"] for r in rows_b])
    gap = np.linalg.norm(ecef(*g[:, :3].T) - ecef_of_w(target, origin), axis=1)
    assert gap.max() < 1e-6
    # the camera: the optical frame's origin with the reported (limited) feed-forward gimbal
    rig = gp.Rig.default()
    for k in range(0, len(rows_b), 17):
        r = rows_b[k]
        st = gp.State(series.states.p_b_w[k], series.states.R_wb[k],
                      gimbal_yaw=float(r["feedforward_limited_gimbal_yaw"]),
                      gimbal_pitch=float(r["feedforward_limited_gimbal_pitch"]))
        cam = gp.camera_motion(rig, st).optical.p_f_w  # the single-state path
        gap = np.linalg.norm(ecef(*g[k, 3:]) - ecef_of_w(cam, origin))
        assert gap < 1e-6, gap
    s = b["geodetic"]
    assert s["origin"] == {"lat": origin[0], "lon": origin[1], "height": origin[2],
                           "datum": "AMSL"}
    for key, row in (("target_start", 0), ("target_end", -1)):
        assert [s[key]["lat"], s[key]["lon"], s[key]["height"]] == g[row, :3].tolist()
    for key, row in (("camera_start", 0), ("camera_end", -1)):
        assert [s[key]["lat"], s[key]["lon"], s[key]["height"]] == g[row, 3:].tolist()
    assert main(["track", flight, "--target-geo", *txt(target_geo), "--out",
                 str(geo_csv)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--target-geo" in err and "pass --origin" in err and "\n" not in err


def test_track_a_log_about_its_own_origin(tmp_path, capsys):
    from dataflash_logs import KNOWN_ORIGIN, write_known_log

    log = write_known_log(tmp_path / "known.bin", seconds=4.0)
    geo = pymap3d.enu2geodetic(30.0, -20.0, -5.0, *KNOWN_ORIGIN)
    out = tmp_path / "t.csv"
    res = run_json(capsys, ["track", str(log), "--target-geo", *txt(geo), "--out",
                            str(out), "--json"])
    series = read_flight(log, rate=50.0)
    own = (*series.origin, series.datum)
    assert res["geodetic"]["origin"] == origin_block(own)
    np.testing.assert_allclose(ecef_of_w(res["target"]["position"], own), ecef(*geo), rtol=0,
                               atol=1e-6)
    rows = list(csv.DictReader(out.open()))
    assert float(rows[0]["target_altitude_amsl"]) == pytest.approx(geo[2], abs=1e-6)
    # --origin overrides the log's own, said in one warning line
    assert main(["track", str(log), "--target-geo", *txt(geo), "--origin",
                 *txt((own[0] + 1e-4, own[1], own[2])), "--out", str(out),
                 "--json"]) == 0
    err = capsys.readouterr().err
    assert "differs from the flight's own origin" in err and "W is taken about --origin" in err


def test_live_track_places_the_target_about_the_vehicles_origin(capsys):
    """``track LINK --target-geo``: placed about the GPS_GLOBAL_ORIGIN the vehicle sends."""
    pytest.importorskip("pymavlink")
    import threading

    from mavlink_sim import ORIGIN_E7, Autopilot, free_udp_port

    port = free_udp_port()
    sim = Autopilot(port, 2.2)
    threading.Timer(0.2, sim.start).start()
    try:
        res = run_json(capsys, ["track", f"udpin:127.0.0.1:{port}", "--target-geo", "-35.3633",
                                "149.1653", "584", "--duration", "1.8", "--json"])
    finally:
        sim.stop.set()
        sim.join(5.0)
    origin = (ORIGIN_E7[0] * 1e-7, ORIGIN_E7[1] * 1e-7, ORIGIN_E7[2] * 1e-3)
    assert res["commands"] >= 5 and res["no_origin"] == 0
    np.testing.assert_allclose(res["target_w"], pymap3d.geodetic2enu(-35.3633, 149.1653, 584.0,
                                                                     *origin), rtol=0, atol=1e-6)
    np.testing.assert_allclose(ecef_of_w(res["target_w"], origin),
                               ecef(-35.3633, 149.1653, 584.0), rtol=0, atol=1e-6)
