"""The commands' uncertainty: the state file's block and --uncertainty FILE, first order in
JSON and text, --monte-carlo beside it, and bad blocks refused in one line."""

from __future__ import annotations

import json

import numpy as np
import pytest

import gimbalpin as gp
from cli_runs import one_line_error, run_json, write
from gimbalpin.cli import main
from gimbalpin.uncertainty import InputErrors, locate_uncertainty, pixel_uncertainty
from gimbalpin.uncertainty.aim import aim_uncertainty

STATE = {"body": {"position": [1, 2, 30], "rpy": [0.1, -0.2, 0.7],
                  "linear_velocity": [5, 0, 0], "angular_velocity": [0.02, -0.01, 0.1]},
         "gimbal": {"yaw": 0.3, "pitch": 1.0, "yaw_rate": 0.1, "pitch_rate": 0.0},
         "point": {"position": [-10, 35, 0], "velocity": [0.5, 0.2, 0]},
         "origin": {"lat": 47.397742, "lon": 8.545594, "height": 488.0},
         "uncertainty": {"attitude": {"std": [0.2, 0.2, 2], "units": "deg", "frame": "body"},
                         "position": {"std": [1.5, 1.5, 3]},
                         "gimbal": {"std": 0.1, "units": "deg"},
                         "pixel": {"covariance": [[1, 0.2], [0.2, 2]], "units": "px"},
                         "target": {"std": 0.5, "units": "m"}}}
EXPECTED = InputErrors.from_std("body", attitude=np.radians([0.2, 0.2, 2]),
                                position=[1.5, 1.5, 3], gimbal=np.radians(0.1), target=0.5)
EXPECTED = InputErrors({**EXPECTED.covariances, "pixel": np.array([[1, 0.2], [0.2, 2]])},
                       "body")


def test_locate_gives_the_library_covariance_and_ellipse(tmp_path, capsys):
    rig = gp.Rig.default()
    res = run_json(capsys, ["locate", write(tmp_path, STATE), "--pixel", "100", "400",
                            "--json"])
    u = res["uncertainty"]
    st = gp.State.from_dict(STATE, require_gimbal=True)
    ref = locate_uncertainty(rig, st, (100, 400), 0.0, EXPECTED, origin=(47.397742, 8.545594,
                                                                         488.0))
    np.testing.assert_allclose(u["point"]["covariance"], ref.point.covariance, rtol=1e-12)
    assert u["ellipse"]["semi_major_m"] == pytest.approx(ref.ellipse.semi_major, rel=1e-12)
    assert u["ellipse"]["semi_major_m_95"] == pytest.approx(
        np.sqrt(-2 * np.log(0.05)) * ref.ellipse.semi_major, rel=1e-12)
    ring = np.array(u["ellipse"]["polygon_95_lon_lat"])
    assert ring.shape == (37, 2) and np.all(ring[0] == ring[-1])
    assert abs(ring[:, 1].mean() - res["geodetic"]["lat"]) < 1e-4
    assert set(u["point"]["budget"]) == {"attitude", "position", "gimbal", "pixel"}
    assert "geodetic" in u and u["geodetic"]["std_lat_deg"] > 0
    assert "monte_carlo" not in u


def test_uncertainty_file_overrides_the_state_files_blocks(tmp_path, capsys):
    extra = write(tmp_path, {"position": {"std": 10.0}}, "u.json")
    a = run_json(capsys, ["locate", write(tmp_path, STATE), "--pixel", "100", "400",
                          "--json"])["uncertainty"]
    b = run_json(capsys, ["locate", write(tmp_path, STATE), "--pixel", "100", "400",
                          "--uncertainty", extra, "--json"])["uncertainty"]
    st = gp.State.from_dict(STATE, require_gimbal=True)
    merged = InputErrors({**EXPECTED.covariances, "position": np.eye(3) * 100.0}, "body")
    ref = locate_uncertainty(gp.Rig.default(), st, (100, 400), 0.0, merged)
    np.testing.assert_allclose(b["point"]["covariance"], ref.point.covariance, rtol=1e-12)
    assert a["point"]["budget"]["attitude"]["variance"] == b["point"]["budget"]["attitude"][
        "variance"]
    assert a["point"]["budget"]["position"] != b["point"]["budget"]["position"]


