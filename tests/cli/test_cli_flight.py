"""The flight commands (``gimbalpin.cli.flight``, ``.replay``, ``.series``): outputs checked (and
matplotlib imported) before anything is computed and written together; the option a message
names is the one the user gave."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.flight import replay
from gimbalpin.routes.check import sample_scenarios


def test_replay_names_the_gimbal_option_it_was_given(tmp_path, capsys):
    log = tmp_path / "log.ulg"
    log.write_bytes(b"not read: the option is checked first")
    code = main(["replay", str(log), "--point", "5", "5", "0", "--gimbal", "0.2,3",
                 "--out", str(tmp_path / "o.csv")])
    err = capsys.readouterr().err
    assert code == 2 and "--gimbal (pitch)" in err, err


def _no_compute(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("computed before the outputs were checked")

    monkeypatch.setattr(replay, "evaluate_series", refuse)


def _states_csv(tmp_path, rig):
    from gimbalpin.flight.series import FlightSeries, write_results_csv

    sc = sample_scenarios(rig, 5, seed=1)
    series = FlightSeries(np.arange(5) * 0.1, gp.StateBatch.from_states([s.state for s in sc]))
    return write_results_csv(tmp_path / "in.csv", series,
                             replay.evaluate_series(rig, series, [1, 0, 0]))


@pytest.mark.parametrize("plot", ["missing/p.png", "FOLDER", "p.xyz", "NOMPL", "SAME"])
def test_plot_and_out_are_checked_before_anything_is_computed(plot, tmp_path, capsys,
                                                              monkeypatch, rig):
    src = _states_csv(tmp_path, rig)
    out = tmp_path / "o.csv"
    if plot == "FOLDER":
        plot = str(tmp_path)
    elif plot == "SAME":
        plot = str(out.with_suffix(".png"))
        out = out.with_suffix(".png")
    elif plot == "NOMPL":
        plot = str(tmp_path / "p.png")
        monkeypatch.setitem(sys.modules, "matplotlib", None)
    else:
        plot = str(tmp_path / plot)
    before = sorted(tmp_path.iterdir())
    _no_compute(monkeypatch)
    assert main(["series", str(src), "--point", "1", "0", "0", "--out", str(out),
                 "--plot", plot]) == 2
    o, err = capsys.readouterr()
    assert o == "" and len(err.strip().splitlines()) == 1, err
    assert sorted(tmp_path.iterdir()) == before  # nothing written
    if "NOMPL" in plot or sys.modules.get("matplotlib", 1) is None:
        assert 'pip install "gimbalpin[plot]"' in err


def test_a_plot_that_fails_leaves_no_csv(tmp_path, capsys, monkeypatch, rig):
    from gimbalpin.flight import plots

    src = _states_csv(tmp_path, rig)
    out, png = tmp_path / "o.csv", tmp_path / "o.png"
    out.write_text("the old results\n")

    def broken(*a, **k):
        raise gp.InputFileError(str(png), "cannot be written (disk full)")

    monkeypatch.setattr(plots, "plot_track", broken)
    assert main(["series", str(src), "--point", "1", "0", "0", "--out", str(out),
                 "--plot", str(png)]) == 2
    assert out.read_text() == "the old results\n" and not png.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.csv", "o.csv"]  # no temporary
    assert "disk full" in capsys.readouterr().err
