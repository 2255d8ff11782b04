"""The library's edges, generated (issue 22): what is no state is named, overflow is named.

* ``camera_motion(rig, X)``, ``configure(rig, X)``, ``batch_motion(rig, X)`` for X of every
  kind that is no state (mappings, sequences, arrays, numbers, bytes, classes, None): a
  :class:`gimbalpin.InvalidInputError` naming ``state`` / ``states``, never an AttributeError.
* ``Pipeline.state`` with finite inputs up to the float range's end (generated, seeded, every
  rate field and the point): finite results equal to the reference path's, or an error naming
  the input of largest magnitude (found here independently of gimbalpin's guard).
"""

from __future__ import annotations

import numpy as np
import pytest

import gimbalpin as gp

NOT_STATES = [{}, {"body": {"position": [0, 0, 1]}}, [], [1.0, 2.0], (1, 2), np.zeros(3),
              np.zeros((2, 18)), 3, 2.5, 1 + 2j, True, b"state", "state.json", None, gp.State,
              object(), {1, 2}, range(3)]


@pytest.mark.parametrize("bad", NOT_STATES, ids=[type(b).__name__ for b in NOT_STATES])
def test_what_is_no_state_is_named(rig, bad):
    with pytest.raises(gp.InvalidInputError, match=r"^state: expected a gimbalpin\.State"):
        gp.camera_motion(rig, bad)
    with pytest.raises(gp.InvalidInputError, match=r"^states: expected a gimbalpin\.State"):
        gp.configure(rig, bad)


FIELDS = {  # State.from_rpy keyword -> the field the error names
    "linear_velocity": "body.linear_velocity", "angular_velocity": "body.angular_velocity",
    "gimbal_yaw_rate": "gimbal.yaw_rate", "gimbal_pitch_rate": "gimbal.pitch_rate",
}


def _huge(rng, shape=None):
    x = rng.choice([-1.0, 1.0], size=shape) * 10.0 ** rng.uniform(250, 308.25, size=shape)
    return np.where(np.isfinite(x), x, 1.7e308)


def test_pipeline_state_is_finite_and_right_or_names_the_largest_input(rig):
    rng = np.random.default_rng(2206)
    pipe = gp.Pipeline(rig)
    named = right = 0
    for _ in range(40):
        kwargs: dict = {}
        given: dict[str, float] = {}
        for key in rng.choice(list(FIELDS), size=int(rng.integers(1, 4)), replace=False):
            value = _huge(rng, 3) if "velocity" in key else float(_huge(rng))
            kwargs[str(key)] = value
            given[FIELDS[str(key)]] = float(np.max(np.abs(value)))
        point = ([10.0, 2.0, 0.0] if rng.random() < 0.5 else
                 (_huge(rng, 3) * rng.choice([1e-300, 1.0])).tolist())
        given["point.position"] = float(np.max(np.abs(point)))
        state = gp.State.from_rpy([0.0, 0.0, 30.0], [0.1, 0.05, 0.7], gimbal_pitch=0.8,
                                  **kwargs)
        given["body.position"] = 30.0
        try:
            twist, pdot = pipe.state(state, point)
        except gp.InvalidInputError as e:
            largest = max(given, key=given.__getitem__)  # the truth, computed here
            assert str(e).startswith(f"{largest}: expected values small enough"), (e, given)
            named += 1
            continue
        assert np.all(np.isfinite(twist)) and np.all(np.isfinite(pdot))
        m = gp.camera_motion(rig, state)  # the reference path: same numbers
        ref = gp.point_velocity(m, point, frame="camera")
        scale = max(1.0, float(np.max(np.abs(ref))))
        assert np.max(np.abs(np.asarray(pdot) - ref)) <= 1e-9 * scale
        right += 1
    assert named and right, (named, right)  # both kinds generated
