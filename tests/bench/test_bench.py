"""The benchmark suite: every case reported, its ratios consistent, and a wrong path fails it;
its outputs checked first and written together; a missing or foreign --compare file is an
error."""

from __future__ import annotations

import inspect
import json

import pytest

import gimbalpin as gp
from gimbalpin import bench
from gimbalpin.bench.cases import BATCH_MODES, HOT_CASES, LENSES
from gimbalpin.cli import main


# the whole quick suite (11-17 s); test_a_disagreeing_path_fails_the_suite runs part of it
@pytest.mark.slow
def test_quick_suite_reports_every_case_consistently(tmp_path, capsys):
    out = tmp_path / "b.json"
    assert main(["bench", "--quick", "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    keys = {r.get("key") for r in report["results"]}
    want = ({f"a-{n}-{m}" for n, m, _ in HOT_CASES}
            | {f"c-{k}-{m}" for k in ("raw", "loop") for m in BATCH_MODES}
            | {f"c-{m}-vs-follow" for m in BATCH_MODES[1:]} | {"b-1000", "b-100000"}
            | {"c-raw-head3"}  # the 3-axis head's batch path
            | {f"j-lens-{m}-{gp.motion.kernels.accelerator()}" for m, _, _ in LENSES}
            | {"k-footprint-dem"}  # issue 20's footprint on a 3601 x 3601 model
            | {"l-pixel", "l-locate", "m-pixel", "m-locate"})  # issue 21's uncertainty
    assert want <= keys, want - keys
    for r in report["results"]:
        if "candidate_us" in r:  # the ratio is the two times measured, not a number made up
            assert r["ratio"] == pytest.approx(r["candidate_us"] / r["baseline_us"], rel=1e-12)
        if "candidate_us_per_state" in r:
            assert r["ratio"] == pytest.approx(
                r["candidate_us_per_state"] / r["baseline_us_per_state"], rel=1e-12)
        if r.get("key", "").startswith("a-"):  # the target HOT_CASES states for it
            assert r["target"] == {f"a-{n}-{m}": t for n, m, t in HOT_CASES}[r["key"]]
    text = capsys.readouterr().out
    for n, m, _ in HOT_CASES:
        assert f"{n}, {m}" in text
    assert "skipped" in text or "MuJoCo" in text
    targets = [r for r in report["results"] if "target" in r]
    assert targets and all(r["met"] == (r["ratio"] <= r["target"]) for r in targets)
    assert f"targets: {sum(r['met'] for r in targets)} met" in text
    assert main(["bench", "--quick", "--compare", str(out)]) == 0
    compared = capsys.readouterr().out
    first = next(r for r in report["results"] if r.get("key") == "a-default-follow")
    row = next(line for line in compared.splitlines() if "default, follow" in line)
    assert row.rstrip().endswith(f"{first['ratio']:.2f}")  # the recorded ratio, beside the new


@pytest.mark.parametrize("target", ["pipeline", "batch"])
def test_a_disagreeing_path_fails_the_suite(monkeypatch, target):
    from gimbalpin.motion import batch, pipeline

    if target == "pipeline":
        real = pipeline.Pipeline.__call__

        def wrong(self, *args, **kwargs):
            twist, pdot = real(self, *args, **kwargs)
            return twist, pdot + 1e-6

        monkeypatch.setattr(pipeline.Pipeline, "__call__", wrong)
    else:
        real_run = batch.BatchChain.run

        def wrong_run(self, *args, **kwargs):
            res = real_run(self, *args, **kwargs)
            res.pdot_i_c[::7] += 1e-6  # a few states wrong
            return res

        monkeypatch.setattr(batch.BatchChain, "run", wrong_run)
    with pytest.raises(bench.BenchError, match="disagrees"):
        bench.run_suite(quick=True)


def _fake_report(**kwargs):
    return {"machine": {"processor": "x", "cpus": 2, "python": "3", "numpy": "2",
                        "pinocchio": "3"}, "quick": True, "repeats": 1, "results": []}


def test_bench_outputs_are_checked_first_and_written_together(tmp_path, capsys, monkeypatch):
    from gimbalpin.bench import runner

    monkeypatch.setattr(runner, "run_suite", lambda **k: pytest.fail("ran before the check"))
    assert main(["bench", "--quick", "--json", str(tmp_path / "no" / "b.json")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["bench", "--quick", "--plot", str(tmp_path / "b.xyz")]) == 2
    assert "--plot: expected a file name ending in one of" in capsys.readouterr().err
    monkeypatch.setattr(runner, "run_suite", _fake_report)
    monkeypatch.setattr(runner, "plot", lambda report, path: (_ for _ in ()).throw(
        gp.InputFileError(path, "cannot be written (disk full)")))
    assert main(["bench", "--quick", "--json", str(tmp_path / "b.json"), "--plot",
                 str(tmp_path / "b.png")]) == 2
    assert "disk full" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # the JSON waits for the plot: neither is written
    monkeypatch.undo()
    monkeypatch.setattr(runner, "run_suite", _fake_report)
    assert main(["bench", "--quick", "--json", str(tmp_path / "b.json"), "--plot",
                 str(tmp_path / "b.png")]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.json", "b.png"]


def test_bench_compare_with_a_missing_or_foreign_file_is_an_error(tmp_path, capsys):
    assert main(["bench", "--quick", "--compare", str(tmp_path / "nothere.json")]) == 2
    assert "nothere.json" in capsys.readouterr().err
    (tmp_path / "x.json").write_text("[1, 2]")
    assert main(["bench", "--quick", "--compare", str(tmp_path / "x.json")]) == 2


# ------------------------------------------------------------------ met or missed, and the N


def _rows(*ratios_targets):
    return [{"case": "a", "key": f"a-{k}", "what": f"case {k}", "candidate_us": r,
             "baseline_us": 1.0, "ratio": r, "target": t}
            for k, (r, t) in enumerate(ratios_targets)]


def test_met_is_the_ratio_within_its_threshold_boundary_included():
    from gimbalpin.bench.runner import add_verdicts, format_report

    rows = add_verdicts(_rows((9.99, 10.0), (10.0, 10.0), (10.01, 10.0), (0.6, 0.5)))
    assert [r["met"] for r in rows] == [True, True, False, False]
    text = format_report({"machine": {"processor": "x", "cpus": 2, "python": "3",
                                      "numpy": "2", "pinocchio": "3"}, "repeats": 1,
                          "quick": True, "results": rows})
    assert "targets: 2 met, 2 missed (quick run" in text
    assert "  met    (a) case 1: 10x, target <= 10x" in text
    assert "  MISSED (a) case 2: 10x, target <= 10x" in text  # 10.01 to 3 digits, still missed
    assert "  MISSED (a) case 3: 0.6x, target <= 0.5x" in text
    table = [line for line in text.splitlines() if line.startswith("a    case")]
    assert [line.split()[-1] for line in table] == ["met", "met", "MISSED", "MISSED"]


def test_injected_timings_give_each_target_its_verdict(monkeypatch):
    """Case (a) with its timings replaced: every hot-path case at 20x raw Pinocchio misses
    the bundled rig's 10x target and the 3-axis head's 15x ones, and meets the 30x ones
    (HOT_CASES states them)."""
    from gimbalpin.bench import cases
    from gimbalpin.bench.runner import add_verdicts, format_targets

    monkeypatch.setattr(cases, "pair", lambda c, b, inner, repeats: (20e-6, 1e-6))
    rows = add_verdicts(cases.case_single(1, 1))
    assert {r["key"]: r["met"] for r in rows} == {
        f"a-{n}-{m}": 20.0 <= t for n, m, t in HOT_CASES}
    text = format_targets({"results": rows})
    assert "targets: 6 met, 3 missed" in text
    assert ("MISSED (a) one state, hot path vs raw Pinocchio twist call: default, follow: 20x, "
            "target <= 10x") in text


@pytest.mark.parametrize("quick", [True, False])
def test_quick_runs_every_target_at_the_n_it_is_stated_for(monkeypatch, quick):
    from gimbalpin.bench import cases, flow_cases, peers, runner, track_cases

    seen = {}

    def record(name, rows=()):
        def fake(*args):
            seen[name] = args
            return [dict(r) for r in rows]
        return fake

    raw = {"case": "c", "key": "c-raw-follow", "candidate_us_per_state": 0.3}
    lens_case = cases.case_lens
    footprint_case = cases.case_footprint
    monkeypatch.setattr(cases, "case_single", record("single"))
    monkeypatch.setattr(cases, "case_points", record("points"))
    monkeypatch.setattr(cases, "case_batch", record("batch", [raw]))
    monkeypatch.setattr(peers, "case_peers", record("peers"))
    monkeypatch.setattr(track_cases, "case_track", record("track"))
    monkeypatch.setattr(flow_cases, "case_flow", record("flow"))
    monkeypatch.setattr(cases, "case_lens", record("lens"))
    monkeypatch.setattr(cases, "case_footprint", record("footprint"))
    runner.run_suite(quick=quick)
    assert seen["batch"][0] == runner.BATCH_STATES == 100_000  # (c): "10^5 states"
    assert 10_000 in {*cases.SMALL_SIZES, 10_000, *seen["points"][2]}  # (b)'s target's N
    assert seen["single"][0] == (3 if quick else 7)  # what quick saves: repeats
    assert seen["lens"] == (3 if quick else 7,)  # (j) at its default N, issue 19's 10^6 points
    assert inspect.signature(lens_case).parameters["n"].default == 1_000_000
    assert seen["footprint"] == (3 if quick else 7,)  # (k) at a 1 arc-second tile's nodes
    assert inspect.signature(footprint_case).parameters["n"].default == 3601


def test_one_definition_of_the_options_for_both_entry_points(tmp_path, capsys):
    import argparse

    from gimbalpin.bench import runner
    from gimbalpin.cli.main import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    cli = {a.dest: (a.option_strings, a.help) for a in sub.choices["bench"]._actions}
    own = {a.dest: (a.option_strings, a.help)
           for a in runner.add_arguments(argparse.ArgumentParser())._actions}
    assert cli == own
    missing = str(tmp_path / "nothere.json")
    assert runner.main(["--quick", "--compare", missing]) == 2  # python -m gimbalpin.bench
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nothere.json" in err and "Traceback" not in err
    assert runner.main(["--bogus"]) == 2
