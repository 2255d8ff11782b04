"""Replay trusts the log no more than PX4 does: samples its validity flags mark are refused
(naming the flags and how many samples each marks) unless --allow-invalid, which marks them in
the CSV; a rate that is not finite, not positive or absurdly large is a clean error with the
limit; outputs are checked (and matplotlib imported) before anything is computed, and written
together. Flag patterns are generated (seeded) on logs written with pyulog."""

from __future__ import annotations

import csv
import sys

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.flight import replay
from gimbalpin.flight.replay import MAX_REPLAY_SAMPLES, VALIDITY_FLAGS, read_px4_log
from px4_data import LOGS, needs_logs

pyulog = pytest.importorskip("pyulog")


def _write_log(path, flags, rate_hz=50, seconds=2.0):
    """A ULog (a real log's formats) of a slow climb, with ``flags``: name -> (N,) 0/1."""
    u = pyulog.ULog(str(LOGS[-1]), ["vehicle_attitude", "vehicle_angular_velocity",
                                    "vehicle_local_position"])
    n = int(rate_hz * seconds)
    t_us = (1_000_000 + np.arange(n) * (1_000_000 // rate_hz)).astype(np.uint64)
    for d in u.data_list:
        for k in list(d.data):
            d.data[k] = np.zeros(n, dtype=d.data[k].dtype)
        d.data["timestamp"] = t_us.copy()
        if d.name == "vehicle_attitude":
            d.data["q[0]"][:] = 1
        if d.name == "vehicle_local_position":
            d.data["z"][:] = -10.0 - 0.1 * np.arange(n) / rate_hz
            d.data["vz"][:] = -0.1
            for k in d.data:
                if k.endswith("_valid"):
                    d.data[k][:] = 1
            for k, v in flags.items():
                d.data[k] = np.asarray(v, dtype=d.data[k].dtype)
    u.write_ulog(str(path))
    return (t_us * 1e-6), n


def _expected_mask(t_log, marked, rate):
    """Independently: a resampled time is marked when either log sample around it is."""
    t = np.arange(t_log[0], t_log[-1], 1.0 / rate)
    out = []
    for tk in t:
        i = max(m for m in range(len(t_log)) if t_log[m] <= tk)
        j = min(i + 1, len(t_log) - 1)
        out.append(bool(marked[i] or marked[j]))
    return np.array(out)


@needs_logs
def test_generated_flag_patterns_are_refused_and_marked(tmp_path):
    rng = np.random.default_rng(17)
    for case in range(8):
        n = 100
        flags = {}
        for name in rng.choice(list(VALIDITY_FLAGS), size=rng.integers(0, 3), replace=False):
            v = np.ones(n)
            a = int(rng.integers(0, n))
            v[a:a + int(rng.integers(1, 30))] = 0
            flags[str(name)] = v
        path = tmp_path / f"f{case}.ulg"
        t_log, _ = _write_log(path, flags)
        rate = float(rng.choice([13.0, 37.0, 50.0]))
        marked = np.zeros(n, dtype=bool)
        for v in flags.values():
            marked |= v == 0
        expected = _expected_mask(t_log, marked, rate)
        if not expected.any():
            series = read_px4_log(path, rate=rate)
            assert not series.invalid.any()
            continue
        with pytest.raises(gp.InputFileError) as info:
            read_px4_log(path, rate=rate)
        msg = str(info.value)
        for name, v in flags.items():
            assert f" {name} is 0 in {int((v == 0).sum())}" in msg, msg
        for name in set(VALIDITY_FLAGS) - set(flags):
            assert f" {name} is 0" not in msg
        assert f"they reach {int(expected.sum())} of the {len(expected)} replayed samples" in msg
        assert "--allow-invalid" in msg
        series = read_px4_log(path, rate=rate, allow_invalid=True)
        assert np.array_equal(series.invalid, expected), case
        out = tmp_path / f"r{case}.csv"
        assert main(["replay", str(path), "--point", "3", "0", "0", "--out", str(out),
                     "--rate", str(rate), "--allow-invalid"]) == 0
        column = [float(r["log_invalid"]) for r in csv.DictReader(out.open())]
        assert np.array_equal(np.array(column) == 1.0, expected)


@needs_logs
@pytest.mark.parametrize("log", LOGS, ids=[p.name for p in LOGS])
def test_the_shared_logs_are_flagged_and_say_so(log, tmp_path, capsys):
    u = pyulog.ULog(str(log), ["vehicle_local_position"])
    pos = u.data_list[0].data
    counts = {f: int((pos[f] == 0).sum()) for f in VALIDITY_FLAGS}
    assert counts["xy_valid"] == counts["v_xy_valid"] == len(pos["timestamp"])  # as found
    out = tmp_path / "r.csv"
    assert main(["replay", str(log), "--point", "5", "5", "0", "--out", str(out)]) == 2
    o, err = capsys.readouterr()
    assert o == "" and not out.exists() and len(err.strip().splitlines()) == 1
    for flag, c in counts.items():
        assert (f" {flag} is 0 in {c}" in err) == (c > 0), err


@pytest.mark.parametrize("rate", [float("inf"), float("nan"), 0.0, -5.0, True, "50", 1e12,
                                  1e300])
def test_a_bad_rate_is_a_clean_error(rate):
    if rate in (1e12, 1e300) and not LOGS:
        pytest.skip("the limit depends on a log's span")
    with pytest.raises(gp.InvalidInputError, match="^rate: expected"):
        read_px4_log(LOGS[0] if LOGS else "none.ulg", rate=rate)


@needs_logs
@pytest.mark.parametrize("rate", ["inf", "nan", "0", "-1", "1e12", "1e300", "abc"])
def test_a_bad_rate_on_the_command_line(rate, tmp_path, capsys):
    out = tmp_path / "r.csv"
    code = main(["replay", str(LOGS[0]), "--point", "0", "0", "0", "--out", str(out),
                 "--rate", rate, "--allow-invalid"])
    assert code == 2 and not out.exists()
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "rate" in err, err
    if rate in ("1e12", "1e300"):
        assert f"at most {MAX_REPLAY_SAMPLES} samples" in err


def _no_compute(monkeypatch):
    def refuse(*a, **k):
        raise AssertionError("computed before the outputs were checked")

    monkeypatch.setattr(replay, "evaluate_series", refuse)


def _states_csv(tmp_path, rig):
    from gimbalpin.flight.series import FlightSeries, write_results_csv

    sc = gp.sample_scenarios(rig, 5, seed=1)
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
