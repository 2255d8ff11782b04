"""No temporary file survives SIGTERM, SIGHUP or SIGINT, and a write error names the user's file.

Each command that writes (``series``, ``replay``, ``flow``, ``track``, ``view --html``) is run
in a child (under a memory cap) whose writer is slowed at a point where its temporary file
exists and is being written: the writer prints ``ready`` and sleeps. The test then sends the
signal: the child must end (128 + the signal, or 130 for Ctrl-C) with no temporary file, no
output, and its inputs as they were. The signal is drawn (seeded) per command."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gimbalpin as gp
from capped import DEADLINE, limit_memory, snapshot
from gimbalpin.cli import main
from gimbalpin.flight.series import STATE_COLUMNS
from px4_data import LOGS

ROW = "{t},0,0,30,0,0,0,1,1,0,0,0,0,0,0,0.5,0,0"
STATE = {"body": {"position": [0.0, 0.0, 30.0], "rpy": [0.1, 0.05, 0.7]},
         "gimbal": {"yaw": 0.35, "pitch": 0.9}, "point": {"position": [20.0, 28.0, 0.0]}}

#: Slow the writer down where the temporary file exists: ``module:function`` is wrapped so that
#: it does its work, then says ``ready`` and sleeps (the signal arrives during the sleep).
SLOW = """
import sys, time, importlib
from gimbalpin.cli import main
module, name = sys.argv[1].split(":")
m = importlib.import_module(module)
real = getattr(m, name)
def slow(*a, **k):
    out = real(*a, **k)
    print("ready", flush=True)
    time.sleep(60)
    return out
