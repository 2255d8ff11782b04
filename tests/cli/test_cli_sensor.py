"""The camera-as-a-sensor commands: aim, locate, track (JSON as documented, one-line errors)."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import gimbalpin as gp
from cli_runs import one_line_error, run_json, write
from gimbalpin.bench.track_cases import orbit_flight
from gimbalpin.cli import main
from gimbalpin.flight.replay import STATE_COLUMNS
from gimbalpin.flight.track import STRATEGIES
from px4_data import DATA, needs_logs, without_gps

STATE = {"body": {"position": [0, 0, 30], "rpy": [0.17, 0.09, 0.70],
                  "linear_velocity": [6.1, 5.1, 0.5], "angular_velocity": [0.05, -0.02, 0.15]},
         "gimbal": {"yaw": 2.0, "pitch": -0.4, "yaw_rate": 3.0, "pitch_rate": -0.1},
         "point": {"position": [20, 28, 0], "velocity": [1.0, -0.5, 0.0]}}
#: For locate: the gimbal is the camera's (35 deg down).
LOOKING = dict(STATE, gimbal={"yaw": 0.3, "pitch": 0.6, "yaw_rate": 0.2, "pitch_rate": -0.1})


def test_aim_json_pastes_back(tmp_path, capsys):
    res = run_json(capsys, ["aim", write(tmp_path, STATE), "--json"])
    assert set(res["gimbal"]) == {"yaw", "pitch", "yaw_rate", "pitch_rate"}
    assert set(res["mavlink"]) == {"q", "angular_velocity", "flags", "frame"}
    assert res["mavlink"]["frame"] == "vehicle" and res["mavlink"]["flags"] == 44
    assert res["gimbal"]["yaw"] != STATE["gimbal"]["yaw"]  # the file's angles are ignored
    back = dict(STATE, gimbal=res["gimbal"])
    out = run_json(capsys, ["velocity", write(tmp_path, back, "b.json"), "--json"])
    k = gp.Rig.default().intrinsics
    assert out["image"]["pixel"] == pytest.approx([k.cx, k.cy], abs=1e-9)
    assert out["image"]["pixel_velocity"] == pytest.approx([0.0, 0.0], abs=1e-9)
    earth = run_json(capsys, ["aim", write(tmp_path, STATE), "--json", "--earth-frame"])
    assert earth["mavlink"]["frame"] == "earth" and earth["mavlink"]["flags"] == 92
    assert earth["gimbal"] == res["gimbal"]


def test_aim_in_lock_mode_keeps_the_held_heading(tmp_path, capsys):
    cfg = tmp_path / "lock.toml"
    base = gp.default_config_path().read_text()
    cfg.write_text(base.replace('mode = "follow"', 'mode = "lock"').replace(
        'urdf = "', f'urdf = "{gp.default_urdf_path().parent}/'))
    data = json.loads(json.dumps(STATE))
    data["gimbal"]["lock_yaw"] = 1.3
    res = run_json(capsys, ["aim", write(tmp_path, data), "--config", str(cfg), "--json"])
    assert res["mode"] == "lock" and res["gimbal"]["lock_yaw"] == 1.3
    back = dict(data, gimbal=res["gimbal"])
    out = run_json(capsys, ["velocity", write(tmp_path, back, "b.json"), "--config", str(cfg),
                            "--json"])
    assert out["image"]["pixel_velocity"] == pytest.approx([0.0, 0.0], abs=1e-9)


def test_aim_text_and_errors(tmp_path, capsys):
    assert main(["aim", write(tmp_path, STATE)]) == 0
    text = capsys.readouterr().out
    assert "GIMBAL_MANAGER_SET_ATTITUDE" in text and "gimbal (state file)" in text
    no_point = {k: v for k, v in STATE.items() if k != "point"}
    one_line_error(capsys, ["aim", write(tmp_path, no_point)], "point")
    high = dict(STATE, point={"position": [0, 0, 80]})
    one_line_error(capsys, ["aim", write(tmp_path, high)], "out of the gimbal's reach")
    below = dict(STATE, body=dict(STATE["body"], rpy=[0, 0, 0.7]), point={"position": [
        0.12 * math.cos(0.7) + 0.03 * math.sin(0.7), 0.12 * math.sin(0.7) - 0.03 * math.cos(0.7),
        0.0]})
    assert main(["aim", write(tmp_path, below)]) == 0
    assert "the yaw is free" in capsys.readouterr().out


def test_aim_at_the_nadir_holds_the_files_yaw_else_the_heading(tmp_path, capsys):
    """Straight below a level body: yaw_free, the file's gimbal.yaw held, else the heading."""
    below = dict(STATE, body=dict(STATE["body"], rpy=[0, 0, 0.7]), point={"position": [
        0.12 * math.cos(0.7) + 0.03 * math.sin(0.7), 0.12 * math.sin(0.7) - 0.03 * math.cos(0.7),
        0.0]})  # straight below S (its offset from the body turned by the heading)
    res = run_json(capsys, ["aim", write(tmp_path, below), "--json"])
    assert res["yaw_free"] is True and res["gimbal"]["yaw"] == 2.0
    assert res["gimbal"]["pitch"] == pytest.approx(math.pi / 2, abs=1e-9)
    assert res["check"]["axis_error"] < 1e-9 and res["gimbal"]["yaw_rate"] == 0.0
    assert res["rates_within_limits"] is True and res["rate_limits"]["gimbal_yaw"] == pytest.approx(
        min(6.0, np.radians(120.0)), abs=1e-4)  # the URDF's 6 rad/s, the dynamics' 120 deg/s
    no_gimbal = {k: v for k, v in below.items() if k != "gimbal"}
    res = run_json(capsys, ["aim", write(tmp_path, no_gimbal), "--json"])
    assert res["yaw_free"] is True and res["gimbal"]["yaw"] == 0.0  # the vehicle's heading


