"""Cases (l) and (m), the uncertainty: their rows, ratios and issue 21's targets, the verdicts
of given timings, and a wrong Jacobian or a wrong Monte Carlo sample fails the case."""

from __future__ import annotations

import pytest

from gimbalpin import bench
from gimbalpin.bench import uncertainty_cases as uc
from gimbalpin.bench.runner import add_verdicts, format_report, format_targets
from gimbalpin.uncertainty import image, monte_carlo

KEYS = ["l-pixel", "l-locate", "l-pixel-every", "l-locate-every", "m-pixel", "m-draws-pixel",
        "m-locate", "m-draws-locate"]
TARGETS = {"l-pixel": 5.0, "l-locate": 5.0, "m-pixel": 2.0, "m-locate": 2.0}


def _report(rows):
    return {"machine": {"processor": "x", "cpus": 2, "python": "3", "numpy": "2",
                        "pinocchio": "3"}, "repeats": 1, "quick": True, "results": rows}


def test_rows_report_their_ratios_and_issue_21s_targets():
    rows = add_verdicts(uc.case_uncertainty(1, True, n=3000))
    assert [r["key"] for r in rows] == KEYS
    for r in rows:
        assert r["ratio"] == pytest.approx(r["candidate_us"] / r["baseline_us"], rel=1e-12)
        assert r["candidate_us"] > 0 and r["baseline_us"] > 0
        assert r.get("target") == TARGETS.get(r["key"]), r["key"]
        if "target" in r:
            assert r["met"] == (r["ratio"] <= r["target"])
    by = {r["key"]: r for r in rows}
    assert by["l-pixel"]["k"] == 31 and by["l-locate"]["k"] == 20  # the layouts' columns
    assert by["m-pixel"]["numbers_per_sample"] == 16 and by["m-pixel"]["n"] == 3000
    assert by["m-locate"]["numbers_per_sample"] == 8  # attitude, position, the gimbal's two
    text = format_report(_report(rows))
    assert "first order, pixel and rate (state errors) vs computing them" in text
    assert "Monte Carlo, located point, 3000 samples vs 3000 batch evaluations" in text
    assert "<=5" in text and "<=2" in text


def test_given_timings_give_each_target_its_verdict(monkeypatch):
    """Every candidate 3x its baseline: the first order's 5x met, the Monte Carlo's 2x not."""
    monkeypatch.setattr(uc, "matched_pair", lambda c, b, inner, repeats: (3e-3, 1e-3))
    rows = add_verdicts(uc.case_uncertainty(1, True, n=1000))
    assert {r["key"]: r["met"] for r in rows if "target" in r} == {
        "l-pixel": True, "l-locate": True, "m-pixel": False, "m-locate": False}
    assert "targets: 2 met, 2 missed" in format_targets({"results": rows, "quick": True})


def test_a_wrong_first_order_jacobian_fails_the_case(monkeypatch):
    real = image.camera_jets

    def tilted(*args, **kwargs):
        cam = real(*args, **kwargs)
        cam.v_o_o.der[0] *= 1.001  # the camera's velocity's derivatives off by 0.1 %
        return cam

    monkeypatch.setattr(image, "camera_jets", tilted)
    with pytest.raises(bench.BenchError, match=r"\(l\) the first order's pixel Jacobian: .* "
                       "disagrees"):
        uc.case_uncertainty(1, True, n=1000)


def test_a_wrong_monte_carlo_sample_fails_the_case(monkeypatch):
    real = monte_carlo.sample_pixels

    def shifted(*args, **kwargs):
        uv, uvd = real(*args, **kwargs)
        uv[::7] += 1e-6  # some samples' pixels 1e-6 px off (the check: 1e-10 of ~1000 px)
        return uv, uvd

    monkeypatch.setattr(monte_carlo, "sample_pixels", shifted)
    with pytest.raises(bench.BenchError, match=r"\(m\) a Monte Carlo sample's pixel: .* "
                       "disagrees"):
        uc.case_uncertainty(1, True, n=1000)
