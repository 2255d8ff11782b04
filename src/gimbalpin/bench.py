"""The benchmark suite: every figure a ratio against a baseline measured in the same run.

Run ``gimbalpin bench [--quick] [--json OUT.json] [--plot OUT.png]`` (or
``python benchmarks/run.py``). Each case times the candidate and its baseline alternately,
``repeats`` times, and reports medians; the machine is described in the output. Cases:

(a) one state, full pipeline (state in, stabilizer solved, camera twist, one point's velocity
    out: :class:`gimbalpin.pipeline.Pipeline`) vs the raw Pinocchio calls it needs
    (``forwardKinematics(q, v)`` + ``getFrameVelocity``, q and v given);
(b) one state, N points (:func:`gimbalpin.point_velocity`) vs copying the same bytes;
(c) N states (a trajectory): the batch path vs a Python loop of the single-state pipeline and
    vs raw Pinocchio per state;
(d) peers, where installed (Drake, MuJoCo): their twist of the same chain; skipped otherwise;
(e) peak memory (tracemalloc) of (b) and (c), against the size of their inputs.

Every case also checks that the candidate agrees with the reference path; a disagreement or an
exception is an error (non-zero exit), timing never is.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from .batch import BatchKinematics
from .check import sample_scenarios
from .errors import GimbalpinError
from .kinematics import camera_motion
from .pipeline import Pipeline
from .points import point_velocity
from .rig import Rig
from .state import StateBatch

__all__ = ["BenchError", "machine", "run_suite"]


class BenchError(GimbalpinError):
    """A benchmark path disagreed with its reference (a bug, not a slow machine)."""


def machine() -> dict[str, Any]:
    """What this machine is (for the report)."""
    info: dict[str, Any] = {
        "python": platform.python_version(), "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
        "numpy": np.__version__, "pinocchio": pin.__version__,
    }
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:  # pragma: no cover - not Linux
        pass
    return info


def _time(fn: Callable[[], Any], inner: int) -> float:
    t0 = time.perf_counter()
    for _ in range(inner):
        fn()
    return (time.perf_counter() - t0) / inner


def _pair(candidate: Callable[[], Any], baseline: Callable[[], Any], inner: int,
          repeats: int) -> tuple[float, float]:
    """Median seconds per call of candidate and baseline, timed alternately."""
    candidate()
    baseline()
    c, b = [], []
    for _ in range(repeats):
        c.append(_time(candidate, inner))
        b.append(_time(baseline, inner))
    return statistics.median(c), statistics.median(b)


def _check(name: str, a: np.ndarray, b: np.ndarray, tol: float = 1e-12) -> None:
    scale = max(1.0, float(np.max(np.abs(b))))
    diff = float(np.max(np.abs(np.asarray(a) - np.asarray(b))))
    if not diff <= tol * scale:
        raise BenchError(f"{name}: the benchmarked path disagrees with the reference by {diff:.3g}")


def _case_single(rig: Rig, scen: list[Any], repeats: int, inner: int) -> dict[str, Any]:
    pipe = Pipeline(rig)
    args = [(s.state.p_b_w, s.state.R_wb, s.state.v_b_w, s.state.omega_b_b, s.state.alpha,
             s.state.beta, s.state.alpha_dot, s.state.beta_dot, s.p_i_w) for s in scen]
    qv = [(m.q, m.v) for m in (camera_motion(rig, s.state) for s in scen)]
    for a, s in zip(args[:50], scen[:50], strict=True):
        m = camera_motion(rig, s.state)
        _check("(a) pipeline", pipe(*a)[1], point_velocity(m, s.p_i_w))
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

    c, b = _pair(candidate, raw, inner, repeats)
    return {"case": "a", "key": "a", "what": "one state, full pipeline vs raw Pinocchio twist call",
            "candidate_us": c * 1e6, "baseline_us": b * 1e6, "ratio": c / b}


def _case_points(rig: Rig, scen: list[Any], sizes: list[int], repeats: int) -> list[dict]:
    m = camera_motion(rig, scen[0].state)
    rng = np.random.default_rng(0)
    out = []
    for n in sizes:
        pts = rng.uniform(-50, 50, (n, 3))
        ref = (pts - m.camera.p_f_w) @ m.camera.R_wf
        ref = -np.cross(m.camera.twist_local[3:], ref) - m.camera.twist_local[:3]
        _check(f"(b) {n} points", point_velocity(m, pts), ref)
        inner = max(1, 200_000 // n)
        c, b = _pair(lambda pts=pts: point_velocity(m, pts), lambda pts=pts: pts.copy(),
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


def _case_batch(rig: Rig, n: int, repeats: int) -> list[dict]:
    scen = sample_scenarios(rig, n, seed=1)
    batch = StateBatch.from_states([s.state for s in scen])
    P = np.array([s.p_i_w for s in scen])
    bk = BatchKinematics(rig)
    res = bk.run(batch, P, frames=("camera",))
    for i in range(0, n, max(1, n // 200)):
        m = camera_motion(rig, scen[i].state)
        _check("(c) batch twist", res.camera.twist_local[i], m.camera.twist_local)
        _check("(c) batch point", res.pdot_i_c[i], point_velocity(m, scen[i].p_i_w))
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

    c, b_loop = _pair(lambda: bk.run(batch, P, frames=("camera",)), loop, 1, repeats)
    _, b_raw = _pair(lambda: None, raw, 1, repeats)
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


def _mujoco_case(rig: Rig, repeats: int, batch_us: float) -> list[dict]:
    """MuJoCo's twist of the same chain: the URDF compiled by MuJoCo, a free joint added."""
    import mujoco

    text = rig.urdf_text or ""
    text = text.replace(f'<robot name="{rig.model.name}">',
                        f'<robot name="{rig.model.name}"><mujoco><compiler discardvisual="true" '
                        'fusestatic="false"/></mujoco>', 1)
    import tempfile

    m0 = mujoco.MjModel.from_xml_string(text)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "rig.xml")
        mujoco.mj_saveLastXML(path, m0)
        with open(path) as fh:
            xml = fh.read()
    base = rig.names["base_link"]
    xml = xml.replace(f'<body name="{base}">', f'<body name="{base}"><freejoint/>', 1)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, rig.names["camera_frame"])
    scen = sample_scenarios(rig, 300, seed=3)
    vel = np.zeros(6)
    states = []
    for s in scen:  # MuJoCo's free joint: quaternion w first, linear velocity in the world
        mo = camera_motion(rig, s.state)
        quat = pin.Quaternion(s.state.R_wb)
        qpos = np.r_[s.state.p_b_w, quat.w, quat.x, quat.y, quat.z, mo.q[7:]]
        qvel = np.r_[s.state.v_b_w, s.state.omega_b_b, mo.v[6:]]
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, bid, vel, 1)
        _check("(d) MuJoCo twist", np.r_[vel[3:], vel[:3]], mo.camera.twist_local)
        states.append((qpos, qvel))

    def peer() -> None:
        for qpos, qvel in states:
            d.qpos[:], d.qvel[:] = qpos, qvel
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_comVel(m, d)
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, bid, vel, 1)

    per = statistics.median(_time(peer, 1) for _ in range(repeats)) / len(states)
    return [{"case": "d", "key": "d-mujoco", "what": "MuJoCo's camera twist per state (agrees "
             "to 1e-12) vs the batch path", "candidate_us_per_state": batch_us,
             "baseline_us_per_state": per * 1e6, "ratio": batch_us / (per * 1e6)}]


