"""The output guard covers every writer: ``aim`` and ``locate`` (text and JSON) never print an
infinity or a NaN, and never end in an internal error, whatever finite state they are given.

Generated (seeded) state files with fields at magnitudes up to the float range's end; each run
in a child under a memory cap must be either exit 0 with strict JSON (no NaN, no Infinity) or
the contract (exit 2, one line naming a field of the state file or an option; aim's own
refusals of a singular geometry are one line too)."""

from __future__ import annotations

import json

import numpy as np

from capped import one_line_refusal, run

BASE = {"body": {"position": [0.0, 0.0, 30.0], "rpy": [0.1, 0.05, 0.7],
                 "linear_velocity": [6.0, 5.0, 0.5], "angular_velocity": [0.05, -0.02, 0.15]},
        "gimbal": {"yaw": 0.35, "pitch": 0.9, "yaw_rate": 0.3, "pitch_rate": -0.1},
        "point": {"position": [20.0, 28.0, 0.0], "velocity": [0.0, 0.0, 0.0]}}
VECTORS = ("body.position", "body.linear_velocity", "body.angular_velocity", "point.position",
           "point.velocity")
FIELDS = ("body.", "point.", "gimbal.", "--pixel", "pixel_rate")


def _strict(text):
    def refuse(token):
        raise AssertionError(f"non-finite JSON token {token}")
    return json.loads(text, parse_constant=refuse)


def test_aim_and_locate_write_finite_numbers_or_refuse(tmp_path):
    rng = np.random.default_rng(31)
    failures = []
    for case in range(16):
        d = json.loads(json.dumps(BASE))
        for field in rng.choice(VECTORS, size=int(rng.integers(1, 3)), replace=False):
            section, key = str(field).split(".")
            i = int(rng.integers(0, 3))
            d[section][key][i] = float(rng.choice([-1, 1]) * 10.0 ** rng.integers(10, 308))
        (tmp_path / f"s{case}.json").write_text(json.dumps(d))
        argv = (["aim", f"s{case}.json", "--json"] if case % 2 else
                ["locate", f"s{case}.json", "--pixel", "900", "800", "--pixel-rate", "3", "-2",
                 "--json"])
        r = run(argv, cwd=tmp_path, timeout=60)
        if r.returncode == 0:
            _strict(r.stdout)
            continue
        why = one_line_refusal(r)
        # an overflow that reaches the guard, or a target too far to aim at, names the field
        # (a far target was once a "singular" aim naming nothing: issue 22)
        named = any(f in r.stderr for f in FIELDS)
        if why is None and not named:
            why = f"names no field: {r.stderr!r}"
        if why:
            failures.append(f"{argv} {d}: {why}")
    assert not failures, "\n".join(failures)