def test_monte_carlo_beside_first_order(tmp_path, capsys):
    res = run_json(capsys, ["locate", write(tmp_path, STATE), "--pixel", "100", "400",
                            "--monte-carlo", "20000", "--json"])
    mc = res["uncertainty"]["monte_carlo"]
    assert mc["samples"] == 20000 and mc["agrees"] and mc["lost"] == 0
    assert main(["locate", write(tmp_path, STATE), "--pixel", "100", "400", "--monte-carlo",
                 "2000"]) == 0
    text = capsys.readouterr().out
    assert "ground ellipse" in text and "Monte Carlo (2000 samples)" in text


def test_velocity_and_aim(tmp_path, capsys):
    rig = gp.Rig.default()
    st = gp.State.from_dict(STATE, require_gimbal=True)
    res = run_json(capsys, ["velocity", write(tmp_path, STATE), "--json", "--monte-carlo",
                            "5000"])
    ref = pixel_uncertainty(rig, st, STATE["point"]["position"], STATE["point"]["velocity"],
                            EXPECTED)
    np.testing.assert_allclose(res["uncertainty"]["pixel"]["covariance"],
                               ref.pixel.covariance, rtol=1e-12)
    np.testing.assert_allclose(res["uncertainty"]["pixel_rate"]["covariance"],
                               ref.pixel_rate.covariance, rtol=1e-12)
    assert res["uncertainty"]["monte_carlo"]["pixel"]["samples"] == 5000
    res = run_json(capsys, ["aim", write(tmp_path, STATE), "--json"])
    ref = aim_uncertainty(rig, st, STATE["point"]["position"], STATE["point"]["velocity"],
                          EXPECTED, current_yaw=True, warn=False)
    np.testing.assert_allclose(res["uncertainty"]["angles"]["covariance"],
                               ref.angles.covariance, rtol=1e-12)
    assert main(["aim", write(tmp_path, STATE)]) == 0
    assert "angles 1-sigma" in capsys.readouterr().out


@pytest.mark.parametrize("block, match", [
    ({"attitud": {"std": 1}}, "uncertainty.attitud"),
    ({"attitude": {"std": 1, "units": "m"}}, "uncertainty.attitude.units"),
    ({"attitude": {"std": -1}}, "uncertainty.attitude.std"),
    ({"attitude": {"std": 1, "covariance": [[1]]}}, "exactly one of"),
    ({"position": {"covariance": [[1, 2], [0, 1]]}}, "symmetric"),
    ({"position": {"covariance": [[1, 2], [2, 1]]}}, "positive semi-definite"),
    ({"position": {"std": 1, "frame": "body"}}, "uncertainty.position.frame"),
    ({"gimbal": {"std": [1, 2, 3, 4], "units": "deg"}}, "uncertainty.gimbal"),
    ({"distortion": {"std": 0.01}}, "uncertainty.distortion"),
    ({"attitude": {"std": 100, "units": "deg"}}, "standard deviations up to"),
])
def test_bad_blocks_are_one_line(tmp_path, capsys, block, match):
    data = dict(STATE, uncertainty=block)
    one_line_error(capsys, ["locate", write(tmp_path, data), "--pixel", "100", "400"], match)


def test_monte_carlo_needs_errors(tmp_path, capsys):
    data = {k: v for k, v in STATE.items() if k != "uncertainty"}
    one_line_error(capsys, ["locate", write(tmp_path, data), "--pixel", "100", "400",
                            "--monte-carlo", "100"], "--monte-carlo")
    assert main(["locate", write(tmp_path, data), "--pixel", "100", "400", "--json"]) == 0
    assert "uncertainty" not in json.loads(capsys.readouterr().out)


def test_locate_velocity_with_its_uncertainty(tmp_path, capsys):
    data = dict(STATE, uncertainty=dict(STATE["uncertainty"], pixel_rate={"std": 2.0},
                                        body_rate={"std": 0.5, "units": "deg/s"}))
    res = run_json(capsys, ["locate", write(tmp_path, data), "--pixel", "100", "400",
                            "--pixel-rate", "20", "-10", "--monte-carlo", "5000", "--json"])
    st = gp.State.from_dict(STATE, require_gimbal=True)
    errors = InputErrors({**EXPECTED.covariances, "pixel_rate": np.eye(2) * 4.0,
                          "body_rate": np.eye(3) * np.radians(0.5) ** 2}, "body")
    ref = locate_uncertainty(gp.Rig.default(), st, (100, 400), 0.0, errors,
                             pixel_rate=(20, -10))
    u = res["uncertainty"]
    np.testing.assert_allclose(u["velocity"]["covariance"], ref.velocity.covariance,
                               rtol=1e-12)
    assert res["point"]["velocity"] == pytest.approx(ref.velocity.value.tolist(), abs=1e-12)
    assert u["monte_carlo_velocity"]["samples"] == 5000
    assert u["first_order_trusted"] is True