def _case_peers(rig: Rig, repeats: int, batch_us: float) -> list[dict]:
    out: list[dict] = []
    try:
        __import__("pydrake")
    except ImportError:
        out.append({"case": "d", "what": "pydrake: not installed, skipped", "skipped": True})
    else:  # pragma: no cover - not installed here
        out.append({"case": "d", "what": "pydrake is installed; its rig model is not built by "
                    "this suite yet", "skipped": True})
    try:
        __import__("mujoco")
    except ImportError:
        out.append({"case": "d", "what": "mujoco: not installed, skipped", "skipped": True})
    else:
        out += _mujoco_case(rig, repeats, batch_us)
    return out


def run_suite(quick: bool = False, rig: Rig | None = None) -> dict[str, Any]:
    """Run the suite; returns the report (see the module docstring).

    Args:
        quick: a few seconds in all (smaller N, fewer repeats), for CI.
        rig: the rig (default: the bundled one).

    Raises:
        BenchError: a benchmarked path disagreed with its reference.
    """
    rig = Rig.default() if rig is None else rig
    repeats = 3 if quick else 7
    scen = sample_scenarios(rig, 500, seed=0)
    results = [_case_single(rig, scen, repeats, 500 if quick else 4000)]
    sizes = [1_000, 100_000] if quick else [1_000, 10_000, 100_000, 1_000_000, 10_000_000]
    results += _case_points(rig, scen, sizes, repeats)
    results += _case_batch(rig, 20_000 if quick else 100_000, repeats)
    batch_us = next(r["candidate_us_per_state"] for r in results if r.get("key") == "c-raw")
    results += _case_peers(rig, repeats, batch_us)
    return {"machine": machine(), "quick": quick, "repeats": repeats, "results": results}


