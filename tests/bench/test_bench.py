"""The benchmark suite: every case reported, its ratios consistent, and a wrong path fails it;
its outputs checked first and written together; a missing or foreign --compare file is an
error."""

from __future__ import annotations

import json

import pytest

import gimbalpin as gp
from gimbalpin import bench
from gimbalpin.bench.cases import BATCH_MODES, HOT_CASES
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
            | {f"c-{m}-vs-follow" for m in BATCH_MODES[1:]} | {"b-1000", "b-100000"})
    assert want <= keys, want - keys
    for r in report["results"]:
        if "candidate_us" in r:  # the ratio is the two times measured, not a number made up
            assert r["ratio"] == pytest.approx(r["candidate_us"] / r["baseline_us"], rel=1e-12)
        if "candidate_us_per_state" in r:
            assert r["ratio"] == pytest.approx(
                r["candidate_us_per_state"] / r["baseline_us_per_state"], rel=1e-12)
        if r.get("key", "").startswith("a-"):
            assert r["target"] in (10.0, 30.0)
    text = capsys.readouterr().out
    for n, m, _ in HOT_CASES:
        assert f"{n}, {m}" in text
    assert "skipped" in text or "MuJoCo" in text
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
