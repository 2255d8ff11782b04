"""The README's promises: its two set-up commands, CI calling the test command, its example."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(), flags=re.S)


def test_exactly_two_setup_commands_and_ci_runs_the_test_one():
    if not README.exists():
        pytest.skip("not run from a checkout")
    commands = [b.strip() for b in _blocks("bash")]
    assert len(commands) == 2, commands
    demo, tests = commands
    assert "gimbalpin demo" in demo and "pytest" in tests
    ci = (ROOT / ".ci" / "run").read_text()
    assert tests in ci and demo in ci


def test_the_library_example_runs(capsys):
    if not README.exists():
        pytest.skip("not run from a checkout")
    (code,) = _blocks("python")
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out
    assert out.count("[") >= 3


EXAMPLES = {
    "point_velocity.py": "max |Pinocchio - hand derivation|",
    "custom_rig.py": "check on 200 random states: passed",
    "view_rig.py": "legend: point #ff00ff",
    "dask_batch.py": "equal to the in-memory batch path: True",
    "replay_log.py": "samples over",
    "flow_field.py": "flow of the ground pixels: max",
    "flyover.py": "nadir plan ['pitch_over']",
    "lens_field.py": "ground flow through the lens:",
    "footprints.py": "footprints of the ArduPilot flight:",
    "ground_ellipses.py": "ground ellipses: first order agrees at 5 of 7 pixels",
}


# every example script end to end (~10 s); the README's own example runs in the quick set
@pytest.mark.slow
def test_examples_run(capsys, monkeypatch, tmp_path):
    import runpy

    from ardupilot_data import LOG171
    from px4_data import LOGS

    scripts = sorted(p.name for p in (ROOT / "examples").glob("*.py"))
    assert scripts == sorted(EXAMPLES), "every example has an expected output here"
    for name in scripts:
        args = [str(tmp_path / f"{name}.out")]
        if name == "replay_log.py":
            if not LOGS:
                continue  # needs ../shared/data/px4 (tests/test_replay.py requires it in CI)
            args = [str(LOGS[0]), *args]
        if name == "footprints.py" and not LOG171.is_file():
            continue  # needs ../shared/data/ardupilot
        monkeypatch.setattr("sys.argv", [name, *args])
        runpy.run_path(str(ROOT / "examples" / name), run_name="__main__")
        assert EXAMPLES[name] in capsys.readouterr().out, name


def test_replay_example_without_a_log_says_how_to_run_it():
    import subprocess
    import sys

    if not (ROOT / "examples").is_dir():
        pytest.skip("not run from a checkout")
    for argv in ([], ["a.ulg", "b", "c"]):
        r = subprocess.run([sys.executable, str(ROOT / "examples" / "replay_log.py"), *argv],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert r.stderr.strip() == "usage: python examples/replay_log.py LOG.ulg [OUT_DIR]"
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "replay_log.py"), "none.ulg"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "none.ulg: no such file" in r.stderr
