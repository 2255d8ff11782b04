"""Tracking with a 3-axis head: a straight flyover at 30 m and 8 m/s, over and beside the target.

Truth independent of the track: Pinocchio's placement of O at each commanded state (the
core's q of the commands' joint-angle states, frames-forward kinematics), the MAVLink
command's rates against the rig's limits, and the batch path's pixel (the simulations).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from gimbalpin.flight.mavlink_command import gimbal_command
from gimbalpin.flight.replay import FlightSeries
from gimbalpin.flight.track import track_flight, write_track_csv
from gimbalpin.sensor.rate_limits import GimbalRateWarning, gimbal_rate_limits
from head3_rigs import bundled

H, SPEED = 30.0, 8.0


def flyover(east: float = 0.0, heading: float = math.pi / 2, t_end: float = 8.0) -> FlightSeries:
    """North at 8 m/s and 30 m, ``east`` [m] beside the target (0, 0, 0), over it at t = 4 s."""
    t = np.arange(0.0, t_end, 0.02)
    n = len(t)
    p = np.column_stack([np.full(n, east), SPEED * (t - 4.0), np.full(n, H)])
    R = gp.State.from_rpy([0, 0, 0], [0, 0, heading]).R_wb
    return FlightSeries(t, gp.StateBatch(p, R, [0.0, SPEED, 0.0]))


def _track(rig, series, **kw):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = track_flight(rig, series, [0.0, 0.0, 0.0], **kw)
    return r, [w for w in caught if issubclass(w.category, GimbalRateWarning)]


def _optical(rig, state):
    q, _ = rig.engine.solver.qv(state, "ignore")
    data = rig.model.createData()
    pin.framesForwardKinematics(rig.model, data, q)
    return data.oMf[rig.frame_ids["optical_frame"]]


@pytest.mark.parametrize("east", [0.0, 3.0])
@pytest.mark.parametrize("mode", ["follow", "lock"])
def test_the_flyover_on_the_bundled_head_aims_every_command(east, mode):
    rig = bundled(mode)
    r, caught = _track(rig, flyover(east))
    c = r.commands
    assert not c.singular.any()
    assert c.head_joints.shape == (3, len(c)) and c.states.gimbal_joints.all()
    level = 0
    for k, st in enumerate(c.states):
        if c.out_of_reach[k]:
            continue
        M = _optical(rig, st)
        P = M.rotation.T @ (r.target_w[c.index[k]] - M.translation)
        assert P[2] > 0 and math.hypot(P[0], P[1]) / np.linalg.norm(P) < 1e-9
        if c.plan[k] == "":  # the exact aims keep the horizon level; the plan holds the yaw
            assert abs(M.rotation[2, 0]) < 1e-9
            level += 1
    assert level >= 0.4 * len(c)  # (the rest planned, or past the pitch stop behind)
    # the nadir does not fail, no rate beyond the limits unannounced
    limits = np.array(gimbal_rate_limits(rig))
    fast = np.max(np.abs(c.head_joint_rates) / limits[[0, 1, 2]][:, None], axis=0) > 1 + 1e-9
    assert np.array_equal(fast, ~c.rates_within_limits)
    assert bool(caught) == bool(fast.any())
    fast_euler = 0
    for m, ok in zip(c.motions, c.rates_within_limits, strict=True):
        cmd = gimbal_command(m, "vehicle", at_singularity="nan", rig=rig, warn=False)
        euler = gimbal_command(m, "vehicle", at_singularity="nan").angular_velocity  # unchecked
        beyond = bool(np.any(np.abs(euler) > max(limits) * (1 + 1e-9)))
        assert cmd.rates_within_limits == (ok and not beyond)
        assert cmd.rates_within_limits or np.isnan(cmd.angular_velocity).all()
        fast_euler += ok and beyond
    with warnings.catch_warnings(record=True) as said:  # the MAVLink commands announce theirs
        warnings.simplefilter("always")
        r.mavlink_commands("vehicle")
    assert bool(fast_euler) == any("Euler rates exceed" in str(w.message) for w in said)


def test_the_plan_through_the_nadir_holds_the_yaw_joint_and_keeps_rates_within_limits():
    rig = bundled()
    r, caught = _track(rig, flyover(3.0))
    c = r.commands
    planned = c.plan == "pitch_over"
    assert planned.any() and c.yaw_free[planned].all()
    held = c.head_joints[0, planned]
    assert np.ptp(held) < 1e-12  # one held yaw joint through the segment
    assert c.rates_within_limits.all() and not caught
    s = r.summary()
    assert s["nadir"]["plans"] == ["pitch_over"]
    # the limited gimbal (the rig's [gimbal.dynamics]) is what the report gives
    assert s["gimbal"] == "limited" and s["pixel_error"] != s["pixel_error_ideal"]
    assert set(s["saturation"]["feedforward"]) == {"gimbal_yaw", "gimbal_roll", "gimbal_pitch"}
    assert s["pixel_error"]["feedforward"]["p95"] < 40.0  # without the plan: 387 px


def _pitch_to_90():
    """The bundled head with its pitch stopping at 90 deg down (a SIYI-like head) and its yaw
    turning +-183 deg."""
    from head3_rigs import HEAD3_CONFIG

    text = (HEAD3_CONFIG.parent / "uav_head3.urdf").read_text()
    for old, new in (('lower="-0.7853981633974483" upper="2.0943951023931953"',
                      'lower="-0.7853981633974483" upper="1.5707963267948966"'),
                     ('lower="-2.356194490192345" upper="2.356194490192345"',
                      'lower="-3.2" upper="3.2"')):
        assert old in text
        text = text.replace(old, new)
    return gp.Rig.from_urdf_string(text, settings=bundled().settings, source="pitch to 90")


@pytest.mark.parametrize("east", [0.0, 3.0])
def test_without_a_pitch_range_past_90_deg_the_yaw_turns_at_its_limit_ahead(east):
    rig = _pitch_to_90()
    r, caught = _track(rig, flyover(east))
    c = r.commands
    planned = c.plan == "yaw_ahead"
    assert planned.any() and not (c.plan == "pitch_over").any() and c.yaw_free[planned].all()
    assert c.rates_within_limits.all() and not caught
    limit = gimbal_rate_limits(rig)[0]
    ramp = planned & (np.abs(c.head_joint_rates[0]) > 0)
    assert ramp.any() and np.allclose(np.abs(c.head_joint_rates[0, ramp]), limit, rtol=1e-12)
    for k in np.flatnonzero(planned):  # the planned commands still aim exactly
        M = _optical(rig, c.states[int(k)])
        P = M.rotation.T @ (r.target_w[c.index[k]] - M.translation)
        assert P[2] > 0 and math.hypot(P[0], P[1]) / np.linalg.norm(P) < 1e-9
    assert r.summary()["nadir"]["plans"] == ["yaw_ahead"]


def test_the_track_csv_of_a_head_carries_its_roll(tmp_path):
    r, _ = _track(bundled(), flyover(3.0, t_end=6.0))
    path = write_track_csv(tmp_path / "t.csv", r)
    header = path.read_text().splitlines()[0].split(",")
    for col in ("command_gimbal_roll", "command_gimbal_roll_rate", "feedforward_gimbal_roll",
                "feedforward_limited_gimbal_roll_rate_limited_s"):
        assert col in header, col