def format_report(report: dict[str, Any], recorded: dict[str, Any] | None = None) -> str:
    """A table; with ``recorded`` (an earlier report), each ratio beside its recorded value."""
    old = {}
    if recorded:
        old = {r.get("key", r["what"]): r.get("ratio") for r in recorded.get("results", [])}
    lines = [f"machine: {report['machine'].get('cpu', report['machine']['processor'])}, "
             f"{report['machine']['cpus']} cpus, Python {report['machine']['python']}, numpy "
             f"{report['machine']['numpy']}, pinocchio {report['machine']['pinocchio']}; "
             f"medians of {report['repeats']} repeats",
             f"{'case':<4} {'what':<62} {'candidate':>12} {'baseline':>12} {'ratio':>7}"
             + (f" {'recorded':>9}" if recorded else "")]
    for r in report["results"]:
        if r["case"] == "b" and "peak_bytes" in r:
            lines.append(f"{'e':<4} {'peak memory of ' + r['what'].split(' vs')[0][11:]:<62} "
                         f"{r['peak_bytes'] / 1e6:>9.1f} MB {'':>12} "
                         f"{r['peak_over_input']:>6.2f}x input")
        if r.get("skipped"):
            lines.append(f"{r['case']:<4} {r['what']}")
            continue
        if "peak_bytes" in r and "ratio" not in r:
            lines.append(f"{r['case']:<4} {r['what']:<62} {r['peak_bytes'] / 1e6:>9.1f} MB "
                         f"{'':>12} {r['peak_over_input']:>6.2f}x input")
            continue
        if "candidate_us" in r:
            cand, base = f"{r['candidate_us']:.2f} us", f"{r['baseline_us']:.2f} us"
        elif "candidate_ns_per_point" in r:
            cand = f"{r['candidate_ns_per_point']:.2f} ns/pt"
            base = f"{r['baseline_ns_per_point']:.2f} ns/pt"
        else:
            cand = f"{r['candidate_us_per_state']:.3f} us/st"
            base = f"{r['baseline_us_per_state']:.3f} us/st"
        line = f"{r['case']:<4} {r['what']:<62} {cand:>12} {base:>12} {r['ratio']:>7.2f}"
        if recorded:
            prev = old.get(r.get("key", r["what"]))
            line += f" {prev:>9.2f}" if prev is not None else f" {'-':>9}"
        lines.append(line)
    return "\n".join(lines)


def plot(report: dict[str, Any], path: str) -> str:
    """A log-log plot of time per call against N for (b) and (c) (needs matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = [r for r in report["results"] if r["case"] == "b"]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    n = [r["n"] for r in pts]
    ax.loglog(n, [r["candidate_ns_per_point"] * r["n"] * 1e-3 for r in pts], "o-",
              label="point_velocity, N points [us per call]")
    ax.loglog(n, [r["baseline_ns_per_point"] * r["n"] * 1e-3 for r in pts], "s--",
              label="copying the same bytes [us]")
    for r in report["results"]:
        if r["case"] == "c" and "loop" in r["what"]:
            ax.loglog([r["n"]], [r["candidate_us_per_state"] * r["n"]], "^",
                      label=f"batch path, {r['n']} states [us]")
            ax.loglog([r["n"]], [r["baseline_us_per_state"] * r["n"]], "v",
                      label="loop of the single-state pipeline [us]")
    ax.set_xlabel("N (points or states)")
    ax.set_ylabel("time per call [us]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    """``python -m gimbalpin.bench`` (the CLI's ``gimbalpin bench`` calls the same)."""
    import argparse

    p = argparse.ArgumentParser(prog="gimbalpin bench")
    p.add_argument("--quick", action="store_true")
    p.add_argument("--json", metavar="OUT.json")
    p.add_argument("--plot", metavar="OUT.png")
    p.add_argument("--compare", metavar="RECORDED.json")
    a = p.parse_args(argv)
    recorded = None
    if a.compare and os.path.exists(a.compare):  # read first: a bad file fails before the runs
        from .errors import InputFileError
        from .files import MAX_JSON_BYTES, read_input_text

        text = read_input_text(a.compare, "a bench report (JSON)", MAX_JSON_BYTES)
        try:
            recorded = json.loads(text)
        except (ValueError, RecursionError) as exc:
            raise InputFileError(a.compare, f"not a bench report (invalid JSON: {exc})") from None
        if not isinstance(recorded, dict):
            raise InputFileError(a.compare, "not a bench report (a JSON object is expected)")
    report = run_suite(quick=a.quick)
    print(format_report(report, recorded))
    if a.json:
        from .urdfio import atomic_write

        atomic_write(a.json, json.dumps(report, indent=2))
    if a.plot:
        plot(report, a.plot)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
