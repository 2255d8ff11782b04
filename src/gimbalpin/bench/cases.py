"""The benchmark cases (a)-(c) and (e): each candidate beside its same-run baseline.

Frames and meaning of each case: :mod:`gimbalpin.bench.runner`.
"""

from __future__ import annotations

import tracemalloc
from typing import Any

import numpy as np
import pinocchio as pin

from ..model.rig import Rig
from ..motion.batch import BatchKinematics
from ..motion.kinematics import camera_motion
from ..motion.pipeline import Pipeline
from ..motion.points import point_velocity
from ..routes.check import sample_scenarios
from ..state import StateBatch
from .timing import check_equal, pair

__all__ = ["case_batch", "case_points", "case_single"]


def case_single(rig: Rig, scen: list[Any], repeats: int, inner: int) -> dict[str, Any]:
    """(a) one state through the hot path vs the raw Pinocchio twist call."""
    pipe = Pipeline(rig)
    args = [(s.state.p_b_w, s.state.R_wb, s.state.v_b_w, s.state.omega_b_b, s.state.alpha,
             s.state.beta, s.state.alpha_dot, s.state.beta_dot, s.p_i_w) for s in scen]
    qv = [(m.q, m.v) for m in (camera_motion(rig, s.state) for s in scen)]
    for a, s in zip(args[:50], scen[:50], strict=True):
        m = camera_motion(rig, s.state)
        check_equal("(a) pipeline", pipe(*a)[1], point_velocity(m, s.p_i_w))
    model, data, fid = rig.model, rig.model.createData(), rig.frame_ids["camera_frame"]
    it = {"k": 0}
    n = len(args)

    def candidate() -> None:
        k = it["k"] = (it["k"] + 1) % n
        pipe(*args[k])

    def raw() -> None:
        k = it["k"] = (it["k"] + 1) % n
        q, v = qv[k]
        pin.forwardKinematics(model, data, q, v)
        pin.getFrameVelocity(model, data, fid, pin.LOCAL)

    c, b = pair(candidate, raw, inner, repeats)
    return {"case": "a", "key": "a", "what": "one state, full pipeline vs raw Pinocchio twist call",
            "candidate_us": c * 1e6, "baseline_us": b * 1e6, "ratio": c / b}


def case_points(rig: Rig, scen: list[Any], sizes: list[int], repeats: int) -> list[dict]:
    """(b) one state, N points vs copying them; (e) its peak memory."""
    m = camera_motion(rig, scen[0].state)
    rng = np.random.default_rng(0)
    out = []
    for n in sizes:
        pts = rng.uniform(-50, 50, (n, 3))
        ref = (pts - m.camera.p_f_w) @ m.camera.R_wf
        ref = -np.cross(m.camera.twist_local[3:], ref) - m.camera.twist_local[:3]
        check_equal(f"(b) {n} points", point_velocity(m, pts), ref)
        inner = max(1, 200_000 // n)
        c, b = pair(lambda pts=pts: point_velocity(m, pts), lambda pts=pts: pts.copy(),
                     inner, repeats)
        tracemalloc.start()
        point_velocity(m, pts)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        out.append({"case": "b", "key": f"b-{n}", "what": f"one state, {n} points vs copying them",
                    "n": n,
                    "candidate_ns_per_point": c / n * 1e9, "baseline_ns_per_point": b / n * 1e9,
                    "ratio": c / b, "throughput_vs_copy": b / c,
                    "peak_bytes": peak, "peak_over_input": peak / pts.nbytes})
    return out


def case_batch(rig: Rig, n: int, repeats: int) -> list[dict]:
    """(c) N states: batch vs a loop of the hot path and vs raw Pinocchio; (e) its memory."""
    scen = sample_scenarios(rig, n, seed=1)
    batch = StateBatch.from_states([s.state for s in scen])
    P = np.array([s.p_i_w for s in scen])
    bk = BatchKinematics(rig)
    res = bk.run(batch, P, frames=("camera",))
    for i in range(0, n, max(1, n // 200)):
        m = camera_motion(rig, scen[i].state)
        check_equal("(c) batch twist", res.camera.twist_local[i], m.camera.twist_local)
        check_equal("(c) batch point", res.pdot_i_c[i], point_velocity(m, scen[i].p_i_w))
    pipe = Pipeline(rig)
    sub = scen[: min(n, 5000)]
    args = [(s.state.p_b_w, s.state.R_wb, s.state.v_b_w, s.state.omega_b_b, s.state.alpha,
             s.state.beta, s.state.alpha_dot, s.state.beta_dot, s.p_i_w) for s in sub]
    qv = [(m.q, m.v) for m in (camera_motion(rig, s.state) for s in sub)]
    model, data, fid = rig.model, rig.model.createData(), rig.frame_ids["camera_frame"]

    def loop() -> None:
        for a in args:
            pipe(*a)

    def raw() -> None:
        for q, v in qv:
            pin.forwardKinematics(model, data, q, v)
            pin.getFrameVelocity(model, data, fid, pin.LOCAL)

    c, b_loop = pair(lambda: bk.run(batch, P, frames=("camera",)), loop, 1, repeats)
    _, b_raw = pair(lambda: None, raw, 1, repeats)
    per_c, per_loop, per_raw = c / n, b_loop / len(sub), b_raw / len(sub)
    tracemalloc.start()
    bk.run(batch, P, frames=("camera",))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    inputs = sum(getattr(batch, k).nbytes for k in ("p_b_w", "R_wb", "v_b_w", "omega_b_b",
                                                     "alpha", "beta", "alpha_dot", "beta_dot"))
    return [
        {"case": "c", "key": "c-loop",
         "what": f"{n} states, batch vs a loop of the single-state pipeline",
         "n": n, "candidate_us_per_state": per_c * 1e6, "baseline_us_per_state": per_loop * 1e6,
         "ratio": per_c / per_loop},
        {"case": "c", "key": "c-raw", "what": f"{n} states, batch vs raw Pinocchio per state",
         "n": n,
         "candidate_us_per_state": per_c * 1e6, "baseline_us_per_state": per_raw * 1e6,
         "ratio": per_c / per_raw},
        {"case": "e", "what": f"peak memory of the batch path, {n} states", "n": n,
         "peak_bytes": peak, "peak_over_input": peak / (inputs + P.nbytes)},
    ]