def test_aim_warns_of_rates_beyond_the_limits_in_one_line(tmp_path, capsys):
    """Just off the nadir, moving across it: a warning line, the field, null MAVLink rates."""
    near = dict(STATE, body=dict(STATE["body"], rpy=[0, 0, 0], linear_velocity=[0, 8.0, 0],
                                 angular_velocity=[0, 0, 0]),
                point={"position": [0.12 + 0.003, -0.03, 0.0]})  # 3 mm east of below S
    res = run_json(capsys, ["aim", write(tmp_path, near), "--json"])
    assert res["yaw_free"] is False and res["rates_within_limits"] is False
    assert abs(res["joints"]["gimbal_yaw_rate"]) > 6.0
    assert res["mavlink"]["angular_velocity"] == [None, None, None]
    assert main(["aim", write(tmp_path, near)]) == 0
    out = capsys.readouterr()
    assert "exceed the rig's limits" in out.out
    lines = [x for x in out.err.splitlines() if "GimbalRateWarning" in x or "limits" in x]
    assert len(lines) == 1 and "beyond the rig's limits (2.0944, 2.0944 rad/s)" in lines[0], out.err


def test_locate_json(tmp_path, capsys):
    res = run_json(capsys, ["locate", write(tmp_path, LOOKING), "--pixel", "900", "700",
                            "--pixel-rate", "10", "-5", "--ground-height", "1.5", "--json"])
    assert res["point"]["position"][2] == 1.5 and res["point"]["velocity"][2] == 0.0
    assert res["range"] > 0
    no_point = {k: v for k, v in LOOKING.items() if k != "point"}
    same = run_json(capsys, ["locate", write(tmp_path, no_point), "--pixel", "900", "700",
                             "--pixel-rate", "10", "-5", "--ground-height", "1.5", "--json"])
    assert same["point"] == res["point"]
    plain = run_json(capsys, ["locate", write(tmp_path, no_point), "--pixel", "900", "700",
                              "--json"])
    assert plain["point"]["velocity"] is None
    assert main(["locate", write(tmp_path, no_point), "--pixel", "900", "700"]) == 0
    assert "sees the plane z = 0 m" in capsys.readouterr().out


def test_locate_errors(tmp_path, capsys):
    path = write(tmp_path, LOOKING)
    one_line_error(capsys, ["locate", path, "--pixel", "5000", "1"], "inside the 1920x1080")
    one_line_error(capsys, ["locate", path, "--pixel", "5", "1", "--ground-height", "50"],
                   "in front of the camera")
    one_line_error(capsys, ["locate", path, "--pixel", "nan", "1"], "pixel")
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    one_line_error(capsys, ["locate", str(bad), "--pixel", "5", "1"], "invalid JSON")
    one_line_error(capsys, ["locate", write(tmp_path, dict(LOOKING, extra=1)), "--pixel", "5",
                            "1"], "extra")
    one_line_error(capsys, ["locate", write(tmp_path, [1, 2]), "--pixel", "5", "1"],
                   "a JSON object")


