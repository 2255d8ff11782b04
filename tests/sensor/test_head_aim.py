"""The aim on 3-axis heads: the target on the optical axis with the image level, the image and
the horizon still under the aimed rates, the nadir, pitching over, limits and gimbal lock.

The truth is independent of the aim's solve: Pinocchio's placement of O at the aimed state's
(q, v), packed by the core from the fields pasted into a new state, and central differences of
the target's image coordinates along the state advanced under its own rates.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest

import gimbalpin as gp
from gimbalpin.errors import GimbalRateWarning, InvalidInputError, JointLimitError, SingularityError
from gimbalpin.sensor.aim import aim
from head3_rigs import HEAD_RIGS, advanced, bundled, head_rig, random_state

#: Rigs whose heads reach every attitude (orthogonal axes), with offsets, a tilted mount,
#: reversed axes and a camera frame turned on the inner link.
RIGS = {
    "bundled": HEAD_RIGS["bundled"],
    "yaw-roll-pitch": HEAD_RIGS["yaw-roll-pitch"],
    "yaw-pitch-roll": HEAD_RIGS["yaw-pitch-roll"],
    "tilted": lambda mode: head_rig(
        mode, enforce_limits=False, camera="cam",
        origins=("0.1 0.03 -0.05 0.1 -0.2 0.3", "0 0.01 -0.03 0 0 0", "0.01 -0.02 0 0 0 0"),
        axes=("0 0 -1", "-1 0 0", "0 1 0"), camera_rpy="0.1 -0.05 0.2"),
}
AXIS_TOL = 1e-9   # the must-hold: the target on the axis, the image level
STILL_TOL = 1e-6  # central differences (h = 1e-5 s) of a still image [1/s]


def _optical(rig, state):
    """O's placement at the state (the core's q, Pinocchio), independent of the aim."""
    q, _ = rig.engine.solver.qv(state)
    data = rig.model.createData()
    pin.framesForwardKinematics(rig.model, data, q)
    return data.oMf[rig.frame_ids["optical_frame"]]


def _in_image(rig, state, t):
    M = _optical(rig, state)
    P = M.rotation.T @ (t - M.translation)
    return P, M.rotation


def _cases(name, mode, n=12, seed=0):
    rng = np.random.default_rng(abs(hash((name, mode, seed))) % 2**32)
    rig = RIGS[name](mode)
    out = []
    while len(out) < n:
        st = random_state(rng, tilt=0.3)
        t = st.p_b_w + np.r_[rng.uniform(-20, 20, 2), rng.uniform(-30, -3)]
        out.append((rig, st, t, rng.normal(size=3)))
    return out


@pytest.mark.parametrize("mode", ["follow", "lock"])
@pytest.mark.parametrize("name", list(RIGS))
def test_aim_puts_the_target_on_the_axis_with_the_image_level(name, mode):
    for rig, st, t, vt in _cases(name, mode):
        a = aim(rig, st, t, vt, warn=False)
        fresh = gp.State.from_dict(st.replace(**{k: getattr(a.state, k) for k in (
            "gimbal_yaw", "gimbal_pitch", "gimbal_roll", "gimbal_yaw_rate", "gimbal_pitch_rate",
            "gimbal_roll_rate")}).to_dict())
        P, R_wo = _in_image(rig, fresh, t)
        assert P[2] > 0
        assert math.hypot(P[0], P[1]) / max(1.0, np.linalg.norm(P)) <= AXIS_TOL
        assert abs(R_wo[2, 0]) <= AXIS_TOL  # the image's x axis horizontal
        assert R_wo[2, 1] < 0  # upright: the image's y axis (down) points down
        # O is C's standard optical frame on these rigs: the level image is roll 0
        assert abs(a.state.gimbal_roll) <= 1e-12
        assert a.reachable and not a.yaw_free and a.axis_error <= AXIS_TOL


@pytest.mark.parametrize("mode", ["follow", "lock"])
@pytest.mark.parametrize("name", list(RIGS))
def test_the_aimed_rates_keep_the_image_and_the_horizon_still(name, mode):
    h = 1e-5
    for rig, st, t, vt in _cases(name, mode, n=6, seed=1):
        a = aim(rig, st, t, vt, warn=False)
        img = []
        for s in (-h, h):
            P, R_wo = _in_image(rig, advanced(a.state, s), t + s * vt)
            img.append(np.r_[P[0] / P[2], P[1] / P[2], R_wo[2, 0]])
        rate = (img[1] - img[0]) / (2 * h)
        assert np.abs(rate).max() <= STILL_TOL, rate


def test_the_nadir_holds_the_heading_and_does_not_fail():
    rig = bundled()
    st = gp.State.from_rpy([0, 0, 30.0], [0, 0, 0.4], [3.0, 0, 0], gimbal_yaw=0.3)

    def below(yaw):  # the target straight below O as it looks down at this yaw
        M = _optical(rig, st.replace(gimbal_yaw=yaw, gimbal_pitch=math.pi / 2))
        return M.translation - [0.0, 0.0, 30.0]

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GimbalRateWarning)
        a = aim(rig, st, below(0.3))
        b = aim(rig, st, below(0.0), current_yaw=False)
    for res, yaw in ((a, 0.3), (b, 0.0)):
        assert res.yaw_free and res.reachable
        assert res.axis_error <= AXIS_TOL
        assert res.state.gimbal_yaw == pytest.approx(yaw, abs=1e-9)
        assert res.state.gimbal_pitch == pytest.approx(math.pi / 2, abs=1e-9)
    # along a track the previous command's heading comes first
    c = aim(rig, st.replace(gimbal_yaw=-1.0), below(0.3), previous=a, warn=False)
    assert c.yaw_free and c.state.gimbal_yaw == pytest.approx(0.3, abs=1e-9)


def test_passing_over_the_target_pitches_past_90_deg_along_a_track():
    t = np.array([0.0, 0.0, 0.0])
    before = gp.State.from_rpy([-1.0, 0, 30.0], [0, 0, 0], [8.0, 0, 0])
    after = before.replace(p_b_w=np.array([1.0, 0, 30.0]))
    wide = bundled(enforce_limits=False)
    a = aim(wide, before, t, warn=False)
    assert a.state.gimbal_pitch < math.pi / 2 and a.alternative is not None
    single = aim(wide, after, t, warn=False)  # alone: the upright image, the yaw turned
    along = aim(wide, after, t, previous=a, warn=False)
    assert single.state.gimbal_pitch < math.pi / 2
    assert abs(abs(single.joint_yaw - a.joint_yaw) - math.pi) < 0.05
    assert along.state.gimbal_pitch > math.pi / 2  # pitched over: the yaw kept
    assert abs(along.joint_yaw - a.joint_yaw) < 0.1  # (the offsets turn it a little)
    assert along.axis_error <= AXIS_TOL
    P, R_wo = _in_image(wide, along.state, t)
    assert abs(R_wo[2, 0]) <= AXIS_TOL and R_wo[2, 1] > 0  # level, upside down
    # within the bundled head's limits (yaw +-135 deg, pitch to 120 deg) only the pitch over
    limited = aim(bundled(), after, t, warn=False)
    assert limited.state.gimbal_pitch > math.pi / 2 and limited.alternative is None


def test_a_target_beyond_the_limits_names_the_joint_or_is_clamped():
    rig = bundled()
    st = gp.State.from_rpy([0, 0, 10.0], [0, 0, 0], gimbal_yaw=0.0)
    behind = np.array([-20.0, 0.0, 20.0])  # behind and above: yaw 180 deg or pitch -135 deg
    with pytest.raises(JointLimitError, match="out of the head's reach") as e:
        aim(rig, st, behind)
    assert "\n" not in str(e.value) and e.value.joint in ("gimbal_yaw", "gimbal_pitch")
    c = aim(rig, st, behind, clamp=True)
    assert not c.reachable and c.joint_yaw_rate == 0.0
    lo, hi = rig.engine.solver.limits["gimbal_yaw"]
    assert lo - 1e-12 <= c.joint_yaw <= hi + 1e-12


def test_rates_beyond_the_limits_are_a_warning_and_a_field():
    rig = bundled()
    st = gp.State.from_rpy([0, 0, 30.0], [0, 0, 0], [8.0, 0, 0])
    t = np.array([0.12 + 1e-3, 0.3, 0.0])  # just beside the nadir, flying past it
    with pytest.warns(GimbalRateWarning, match="yaw .* roll .* pitch"):
        a = aim(rig, st, t)
    assert not a.rates_within_limits and len(a.rate_limits) == 3
    assert max(abs(r) for r in a.joint_rates.values()) > min(a.rate_limits)


def test_previous_joints_and_gimbal_lock_are_clear_errors():
    rig = bundled()
    st = gp.State.from_rpy([0, 0, 10.0], [0, 0, 0])
    t = np.array([10.0, 5.0, 0.0])
    a = aim(rig, st, t, warn=False)
    b = aim(rig, st, t, previous=tuple(a.joints.values()), warn=False)
    assert b.joint_yaw == pytest.approx(a.joint_yaw, abs=1e-12)
    with pytest.raises(InvalidInputError, match="yaw, roll, pitch"):
        aim(rig, st, t, previous=(0.1, 0.2))
    ypr = RIGS["yaw-pitch-roll"]("follow")  # its pitch joint at 90 deg at the nadir: lock
    with pytest.raises(SingularityError, match="gimbal lock") as e:
        aim(ypr, st, np.array([0.12, -0.02, 0.0]) + [0.0, 0.0, 0.0], warn=False)
    assert "gimbal_pitch" in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("mode", ["follow", "lock"])
@pytest.mark.parametrize("name", ["bundled", "yaw-roll-pitch", "tilted"])
def test_the_yaw_joint_held_the_roll_and_pitch_joints_aim_and_keep_the_image_still(name, mode):
    h = 1e-5
    for rig, st, t, vt in _cases(name, mode, n=6, seed=2):
        free = aim(rig, st, t, warn=False)
        held = free.joint_yaw + 0.1
        a = aim(rig, st, t, vt, hold_yaw=held, hold_yaw_rate=0.05, warn=False)
        assert a.yaw_free and a.joint_yaw == pytest.approx(held, abs=1e-12)
        assert a.joint_yaw_rate == 0.05
        P, _ = _in_image(rig, a.state, t)
        assert P[2] > 0 and math.hypot(P[0], P[1]) / np.linalg.norm(P) <= AXIS_TOL
        img = []
        for s in (-h, h):  # the state's field rates (the core maps them onto the joints)
            P, _ = _in_image(rig, advanced(a.state, s), t + s * vt)
            img.append(np.r_[P[0] / P[2], P[1] / P[2]])
        assert np.abs((img[1] - img[0]) / (2 * h)).max() <= STILL_TOL


def test_a_held_yaw_on_a_head_whose_inner_joint_rolls_the_axis_is_refused():
    rig = RIGS["yaw-pitch-roll"]("follow")  # its roll turns the camera about the optical axis
    st = gp.State.from_rpy([0, 0, 10.0], [0, 0, 0])
    with pytest.raises(InvalidInputError, match="hold_yaw"):
        aim(rig, st, np.array([3.0, 4.0, 0.0]), hold_yaw=0.0)


@pytest.mark.parametrize("mode", ["follow", "lock"])
def test_on_a_head_with_skewed_axes_every_aim_is_exact_or_refused_as_unreachable(mode):
    """The rotated head (non-orthogonal axes, a held joint) holds part of SO(3) only: each aim
    is the level-horizon aim within 1e-9, or a SingularityError saying these axes cannot hold
    that attitude; never a wrong answer."""
    rig = HEAD_RIGS["rotated"](mode)
    rng = np.random.default_rng(7)
    done = 0
    for _ in range(80):
        st = random_state(rng, tilt=0.3)
        t = st.p_b_w + np.r_[rng.uniform(-20, 20, 2), rng.uniform(-30, -3)]
        try:
            a = aim(rig, st, t, rng.normal(size=3), warn=False)
        except SingularityError as e:
            assert e.kind == "head" and "cannot hold" in str(e)
            continue
        P, R_wo = _in_image(rig, a.state, t)
        assert P[2] > 0 and math.hypot(P[0], P[1]) / np.linalg.norm(P) <= AXIS_TOL
        assert abs(R_wo[2, 0]) <= AXIS_TOL
        done += 1
    assert done >= 2


def test_a_target_a_million_kilometres_away_is_aimed_and_verified():
    """The rates cancel the body's turn; the range multiplies that rounding (1e-8 m/s at 1e9 m):
    the check scales by it, so a far target is no AimError, and it is still on the axis."""
    rig = bundled()
    st = gp.State.from_rpy([0, 0, 30.0], [0.17, 0.09, 0.7], [6.1, 5.1, 0.5], [0.05, -0.02, 0.15])
    for d in (1e3, 1e9):
        t = np.array([d, 0.0, 0.0])
        a = aim(rig, st, t, warn=False)
        P, R_wo = _in_image(rig, a.state, t)
        assert math.hypot(P[0], P[1]) / np.linalg.norm(P) <= AXIS_TOL and abs(R_wo[2, 0]) < 1e-9
