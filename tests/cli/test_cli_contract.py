"""The command line's contract for every command that takes a file, in a child process as a user
runs it: exit code 2, exactly one line on stderr naming the file or the field, no traceback, and
nothing written. The bad files are this issue's classes (a key given twice, a boolean in a
vector, a missing gimbal angle, an overflow, a CSV column named twice, a time going back, a log
its flags mark invalid, an optical frame off the camera, a link with two parents, ...); which
variant each command gets is drawn (seeded) from its kind of file."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.flight.series import STATE_COLUMNS
from px4_data import LOGS, without_gps

DEADLINE = 120.0  # [s] per child; each takes about a second
STATE = {"body": {"position": [0.0, 0.0, 30.0], "rpy": [0.1, 0.05, 0.7],
                  "linear_velocity": [6.0, 5.0, 0.5], "angular_velocity": [0.05, -0.02, 0.15]},
         "gimbal": {"yaw": 0.35, "pitch": 0.61, "yaw_rate": 0.3, "pitch_rate": -0.1},
         "point": {"position": [20.0, 28.0, 0.0]}}
ROW = "{t},0,0,30,0,0,0,1,1,0,0,0,0,0,0,0.5,0,0"


def _states(kind: str) -> tuple[str, str]:
    """(state file text, what the message must name)."""
    s = json.loads(json.dumps(STATE))
    if kind == "duplicate":
        text = json.dumps(s).replace('"yaw": 0.35', '"yaw": 0.35, "yaw": 0.1')
        return text, "gimbal.yaw"
    if kind == "boolean":
        s["body"]["position"][1] = True
        return json.dumps(s), "body.position"
    if kind == "string":
        s["point"]["position"][2] = "0"
        return json.dumps(s), "point.position"
    if kind == "no pitch":
        del s["gimbal"]["pitch"]
        return json.dumps(s), "gimbal.pitch"
    if kind == "overflow":
        s["body"]["angular_velocity"] = [1.5e308, -1e308, 1e308]
        return json.dumps(s), "body.angular_velocity"
    if kind == "huge integer":
        return json.dumps(s).replace("28.0", "1" + "0" * 500), "point.position"
    raise AssertionError(kind)


def _csv(kind: str) -> tuple[str, str]:
    header = ",".join(STATE_COLUMNS)
    if kind == "duplicate column":
        return f"{header},vx\n{ROW.format(t=0)},1\n", "line 1: the column 'vx' is named twice"
    if kind == "time back":
        return f"{header}\n{ROW.format(t=1)}\n\n{ROW.format(t=0.5)}\n", "line 4, column 't'"
    if kind == "extra field":
        return f"{header}\n{ROW.format(t=0)}\n{ROW.format(t=1)},9\n", "line 3: 19 fields"
    if kind == "overflow":
        return (f"{header}\n{ROW.format(t=0)}\n" + ROW.format(t=1).replace(",1,0,0,", ",1e308,"
                                                                             "1e308,0,", 1)
                + "\n", "line 3, column 'v")
    raise AssertionError(kind)


def _toml(kind: str, where: Path) -> tuple[str, str]:
    urdf = gp.default_urdf_path().resolve()
    text = gp.config_template(urdf)
    if kind == "optical frame off the camera":
        return text.replace('optical_frame = "camera_optical_frame"',
                            'optical_frame = "stabilizer_link"'), "roles.optical_frame"
    if kind == "unknown key":
        return text.replace("[limits]", "[limits]\nenforse = true"), "limits.enforse"
    if kind == "two parents":
        bad = where / "two.urdf"
        bad.write_text(urdf.read_text().replace("</robot>", '<joint name="again" type="fixed">'
                                                '<parent link="base_link"/><child link='
                                                '"camera_link"/></joint></robot>'))
        return text.replace(str(urdf), str(bad)), "link 'camera_link' is the child of two"
    raise AssertionError(kind)


def _urdf(kind: str) -> tuple[str, str]:
    text = gp.default_urdf_path().read_text()
    if kind == "two parents":
        return text.replace("</robot>", '<joint name="again" type="fixed"><parent link='
                            '"base_link"/><child link="gimbal_yaw_link"/></joint></robot>'), \
            "link 'gimbal_yaw_link' is the child of two joints"
    if kind == "ghost link":
        return text.replace("</robot>", '<joint name="j9" type="fixed"><parent link="base_link"/>'
                            '<child link="ghost"/></joint></robot>'), "'ghost'"
    if kind == "doctype":
        return text.replace("<robot", '<!DOCTYPE r [<!ENTITY e "x">]><robot', 1), "DOCTYPE"
    raise AssertionError(kind)


def _cases(root: Path) -> dict[str, tuple[list[str], Path, str]]:
    """case -> (argv, its folder (must stay as made), what stderr must name)."""
    rng = np.random.default_rng(2024)
    out: dict[str, tuple[list[str], Path, str]] = {}

    def folder(name: str) -> Path:
        d = root / name.replace(" ", "_").replace("/", "_")
        d.mkdir()
        return d

    good = root / "good.json"
    good.write_text(json.dumps(STATE))
    for cmd in ("velocity", "view"):
        for kind in rng.choice(["duplicate", "boolean", "string", "no pitch", "overflow",
                                "huge integer"], size=2, replace=False):
            d = folder(f"{cmd} {kind}")
            text, needle = _states(str(kind))
            (d / "s.json").write_text(text)
            argv = [cmd, str(d / "s.json")] + (["--html", str(d / "v.html")] if cmd == "view"
                                                else ["--json"])
            out[f"{cmd} STATE.json ({kind})"] = (argv, d, needle)
    for kind in rng.choice(["duplicate column", "time back", "extra field", "overflow"], size=2,
                           replace=False):
        d = folder(f"series {kind}")
        text, needle = _csv(str(kind))
        (d / "s.csv").write_text(text)
        out[f"series STATES.csv ({kind})"] = (
            ["series", str(d / "s.csv"), "--point", "5", "0", "0", "--out", str(d / "o.csv"),
             "--plot", str(d / "o.png")], d, needle)
    if LOGS:
        d = folder("replay flags")  # without its GPS, nothing covers the log's invalid xy
        out["replay LOG.ulg (flagged invalid)"] = (
            ["replay", str(without_gps(LOGS[0], d)), "--point", "5", "5", "0", "--out",
             str(d / "o.csv")], d, "xy_valid is 0")
    d = folder("replay garbage")
    (d / "x.ulg").write_bytes(b"ULog\x01\x12\x35\x01" + bytes(8) + b"\xff" * 64)
    out["replay LOG.ulg (garbage)"] = (
        ["replay", str(d / "x.ulg"), "--point", "0", "0", "0", "--out", str(d / "o.csv")], d,
        "x.ulg")
    for kind in ("optical frame off the camera", "unknown key", "two parents"):
        d = folder(f"config {kind}")
        text, needle = _toml(kind, d)
        (d / "r.toml").write_text(text)
        out[f"config --check ({kind})"] = (["config", "--check", str(d / "r.toml")], d, needle)
    for cmd in (["demo"], ["velocity", str(good)], ["check", "--samples", "3"],
                ["series", "S", "--point", "1", "0", "0", "--out", "OUT"]):
        cfg_kind = str(rng.choice(["optical frame off the camera", "unknown key",
                                   "two parents"]))
        d = folder(f"--config {cmd[0]}")
        text, needle = _toml(cfg_kind, d)
        (d / "r.toml").write_text(text)
        argv = [str(root / "ok.csv") if a == "S" else str(d / "o.csv") if a == "OUT" else a
                for a in cmd]
        out[f"{cmd[0]} --config ({cfg_kind})"] = ([*argv, "--config", str(d / "r.toml")], d,
                                                  needle)
    (root / "ok.csv").write_text(f"{','.join(STATE_COLUMNS)}\n{ROW.format(t=0)}\n")
    for cmd in (["view", "--html", "OUT"], ["replay", "L", "--point", "0", "0", "0", "--out",
                                            "OUT", "--allow-invalid"]):
        if cmd[0] == "replay" and not LOGS:
            continue
        kind = str(rng.choice(["two parents", "ghost link", "doctype"]))
        d = folder(f"--urdf {cmd[0]}")
        text, needle = _urdf(kind)
        (d / "r.urdf").write_text(text)
        argv = [str(LOGS[0]) if a == "L" else str(d / "o.out") if a == "OUT" else a
                for a in cmd]
        out[f"{cmd[0]} --urdf ({kind})"] = ([*argv, "--urdf", str(d / "r.urdf")], d, needle)
    for kind in ("two parents", "doctype"):
        d = folder(f"attach {kind}")
        text, needle = _urdf(kind)
        (d / "uav.urdf").write_text(text)
        out[f"urdf attach UAV.urdf ({kind})"] = (
            ["urdf", "attach", str(d / "uav.urdf"), "--at", "base_link", "--prefix", "g_",
             "--out", str(d / "rigs")], d, needle)
    d = folder("camera twice")
    (d / "c.yaml").write_text("image_width: 640\nimage_height: 480\nimage_width: 800\n")
    out["camera CALIB.yaml (a key given twice)"] = (["camera", str(d / "c.yaml")], d,
                                                    "is given twice")
    d = folder("build name")
    out["urdf build --name (a newline)"] = (["urdf", "build", "--out", str(d / "rigs"),
                                             "--name", "a\nb"], d, "name: expected a plain")
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("contract")
    cases = _cases(root)
    before = {name: sorted(p.name for p in d.iterdir()) for name, (_, d, _) in cases.items()}

    def run(item):
        name, (argv, d, _) = item
        r = subprocess.run([sys.executable, "-m", "gimbalpin", *argv], capture_output=True,
                           text=True, timeout=DEADLINE, stdin=subprocess.DEVNULL, cwd=d,
                           env={**os.environ, "GIMBALPIN_DEBUG": ""})
        return name, r

    with ThreadPoolExecutor(max_workers=2) as pool:
        results = dict(pool.map(run, cases.items()))
    return cases, before, results



# ~25 children (5-12 s); the quick set has the in-process cases and
# tests/cli/test_cli.py::test_subprocess_velocity_and_errors
@pytest.mark.slow
def test_the_contract_holds_for_every_command(runs):
    cases, before, results = runs
    commands = {name.split(" (")[0] for name in cases}
    assert {"velocity STATE.json", "view STATE.json", "series STATES.csv", "replay LOG.ulg",
            "config --check", "urdf attach UAV.urdf", "demo --config", "velocity --config",
            "check --config", "series --config", "view --urdf"} <= commands
    failures = []
    for name, (argv, d, needle) in cases.items():
        r = results[name]
        lines = r.stderr.strip().splitlines()
        ok = (r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr
              and needle in lines[0] and r.stdout == ""
              and sorted(p.name for p in d.iterdir()) == before[name])
        if not ok:
            failures.append(f"{name} ({argv}): exit {r.returncode}, stdout {r.stdout[:80]!r}, "
                            f"stderr {r.stderr[:300]!r}, files "
                            f"{sorted(p.name for p in d.iterdir())}")
    assert not failures, "\n".join(failures)