def states_csv(tmp_path, n=120):
    series = orbit_flight(n)
    s = series.states
    q = np.array([gp.State(p, R).quaternion for p, R in zip(s.p_b_w, s.R_wb, strict=True)])
    path = tmp_path / "states.csv"
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(STATE_COLUMNS)
        for k in range(n):
            w.writerow([series.t[k], *s.p_b_w[k], *q[k], *s.v_b_w[k], *s.omega_b_b[k],
                        1.7, -1.3, 0.0, 0.0])  # gimbal columns: ignored
    return str(path)


def test_track_a_states_csv(tmp_path, capsys):
    out = tmp_path / "t.csv"
    res = run_json(capsys, ["track", states_csv(tmp_path), "--target", "2", "3", "0",
                            "--out", str(out), "--json"])
    assert set(res) >= {"samples", "commands", "pixel_error"}
    assert res["samples"] == 120 and res["commands"] == 24
    assert set(res["pixel_error"]) == {"angles_only", "feedforward"}
    for v in res["pixel_error"].values():
        assert set(v) == {"median", "p95", "max"}
    assert res["pixel_error"]["feedforward"]["p95"] < res["pixel_error"]["angles_only"]["p95"]
    # the bundled rig's [gimbal.dynamics]: the limited gimbal reported, the ideal one beside it
    assert res["gimbal"] == "limited" and set(res["pixel_error_ideal"]) == set(STRATEGIES)
    for name in STRATEGIES:
        assert res["pixel_error"][name]["p95"] > res["pixel_error_ideal"][name]["p95"]
        assert set(res["saturation"][name]) == {"gimbal_yaw", "gimbal_pitch"}
    assert res["dynamics"]["gimbal_yaw"]["latency"] == 0.05
    assert out.is_file()
    with out.open() as fh:
        header = next(csv.reader(fh))
    assert {"feedforward_limited_pixel_error", "angles_only_limited_gimbal_yaw_rate_limited_s",
            "feedforward_pixel_error"} <= set(header)
    assert main(["track", states_csv(tmp_path), "--target", "2", "3", "0", "--out",
                 str(out), "--command-rate", "5"]) == 0
    text = capsys.readouterr().out
    assert "24 commands" not in text and "feed-forward: median" in text
    assert "limited gimbal" in text and "ideal gimbal:" in text
    assert "yaw rate-limited" in text and "pitch rate-limited" in text


def test_track_errors_write_nothing(tmp_path, capsys):
    out = tmp_path / "t.csv"
    path = states_csv(tmp_path)
    one_line_error(capsys, ["track", path, "--target", "1", "nan", "0", "--out", str(out)],
                   "argument --target")  # checked where it is parsed, named as typed
    assert main(["track", path, "--target", "1", "1", "0", "--out", str(out),
                 "--command-rate", "0"]) == 2
    assert "positive number" in capsys.readouterr().err
    one_line_error(capsys, ["track", write(tmp_path, STATE), "--target", "1", "1", "0", "--out",
                            str(out)], "s.json: not a flight gimbalpin reads")
    assert not out.exists()


# a real log with every output (~4 s); test_track_a_states_csv is the quick case
@pytest.mark.slow
@needs_logs
def test_track_the_shared_log_with_every_output(tmp_path, capsys, monkeypatch):
    out, tlog, png, html = (tmp_path / n for n in ("t.csv", "c.tlog", "t.png", "t.html"))
    log = without_gps(DATA / "sample_log_small.ulg", tmp_path)  # see test_track's p95 test
    res = run_json(capsys, ["track", str(log), "--target", "5", "5",
                            "0", "--allow-invalid", "--out", str(out), "--mavlink-out",
                            str(tlog), "--plot", str(png), "--html", str(html), "--json"])
    assert res["log_invalid_samples"] == res["samples"]  # the log's xy position is flagged
    k = res["commands"]
    assert k == 65 and res["pixel_error"]["feedforward"]["p95"] < res["pixel_error"][
        "angles_only"]["p95"]
    assert png.stat().st_size > 10_000 and html.stat().st_size > 100_000
    monkeypatch.setenv("MAVLINK20", "1")
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(tlog), dialect="common")
    n = 0
    while conn.recv_match(type="GIMBAL_MANAGER_SET_ATTITUDE") is not None:
        n += 1
    conn.close()
    assert n == k
