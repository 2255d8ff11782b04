"""The benchmark suite runs, reports ratios, and fails only when a path disagrees."""

from __future__ import annotations

import json

import pytest

from gimbalpin import bench
from gimbalpin.cli import main


def test_quick_suite_reports_every_case(tmp_path, capsys):
    out = tmp_path / "b.json"
    assert main(["bench", "--quick", "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    cases = {r["case"] for r in report["results"]}
    assert cases == {"a", "b", "c", "d", "e"}
    assert report["machine"]["cpus"] >= 1
    for r in report["results"]:
        if "ratio" in r:
            assert r["ratio"] > 0
    text = capsys.readouterr().out
    assert "full pipeline" in text and "skipped" in text
    assert main(["bench", "--quick", "--compare", str(out)]) == 0
    assert "recorded" in capsys.readouterr().out


def test_a_disagreeing_path_fails_the_suite(monkeypatch):
    from gimbalpin.motion import pipeline

    real = pipeline.Pipeline.__call__

    def wrong(self, *args, **kwargs):
        twist, pdot = real(self, *args, **kwargs)
        return twist, pdot + 1e-6

    monkeypatch.setattr(pipeline.Pipeline, "__call__", wrong)
    with pytest.raises(bench.BenchError, match="disagrees"):
        bench.run_suite(quick=True)
