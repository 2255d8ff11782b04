"""``gimbalpin track`` with input errors: the CSV's per-command columns and the JSON summary
against the library's pixel_uncertainty (at the commanded state) and aim_uncertainty, with a
flight's own errors (--uncertainty-from-log) as log_errors gives them, the file's filling the
blocks the log lacks; the figure; one-line refusals."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import gimbalpin as gp
from ardupilot_data import LOG171, needs_log171
from cli_runs import one_line_error
from gimbalpin.cli import main
from gimbalpin.flight.log_errors import log_errors
from gimbalpin.flight.sources import read_flight
from gimbalpin.flight.track import track_flight
from gimbalpin.uncertainty import (
    InputErrors,
    aim_uncertainty,
    errors_from_mapping,
    pixel_uncertainty,
)
from log_error_logs import write_px4

TARGET = [0.0, 0.0, 0.0]
FILE = {"position": {"std": 100.0}, "gimbal": {"std": 0.2, "units": "deg"},
        "intrinsics": {"std": [3, 3, 1, 1]}}


def merged(le, j, file_errors):
    """Sample j's errors built here: the log's blocks (finite there) over the file's."""
    covs = dict(file_errors.covariances) if file_errors is not None else {}
    for b in le.blocks:
        c = getattr(le, b)[j]
        if np.isfinite(c).all():
            covs[b] = c
    return InputErrors(covs, le.attitude_frame if le.attitude is not None else "world")


def rows_of(path):
    return list(csv.DictReader(open(path)))


def check_commands(rows, rig, series, path, file_errors, every=1, target=TARGET, rate=10.0):
    """Each command row's cells against the library at the commanded state (1e-12 relative;
    the CSV's repr round-trips), with the merged errors."""
    r = track_flight(rig, series, target, command_rate=rate)
    le = log_errors(path, series)
    checked = 0
    for i, j in list(enumerate(r.commands.index))[::every]:
        row = rows[j]
        assert row["command"] == "1.0"
        e = merged(le, j, file_errors)
        p = pixel_uncertainty(rig, r.commands.states[i], r.target_w[j], None, e).pixel
        assert float(row["command_pixel_u_std"]) == pytest.approx(p.std[0], rel=1e-12)
        assert float(row["command_pixel_v_std"]) == pytest.approx(p.std[1], rel=1e-12)
        if r.commands.out_of_reach[i] or r.commands.singular[i]:
            assert row["command_gimbal_yaw_std"] == ""
            continue
        a = aim_uncertainty(rig, series.states[j], r.target_w[j], None, e)
        assert float(row["command_gimbal_yaw_std"]) == pytest.approx(a.angles.std[0], rel=1e-12)
        assert float(row["command_gimbal_pitch_std"]) == pytest.approx(a.angles.std[1],
                                                                       rel=1e-12)
        assert float(row["command_gimbal_yaw_rate_std"]) == pytest.approx(a.rates.std[0],
                                                                          rel=1e-12)
        checked += 1
    return r, le, checked


def test_a_flights_own_errors_and_the_files_in_the_csv_and_the_json(tmp_path, capsys):
    pytest.importorskip("pyulog")
    log = write_px4(tmp_path / "k.ulg")
    extra = tmp_path / "u.json"
    extra.write_text(json.dumps(FILE))
    out = tmp_path / "t.csv"
    assert main(["track", str(log), "--target", *map(str, TARGET), "--out", str(out),
                 "--uncertainty", str(extra), "--uncertainty-from-log", "--json"]) == 0
    said = capsys.readouterr()
    s = json.loads(said.out)["uncertainty"]
    rig = gp.Rig.default()
    series = read_flight(log, require_gimbal=False)
    rows = rows_of(out)
    r, le, checked = check_commands(rows, rig, series, log, errors_from_mapping(FILE))
    assert le.blocks == ("attitude", "position", "velocity") and checked >= 30
    # the log's sigmas, not the file's 100 m position; the file's gimbal and intrinsics
    e = merged(le, int(r.commands.index[3]), errors_from_mapping(FILE))
    assert np.sqrt(e.covariances["position"][0, 0]) < 2.0 and "gimbal" in e.covariances
    for row in rows:  # empty off the command rows
        if row["command"] == "0.0":
            assert row["command_pixel_u_std"] == row["command_gimbal_pitch_std"] == ""
    assert s["commands"] == len(r.commands) == s["pixel_computed"]
    assert s["sources"]["position"].startswith(f"{log}: vehicle_local_position (eph, epv")
    assert s["sources"]["gimbal"] == f"--uncertainty {extra}"
    a95 = [float(x["command_pixel_semi_major_95"]) for x in rows if x["command"] == "1.0"]
    assert s["pixel_semi_major_95"]["median"] == pytest.approx(float(np.median(a95)),
                                                               rel=1e-12)
    assert set(s["dominant"]["pixel"]) <= {"attitude", "position", "velocity", "gimbal",
                                           "intrinsics"}


