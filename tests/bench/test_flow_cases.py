"""The benchmark cases of issue 13: reported with their targets, and a wrong path fails them."""

from __future__ import annotations

import pytest

import gimbalpin as gp
from gimbalpin import bench
from gimbalpin.bench import flow_cases
from gimbalpin.bench.runner import format_report
from gimbalpin.motion import kernels


def test_flow_and_points_cases_report_ratios_and_targets(rig):
    results = flow_cases.case_flow(rig, 1)
    keys = {r["key"] for r in results}
    used = kernels.accelerator()
    assert {f"f-flow-{used}", f"g-points-rows-{used}", f"g-points-columns-{used}"} <= keys
    for r in results:
        assert r["ratio"] == pytest.approx(r["candidate_us"] / r["baseline_us"], rel=1e-12)
        assert "threads" in r["blas"]
        if r["accelerator"] == used and r["key"].startswith("f-"):
            assert r["target"] == 4.0
        if r["accelerator"] == used and r["key"].startswith("g-"):
            assert r["target"] == 2.0
    if used == "numba":  # the numpy fallback is measured beside it, without a target
        assert {"f-flow-numpy", "g-points-rows-numpy"} <= keys
    text = format_report({"machine": {"processor": "x", "cpus": 2, "python": "3",
                                            "numpy": "2", "pinocchio": "3"}, "repeats": 1,
                                "results": results})
    assert "flow field, 1920x1080" in text and "<=4" in text and "<=2" in text


@pytest.mark.parametrize("target", ["flow", "points"])
def test_a_wrong_flow_or_point_path_fails_the_case(rig, monkeypatch, target):
    if target == "flow":
        real = flow_cases.flow_field

        def wrong(*args, **kwargs):
            out = real(*args, **kwargs)
            out *= out.dtype.type(1 + 1e-8)  # 1e-8 relative: float64's check sees it
            return out

        monkeypatch.setattr(flow_cases, "flow_field", wrong)
    else:
        real_pv = flow_cases.point_velocity

        def wrong_pv(*args, **kwargs):
            out = real_pv(*args, **kwargs)
            if out.shape[0] == 3:
                out[:, 17] += 1e-9
            else:
                out[17] += 1e-9
            return out

        monkeypatch.setattr(flow_cases, "point_velocity", wrong_pv)
    with pytest.raises(bench.BenchError, match="disagrees"):
        flow_cases.case_flow(gp.Rig.default(), 1)