def test_no_pixel_or_a_free_yaw_gives_no_uncertainty_but_the_result(tmp_path, capsys):
    behind = dict(STATE, point={"position": [1, 2, 60]})  # above the drone: behind the camera
    res = run_json(capsys, ["velocity", write(tmp_path, behind), "--json"])
    assert res["uncertainty"]["pixel"] is None and "front" in res["uncertainty"]["reason"]
    assert "velocity_camera" in res["point"]
    below = dict(STATE, body=dict(STATE["body"], rpy=[0, 0, 0.7], linear_velocity=[0, 0, 0],
                                  angular_velocity=[0, 0, 0]),
                 point={"position": [1 + 0.12 * np.cos(0.7) + 0.03 * np.sin(0.7),
                                     2 + 0.12 * np.sin(0.7) - 0.03 * np.cos(0.7), 0.0],
                        "velocity": [0, 0, 0]})
    res = run_json(capsys, ["aim", write(tmp_path, below), "--json"])
    assert res["yaw_free"] and res["uncertainty"]["angles"] is None
    assert "free" in res["uncertainty"]["reason"]


def test_locate_on_an_srtm_tile_with_its_uncertainty(tmp_path, capsys):
    """--dem with errors: the library's covariance on the same DEM, and the Monte Carlo's
    samples met on the model (agreeing)."""
    from dem_files import relief_tile
    from gimbalpin.earth.dem import DemTerrain
    from gimbalpin.earth.geodetic import GeodeticOrigin
    from gimbalpin.earth.srtm import read_hgt

    def relief(lat, lon):  # a slope and a ridge
        return 400.0 + 300.0 * (lat - 47.5) + 200.0 * np.exp(-((lon - 8.5) / 0.01) ** 2)

    tile, _ = relief_tile(tmp_path, 47, 8, 1201, relief)
    data = dict(STATE, origin={"lat": 47.5, "lon": 8.49, "height": 420.0},
                uncertainty={"attitude": {"std": [0.05, 0.05, 0.2], "units": "deg"},
                             "position": {"std": 0.5}, "ground_height": {"std": 0.3}})
    data["body"] = dict(STATE["body"], position=[0.0, 0.0, 300.0])
    path = write(tmp_path, data)
    res = run_json(capsys, ["locate", path, "--pixel", "900", "700", "--dem", str(tile),
                            "--monte-carlo", "20000", "--json"])
    st = gp.State.from_dict(data, require_gimbal=True)
    terrain = DemTerrain(read_hgt(tile), GeodeticOrigin(47.5, 8.49, 420.0))
    errors = InputErrors.from_std(attitude=np.radians([0.05, 0.05, 0.2]), position=0.5,
                                  ground_height=0.3)
    ref = locate_uncertainty(gp.Rig.default(), st, (900, 700), 0.0, errors, terrain=terrain)
    u = res["uncertainty"]
    np.testing.assert_allclose(u["point"]["covariance"], ref.point.covariance, rtol=1e-9,
                               atol=1e-12)
    assert u["monte_carlo"]["agrees"], u["monte_carlo"]["message"]


def test_every_command_has_help(capsys):
    """Every command's --help prints (a help text's unescaped '%' made argparse raise)."""
    import argparse

    from gimbalpin.cli.main import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name in sub.choices:
        try:
            code = main([name, "--help"])
        except SystemExit as e:
            code = e.code
        assert code == 0, name
        assert "usage" in capsys.readouterr().out, name


def test_the_uncertainty_file_is_an_input_never_overwritten(tmp_path, capsys):
    unc = write(tmp_path, {"position": {"std": 1.0}}, "unc.json")
    before = (tmp_path / "unc.json").read_text()
    one_line_error(capsys, ["footprint", write(tmp_path, STATE), "--geojson", unc,
                            "--uncertainty", unc], "input")
    assert (tmp_path / "unc.json").read_text() == before
    empty = write(tmp_path, {}, "empty.json")
    one_line_error(capsys, ["locate", write(tmp_path, STATE), "--pixel", "100", "400",
                            "--uncertainty", empty], "--uncertainty")