def test_the_text_and_the_figure(tmp_path, capsys):
    pytest.importorskip("pyulog")
    pytest.importorskip("matplotlib")
    log = write_px4(tmp_path / "k.ulg")
    out, png = tmp_path / "t.csv", tmp_path / "t.png"
    assert main(["track", str(log), "--target", *map(str, TARGET), "--out", str(out),
                 "--plot", str(png), "--uncertainty-from-log"]) == 0
    said = capsys.readouterr().out
    assert "inputs' errors: the target's 95 % pixel ellipse at each command" in said
    assert "the aim's 1-sigma: yaw median" in said
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_without_errors_the_csv_and_json_are_as_before(tmp_path, capsys):
    pytest.importorskip("pyulog")
    log = write_px4(tmp_path / "k.ulg")
    out = tmp_path / "t.csv"
    assert main(["track", str(log), "--target", "0", "0", "0", "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["uncertainty"] is None
    assert not any(c.startswith("command_pixel") for c in rows_of(out)[0])


def test_refused_in_one_line(tmp_path, capsys):
    pytest.importorskip("pyulog")
    log = write_px4(tmp_path / "k.ulg")
    out = tmp_path / "t.csv"
    base = ["track", str(log), "--target", "0", "0", "0", "--out", str(out)]
    bad = tmp_path / "b.json"
    bad.write_text(json.dumps({"gimbal": {"std": [0.1, 0.1, 0.1]}}))
    one_line_error(capsys, [*base, "--uncertainty", str(bad)], "uncertainty.gimbal")
    bad.write_text(json.dumps({"attitude": {"std": 1, "units": "m"}}))
    one_line_error(capsys, [*base, "--uncertainty", str(bad)], "uncertainty.attitude.units")
    bad.write_text("[1, 2]")
    one_line_error(capsys, [*base, "--uncertainty", str(bad)], "--uncertainty")
    bad.write_text(json.dumps({"ground_height": {"std": 1}}))
    one_line_error(capsys, [*base, "--uncertainty", str(bad)],
                   "--uncertainty: expected errors of an input the results depend on")
    plain = write_px4(tmp_path / "n.ulg", errors=False)
    one_line_error(capsys, ["track", str(plain), "--target", "0", "0", "0", "--out", str(out),
                            "--uncertainty-from-log"], "states no errors gimbalpin reads")
    one_line_error(capsys, ["track", "udpin:127.0.0.1:14999", "--target", "0", "0", "0",
                            "--uncertainty-from-log"], "--uncertainty: expected a flight file")
    assert not out.exists()


def test_the_commands_bound(tmp_path, capsys, monkeypatch):
    pytest.importorskip("pyulog")
    import gimbalpin.flight.uncertain_track as ut

    monkeypatch.setattr(ut, "MAX_UNCERTAIN_COMMANDS", 10)
    log = write_px4(tmp_path / "k.ulg")
    one_line_error(capsys, ["track", str(log), "--target", "0", "0", "0", "--out",
                            str(tmp_path / "t.csv"), "--uncertainty-from-log"],
                   "--command-rate: expected at most 10 commands with input errors")


@needs_log171
@pytest.mark.filterwarnings("ignore:track: ")  # the log's rate-limited commands, said apart
def test_log171s_receiver_accuracies_per_command(tmp_path, capsys):
    out = tmp_path / "t.csv"
    assert main(["track", str(LOG171), "--target", "10", "20", "0", "--out", str(out),
                 "--command-rate", "2", "--uncertainty-from-log", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)["uncertainty"]
    assert s["sources"]["position"].startswith(f"{LOG171}: UBX3 instance 0 (hAcc, vAcc")
    rig = gp.Rig.default()
    series = read_flight(LOG171, require_gimbal=False)
    _, le, checked = check_commands(rows_of(out), rig, series, LOG171, None, every=7,
                                    target=[10.0, 20.0, 0.0], rate=2.0)
    assert checked >= 40 and le.blocks == ("position", "velocity")
    assert s["pixel_computed"] + sum(s["not_computed"]["pixel"].values()) == s["commands"]
