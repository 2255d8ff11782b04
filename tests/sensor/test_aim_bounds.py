"""aim at a target too far, or moving too fast for its rates to stay finite: named (issue 22).

Generated (seeded) targets over the float range, in every direction and from bodies at any
place: beyond :data:`gimbalpin.budgets.MAX_TARGET_DISTANCE` from the body the library refuses
naming ``target.position`` (a 1e300 m target was a "singular aim" naming nothing), within it
the aim holds the target on the optical axis (checked through ``camera_motion``, which shares
nothing with the solve). Velocities near the float range's end either give finite rates that
keep the target still in the image, or are refused naming ``target.velocity``. Through the
command line (a child under a memory cap) the state file's ``point.position`` /
``point.velocity`` are named, in one line, exit 2, the state file unchanged. A previous
aim of any kind that is none is named ``previous``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import gimbalpin as gp
from capped import one_line_refusal, run, snapshot
from gimbalpin.budgets import MAX_TARGET_DISTANCE
from gimbalpin.sensor.aim import aim

BODY = gp.State.from_rpy(position=[3.0, -2.0, 30.0], rpy=[0.1, 0.05, 0.7],
                         linear_velocity=[2.0, 1.0, 0.0])


def _unit(rng):
    """A direction the gimbal reaches: within 115 deg of the heading (0.7 rad), below the
    horizon but never straight down (along a level gimbal's yaw axis)."""
    azimuth, depression = 0.7 + rng.uniform(-2.0, 2.0), rng.uniform(0.2, 1.3)
    return np.array([math.cos(depression) * math.cos(azimuth),
                     math.cos(depression) * math.sin(azimuth), -math.sin(depression)])


def _far_targets(rng, n=30):
    """(body, target) pairs whose distance is beyond the bound, up to the float range's end."""
    out = []
    for _ in range(n):
        body = BODY.replace(p_b_w=rng.choice([1.0, 1e6, 1e11]) * rng.normal(size=3))
        exponent = rng.uniform(math.log10(MAX_TARGET_DISTANCE) + 0.01, 308.2)
        t = body.p_b_w + 10.0 ** exponent * _unit(rng)
        if not np.all(np.isfinite(t)):
            continue
        out.append((body, t))
    out.append((BODY, np.array([1e300, 0.0, 0.0])))  # the example
    out.append((BODY, np.array([-1.7e308, 1.7e308, 0.0])))
    return out


def test_a_target_beyond_the_bound_is_refused_naming_it(rig):
    rng = np.random.default_rng(2201)
    cases = _far_targets(rng)
    assert len(cases) > 20
    for body, t in cases:
        assert math.dist(t.tolist(), body.p_b_w.tolist()) > MAX_TARGET_DISTANCE  # the truth
        with pytest.raises(gp.InvalidInputError, match=r"^target\.position: expected a target "
                                                       r"within 1e\+12 m of the body"):
            aim(rig, body, t)


def _on_axis(rig, a, t, v):
    """The aimed state through camera_motion: the target on the axis and still in the image."""
    m = gp.camera_motion(rig, a.state)
    P = gp.point_position(m, t, frame="optical")
    Pd = gp.point_velocity(m, t, v, frame="optical")
    assert P[2] > 0
    assert math.hypot(P[0], P[1]) <= 1e-9 * np.linalg.norm(P)
    assert math.hypot(Pd[0], Pd[1]) <= 1e-9 * max(1.0, np.linalg.norm(Pd))


def test_a_target_within_the_bound_is_aimed_at(rig):
    rng = np.random.default_rng(2202)
    for _ in range(12):
        d = MAX_TARGET_DISTANCE * rng.uniform(1e-9, 0.999) ** 3
        t = BODY.p_b_w + d * _unit(rng)
        a = aim(rig, BODY, t)
        _on_axis(rig, a, t, np.zeros(3))


def test_velocities_at_the_float_range_end_are_finite_or_named(rig):
    rng = np.random.default_rng(2203)
    named = finite = 0
    for _ in range(24):
        t = BODY.p_b_w + rng.uniform(5.0, 500.0) * _unit(rng)
        v = 10.0 ** rng.uniform(290, 308.2) * rng.choice([-1.0, 1.0], size=3)
        v[~np.isfinite(v)] = 1e308
        try:
            a = aim(rig, BODY, t, v)
        except gp.InvalidInputError as e:
            assert str(e).startswith("target.velocity: expected values small enough"), e
            named += 1
            continue
        assert all(map(math.isfinite, a.gimbal_dict().values()))
        finite += 1
    assert named > 0 and finite > 0, (named, finite)  # both kinds generated


def _state_file(path, point):
    path.write_text(json.dumps({"body": {"position": [0.0, 0.0, 30.0], "rpy": [0.1, 0.05, 0.7]},
                                "gimbal": {"yaw": 0.35, "pitch": 0.9}, "point": point}))


def test_aim_names_a_previous_aim_it_cannot_use(rig, generic_state):
    bad_previous = ["x", 3, 2.5, [1.0], [1.0, 2.0, 3.0], {"yaw": 1.0}, [math.nan, 0.0],
                    [0.0, math.inf], object(), b"ab", [[1.0, 2.0]], True, np.zeros((2, 2))]
    for bad in bad_previous:
        with pytest.raises(gp.InvalidInputError, match=r"^previous: expected an AimResult"):
            aim(rig, generic_state, [30.0, 4.0, 0.0], previous=bad)
    a = aim(rig, generic_state, [30.0, 4.0, 0.0])
    for good in (a, (a.joint_yaw, a.joint_pitch), np.array([a.joint_yaw, a.joint_pitch])):
        assert aim(rig, generic_state, [30.0, 4.0, 0.0], previous=good).axis_error <= 1e-9


@pytest.mark.slow
def test_the_command_names_the_state_files_point(tmp_path):
    cases = [({"position": [1e300, 0.0, 0.0]}, "point.position: expected a target within"),
             ({"position": [0.0, -3e13, 0.0]}, "point.position: expected a target within"),
             ({"position": [-1.7e308, 1.7e308, 0.0]}, "point.position"),
             ({"position": [40.0, 0.0, 0.0], "velocity": [1e308, 0.0, 0.0]},
              "point.velocity: expected values small enough")]
    for k, (point, needle) in enumerate(cases):
        path = tmp_path / f"s{k}.json"
        _state_file(path, point)
        for extra in ([], ["--json"]):
            before = snapshot(tmp_path)
            r = run(["aim", str(path), *extra], cwd=tmp_path)
            assert one_line_refusal(r, needle) is None, (point, r.stderr)
            assert snapshot(tmp_path) == before
