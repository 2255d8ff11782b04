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
}


def test_examples_run(capsys, monkeypatch, tmp_path):
    import runpy

    scripts = sorted(p.name for p in (ROOT / "examples").glob("*.py"))
    assert scripts == sorted(EXAMPLES), "every example has an expected output here"
    logs = ROOT.parent / "shared" / "data" / "px4"
    for name in scripts:
        if name == "replay_log.py" and not logs.is_dir():
            continue  # needs ../shared/data/px4 (tests/test_replay.py requires it in CI)
        monkeypatch.setattr("sys.argv", [name, str(tmp_path / f"{name}.out")])
        runpy.run_path(str(ROOT / "examples" / name), run_name="__main__")
        assert EXAMPLES[name] in capsys.readouterr().out, name