setattr(m, name, slow)
sys.exit(main(sys.argv[2:]))
"""

#: command -> (the writer to slow, argv with {d} for its folder).
WRITERS = {
    "series --plot": ("gimbalpin.flight.plots:plot_track",
                      ["series", "{d}/s.csv", "--point", "5", "0", "0", "--out", "{d}/o.csv",
                       "--plot", "{d}/o.png"]),
    "series --out": ("gimbalpin.output_files:OutputFiles.write_text",
                     ["series", "{d}/s.csv", "--point", "5", "0", "0", "--out", "{d}/o.csv"]),
    "flow --out": ("gimbalpin.cli.flow:_write_npz",
                   ["flow", "{d}/s.json", "--ground-height", "0", "--out", "{d}/f.npz",
                    "--plot", "{d}/f.png"]),
    "flow --plot": ("gimbalpin.sensor.flow_plot:plot_flow",
                    ["flow", "{d}/s.json", "--ground-height", "0", "--out", "{d}/f.npz",
                     "--plot", "{d}/f.pdf"]),
    "track --mavlink-out": ("gimbalpin.flight.mavlink_command:write_tlog",
                            ["track", "{d}/s.csv", "--target", "5", "5", "0", "--out",
                             "{d}/t.csv", "--mavlink-out", "{d}/t.tlog"]),
    "view --html": ("gimbalpin.output_files:OutputFiles.write_text",
                    ["view", "{d}/s.json", "--html", "{d}/v.html"]),
}
if LOGS:
    WRITERS["replay --out"] = ("gimbalpin.flight.plots:plot_track",
                               ["replay", str(LOGS[0]), "--point", "5", "5", "0",
                                "--allow-invalid", "--out", "{d}/o.csv", "--plot", "{d}/o.svg"])

def _folder(d: Path) -> None:
    (d / "s.csv").write_text(",".join(STATE_COLUMNS) + "\n"
                             + "\n".join(ROW.format(t=0.1 * k) for k in range(20)) + "\n")
    (d / "s.json").write_text(json.dumps(STATE))


def _slow_code(writer: str) -> str:
    module, name = writer.split(":")
    if "." not in name:
        return SLOW
    cls, meth = name.split(".")
    return SLOW.replace("real = getattr(m, name)", f"m = getattr(m, {cls!r}); name = {meth!r}\n"
                        "real = getattr(m, name)")


def _interrupted(writer: str, argv: list[str], sig: int, d: Path) -> tuple[int, str, str]:
    proc = subprocess.Popen([sys.executable, "-c", _slow_code(writer), writer, *argv], cwd=d,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL, preexec_fn=limit_memory,
                            env={**os.environ, "GIMBALPIN_DEBUG": ""})
    try:
        line = proc.stdout.readline()  # blocks until the writer is in its sleep (or it died)
        if line.strip() != "ready":
            out, err = proc.communicate(timeout=DEADLINE)
            pytest.fail(f"{argv}: never ready: {line!r} {out!r} {err[-600:]!r}")
        temps = [p.name for p in d.iterdir() if "~tmp-" in p.name]
        assert temps, f"{argv}: no temporary file while writing: {sorted(os.listdir(d))}"
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=DEADLINE)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, out, err


def test_no_temporary_file_survives_a_signal(tmp_path):
    rng = np.random.default_rng(9)
    signals = [signal.SIGTERM, signal.SIGINT] + ([signal.SIGHUP] if hasattr(signal, "SIGHUP")
                                                 else [])
    failures = []
    for k, (name, (writer, template)) in enumerate(WRITERS.items()):
        sig = signals[k % len(signals)] if k < len(signals) else int(rng.choice(signals))
        d = tmp_path / name.replace(" ", "_").replace("-", "")
        d.mkdir()
        _folder(d)
        before = snapshot(d)
        argv = [a.replace("{d}", str(d)) for a in template]
        code, out, err = _interrupted(writer, argv, sig, d)
        expected = 130 if sig == signal.SIGINT else 128 + sig
        left = snapshot(d)
        said = err.strip().splitlines()[-1:] or [""]
        if code != expected or left != before or "Traceback" in err or not (
                "interrupted" in said[0] or "stopped, nothing written" in said[0]):
            failures.append(f"{name} ({signal.Signals(sig).name}): exit {code} (expected "
                            f"{expected}), files now {sorted(left)}, stderr {err[-300:]!r}")
    assert not failures, "\n".join(failures)


def test_the_handlers_are_put_back_when_the_transaction_ends(tmp_path):
    from gimbalpin.output_files import OutputFiles

    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
    with OutputFiles() as out:
        out.write_text(tmp_path / "a.txt", "x")
        assert signal.getsignal(signal.SIGTERM) != signal.SIG_DFL  # held while staged
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
    with pytest.raises(RuntimeError):
        with OutputFiles() as out:
            out.write_text(tmp_path / "b.txt", "x")
            raise RuntimeError("failed")
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


@pytest.mark.parametrize("errno_, text", [(28, "No space left on device"),
                                          (5, "Input/output error"), (122, "Disk quota exceeded")])
def test_a_write_error_names_the_users_file_not_the_temporary_one(tmp_path, capsys,
                                                                  monkeypatch, errno_, text):
    from gimbalpin.flight import plots

    states = tmp_path / "s.csv"
    _folder(tmp_path)

    def full(series, results, intrinsics, path):
        Path(path).write_bytes(b"half a plot")
        raise OSError(errno_, text, str(path))  # as matplotlib raises it: the file it opened

    monkeypatch.setattr(plots, "plot_track", full)
    out, plot = tmp_path / "o.csv", tmp_path / "o.png"
    assert main(["series", str(states), "--point", "5", "0", "0", "--out", str(out), "--plot",
                 str(plot)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and f"{plot}: cannot be written ({text})" in err
    assert "~tmp-" not in err
    assert not out.exists() and not plot.exists()
    assert not any("~tmp-" in p.name for p in tmp_path.iterdir())


def test_a_library_writer_failing_without_a_file_name_names_the_target(tmp_path):
    from gimbalpin.output_files import OutputFiles

    def fails(tmp):
        raise OSError(28, "No space left on device")  # no file named

    with pytest.raises(gp.InputFileError, match=r"o\.tlog: cannot be written \(No space"):
        with OutputFiles() as out:
            out.write_text(tmp_path / "o.csv", "x")
            out.write_with(tmp_path / "o.tlog", fails)
    assert list(tmp_path.iterdir()) == []
