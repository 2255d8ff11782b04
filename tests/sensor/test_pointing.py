"""The aim's exact pointing solve against the previous one, and the arrays against the floats.

The reference below is the aim as first written (kept here as the truth the fast solve must
reproduce): Newton from Paden-Kahan seeds on Pinocchio's LOCAL frame Jacobian of O (one
``computeJointJacobians`` per iteration), the candidates' choice, and the feed-forward rates
from the same Jacobian times the core's v. The fast solve (screws, closed form, analytic rates)
must give the same joint angles (1e-11 rad), the same state-file rates (1e-9, scaled) and the
same errors, on random states of every rig shape and mode, and on the bundled rig along the
benchmark's orbit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import gimbalpin as gp
from gimbalpin.bench.track_cases import TARGET, orbit_flight
from gimbalpin.configuration import LIMIT_TOL
from gimbalpin.configuration.subproblems import angle_about, two_cones
from gimbalpin.model.settings import RigSettings
from gimbalpin.motion.soa import cross, solve2
from gimbalpin.numerics import ARRAY, SCALAR
from gimbalpin.sensor.aim import AIM_SINGULARITY_TOL, aim
from gimbalpin.sensor.aim_choice import merged
from gimbalpin.sensor.aim_solve import at_zero, base_of
from gimbalpin.sensor.pointing import closed_form, roots, screws_of
from rigs import edited_default, general_rigs

TWO_PI = 2 * math.pi
MODES = ("follow", "lock", "none")


def skewed_rig(mode: str = "follow", enforce: bool = True) -> gp.Rig:
    """The default rig with the pitch axis off the yaw axis and the camera tilted and offset:
    the pointing equations do not decouple (Newton after the closed-form seed)."""
    text = edited_default('<child link="camera_link"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>',
                          '<child link="camera_link"/>\n'
                          '    <origin xyz="0.02 0.015 -0.03" rpy="0 0 0"/>')
    text = text.replace('<origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>',
                        '<origin xyz="0.03 -0.01 0.02" rpy="-1.4 0.15 -1.5"/>')
    return gp.Rig.from_urdf_string(text, settings=RigSettings(
        stabilizer_mode=mode, lock_yaw=0.7, enforce_limits=enforce), source=f"skewed {mode}")


# ------------------------------------------------------------------ the reference (the first aim)
def _jacobian(rig, base, theta):
    chain = rig.engine.gimbal
    R, p, J = chain.frame_jacobian(base.p_b_w, base.R_wb, base.stabilizer, theta)
    return R, p, J


def _ref_roots(rig, base, t, previous):
    chain = rig.engine.gimbal
    ref = np.array(chain.mid if previous is None else previous, dtype=float)
    R, p, J = _jacobian(rig, base, ref)
    Jg = J[:, chain.iv]
    line = t - chain.outer_origin()
    dist = float(np.linalg.norm(t - p))
    if dist < 1e-9 or np.linalg.norm(line) < 1e-9:
        raise gp.InvalidInputError("target.position", "away", "")
    w_yaw, w_pitch = R @ Jg[3:, 0], R @ Jg[3:, 1]
    w1, w2 = (w_yaw, w_pitch) if chain.yaw_outer else (w_pitch, w_yaw)
    if float(np.linalg.norm(cross(w1, line / np.linalg.norm(line)))) < AIM_SINGULARITY_TOL:
        raise gp.SingularityError("the aim", 0.0, AIM_SINGULARITY_TOL, "", kind="aim")
    a, b = tuple(w1.tolist()), tuple(w2.tolist())
    zq, u = tuple(R[:, 2].tolist()), tuple(((t - p) / dist).tolist())
    c0, n, g2 = two_cones(a, b, float(w1 @ np.array(u)), float(w2 @ R[:, 2]))
    starts = [ref] if previous is not None else []
    for gamma in {math.sqrt(max(g2, 0.0)), -math.sqrt(max(g2, 0.0))}:
        c = tuple(c0[i] + gamma * n[i] for i in range(3))
        d = (angle_about(a, c, u, SCALAR)[0], angle_about(b, zq, c, SCALAR)[0])
        starts.append(ref + np.array(d if chain.yaw_outer else d[::-1]))
    sols = []
    for start in starts:
        theta, last = np.array(start, dtype=float), math.inf
        for _ in range(40):
            R, p, J = _jacobian(rig, base, theta)
            Jg = J[:, chain.iv]
            P = R.T @ (t - p)
            A = -(Jg[:3] + cross(Jg[3:], P))[:2]
            step = -np.array(solve2(A, P[:2]))
            size = float(np.max(np.abs(step)))
            if size > 0.5:
                step *= 0.5 / size
            theta += step
            if size <= 1e-14 or (size < 1e-10 and size > 0.5 * last):
                break
            last = size
        else:
            continue
        if P[2] > 0 and not any(np.all(np.abs(np.remainder(theta - s + math.pi, TWO_PI)
                                                  - math.pi) < 1e-9) for s in sols):
            sols.append(theta)
    return sols


def _shifts(x, lo, hi, near):
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return [x - TWO_PI * round((x - near) / TWO_PI)]
    first = math.ceil((lo - LIMIT_TOL - x) / TWO_PI)
    last = math.floor((hi + LIMIT_TOL - x) / TWO_PI)
    if first <= last:
        return [x + TWO_PI * k for k in range(first, last + 1)]
    below, above = x + TWO_PI * last, x + TWO_PI * first
    return [below if lo - below < above - hi else above]


def reference_aim(rig, state, t, v, previous=None, clamp=False):
    """(joint yaw, joint pitch, state yaw rate, state pitch rate, reachable) of the first aim."""
    chain, solver = rig.engine.gimbal, rig.engine.solver
    base = base_of(rig, state)
    sols = _ref_roots(rig, base, t, previous)
    if not sols:
        raise gp.InvalidInputError("target.position", "reachable", "")
    near = (0.0, 0.0) if previous is None else previous

    def excess(c):
        return sum(max(0.0, lo - x, x - hi) for x, (lo, hi) in zip(c, chain.limits, strict=True))

    def pref(c):
        if previous is not None:
            return (math.hypot(c[0] - previous[0], c[1] - previous[1]),)
        return (abs(c[1]) > 0.5 * math.pi + 1e-12, abs(c[0]) + abs(c[1]))

    cands = []
    for k, s in enumerate(sols):
        y = float(s[0])
        yaws = ([y - TWO_PI * round(y / TWO_PI)] if chain.lock
                else _shifts(y, *chain.limits[0], near[0]))
        cands += [((a, b), k) for a in yaws for b in _shifts(float(s[1]), *chain.limits[1],
                                                              near[1])]
    inside = [x for x in cands if excess(x[0]) <= LIMIT_TOL]
    if inside:
        best, reachable = min(inside, key=lambda x: pref(x[0])), True
    else:
        best = min(cands, key=lambda x: (excess(x[0]), pref(x[0])))
        if not clamp:
            raise gp.JointLimitError("gimbal.pitch", "j", 0.0, 0.0, 0.0, "")
        reachable = False
    angles = best[0]
    if not reachable:
        return (*(min(max(x, lo), hi) for x, (lo, hi) in zip(angles, chain.limits,
                                                             strict=True)), 0.0, 0.0, False)
    R, p, J = _jacobian(rig, base, angles)
    P = R.T @ (t - p)
    yaw = solver.state_yaw(base.level, angles[0], base.lock_yaw, SCALAR)
    j0 = solver.gimbal(base.level, yaw, angles[1], 0.0, 0.0, base.lock_yaw, SCALAR,
                       limits="ignore")
    _, v0 = solver.pack(base.p_b_w, base.R_wb, state.v_b_w.tolist(), state.omega_b_b.tolist(),
                        j0.angles, j0.rates)
    twist = J @ np.array(v0)
    Pd0 = R.T @ v - twist[:3] - cross(twist[3:], P)
    Jg = J[:, chain.iv]
    A = -(Jg[:3] + cross(Jg[3:], P))[:2] * np.array(solver.rate_gain)
    cond = abs(A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) / float(P[2] * P[2])
    if cond < AIM_SINGULARITY_TOL:
        raise gp.SingularityError("the aim's rates", cond, AIM_SINGULARITY_TOL, "",
                                  kind="aim")
    rates = solve2(A, -Pd0[:2])
    return angles[0], angles[1], rates[0], rates[1], True


# ------------------------------------------------------------------ the comparison
def assert_as_reference(rig, state, t, v, previous=None, clamp=False, what=""):
    try:
        want = reference_aim(rig, state, t, v, previous, clamp)
    except gp.GimbalpinError as exc:
        with pytest.raises(type(exc)):
            aim(rig, state, t, v, previous=previous, clamp=clamp)
        return None
    a = aim(rig, state, t, v, previous=previous, clamp=clamp)
    assert a.reachable == want[4], what
    assert abs(a.joint_yaw - want[0]) <= 1e-11 and abs(a.joint_pitch - want[1]) <= 1e-11, (
        what, a.joint_yaw - want[0], a.joint_pitch - want[1])
    scale = max(1.0, abs(want[2]), abs(want[3]))
    assert abs(a.gimbal_yaw_rate - want[2]) <= 1e-9 * scale, what
    assert abs(a.gimbal_pitch_rate - want[3]) <= 1e-9 * scale, what
    if a.reachable:
        assert a.axis_error <= 1e-12 and a.cross_axis_velocity <= 1e-9
    return a


RIGS = {
    **{f"default-{m}": (lambda m=m: gp.Rig.default().with_settings(stabilizer_mode=m,
                                                                     lock_yaw=0.4))
       for m in MODES},
    **{f"skewed-{m}": (lambda m=m: skewed_rig(m)) for m in MODES},
    "skewed-free": lambda: skewed_rig("follow", enforce=False),
    "free": lambda: gp.Rig.default(enforce_limits=False),
    "mounted": lambda: general_rigs()["mounted"],
    "pitch-roll": lambda: general_rigs()["pitch-roll"],
}
_BUILT: dict[str, gp.Rig] = {}


def rig_named(name):
    if name not in _BUILT:
        _BUILT[name] = RIGS[name]()
    return _BUILT[name]


def test_the_test_rigs_take_both_roads():
    assert closed_form(screws_of(gp.Rig.default()))
    assert closed_form(screws_of(general_rigs()["mounted"]))
    assert not closed_form(screws_of(skewed_rig()))
    state = gp.State.from_rpy([0, 0, 20], [0.1, -0.05, 0.4])
    assert aim(skewed_rig(), state, [3.0, 2.0, 0.0]).iterations >= 2
    assert aim(gp.Rig.default(), state, [3.0, 2.0, 0.0]).iterations == 1


@settings(max_examples=300, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(name=st.sampled_from(sorted(RIGS)),
       rpy=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-math.pi, math.pi)),
       vel=st.tuples(*[st.floats(-8, 8)] * 3), omega=st.tuples(*[st.floats(-1.5, 1.5)] * 3),
       direction=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 0.6)),
       distance=st.floats(0.5, 300.0), target_vel=st.tuples(*[st.floats(-5, 5)] * 3),
       previous=st.one_of(st.none(), st.tuples(st.floats(-3, 3), st.floats(-1, 2.5))),
       clamp=st.booleans(), lock=st.one_of(st.none(), st.floats(-3, 3)))
def test_random_states_equal_the_first_aim(name, rpy, vel, omega, direction, distance,
                                           target_vel, previous, clamp, lock):
    rig = rig_named(name)
    d = np.array(direction)
    if np.linalg.norm(d) < 1e-3:
        return
    state = gp.State.from_rpy([3.0, -2.0, 25.0], rpy, vel, omega, lock_yaw=lock)
    t = state.p_b_w + distance * d / np.linalg.norm(d)  # from the body (S is 4 cm off)
    a = assert_as_reference(rig, state, t, np.array(target_vel), previous, clamp, name)
    event("error" if a is None else "reachable" if a.reachable else "clamped")


@pytest.mark.parametrize("mode", MODES)
def test_the_bundled_rig_along_the_orbit_equals_the_first_aim(mode):
    rig = gp.Rig.default().with_settings(stabilizer_mode=mode, lock_yaw=0.4)
    series = orbit_flight(400)
    prev = None
    for j in range(0, 400, 9):
        a = assert_as_reference(rig, series.states[j], np.asarray(TARGET), np.array(
            [0.4, -0.2, 0.0]), prev, True, f"{mode} sample {j}")
        prev = (a.joint_yaw, a.joint_pitch)


@pytest.mark.parametrize("name", ["default-lock", "skewed-none", "free", "skewed-free"])
def test_the_roots_over_arrays_equal_the_roots_of_each(name):
    """sensor.pointing on the array backend (the track) = on floats (the single aim)."""
    rig = rig_named(name)
    rng = np.random.default_rng(7)
    state = gp.State.from_rpy([1.0, 2.0, 30.0], [0.2, -0.3, 1.0], [2, 1, 0], [0.1, 0.2, -0.3])
    zero = at_zero(rig, base_of(rig, state), state)
    pts = rng.uniform(-50, 50, (200, 3)) + [0, 0, -40]
    branches = roots(zero.screws, tuple(pts.T), ARRAY)
    yaw_outer = zero.screws.yaw_outer
    for i, p in enumerate(pts):
        one = merged(roots(zero.screws, tuple(p.tolist()), SCALAR), yaw_outer)
        many = merged(branches, yaw_outer, i)
        assert len(one) == len(many), (i, one, many)
        for x, y in zip(one, many, strict=True):
            assert abs(x[0] - y[0]) < 1e-12 and abs(x[1] - y[1]) < 1e-12
            assert abs(x[3] - y[3]) < 1e-12 * max(1.0, abs(x[3]))


def test_a_wrong_solve_fails_the_aims_verification(monkeypatch):
    """The verification shares neither the screws nor the roots: a wrong rate is caught."""
    import gimbalpin.sensor.aim as aim_module
    from gimbalpin.errors import AimError

    real = aim_module.rate_system

    def wrong(*args):
        (x1, x2), cond = real(*args)
        return (x1, x2 + 1e-4), cond

    monkeypatch.setattr(aim_module, "rate_system", wrong)
    state = gp.State.from_rpy([0, 0, 20], [0.1, -0.05, 0.4], [2, 1, 0])
    with pytest.raises(AimError, match="verification"):
        aim(gp.Rig.default(), state, [3.0, 2.0, 0.0])


@pytest.mark.parametrize("name", ["default-follow", "default-lock", "free"])
def test_the_choice_over_arrays_is_the_choice_of_each(name):
    """aim_choice.pick_arrays (the track) = pick (the single aim) on random candidates, ties
    included (repeated candidates), with and without a previous command."""
    from gimbalpin.sensor.aim_choice import pick, pick_arrays

    chain = rig_named(name).engine.gimbal
    rng = np.random.default_rng(3)
    n = 400
    cands = []
    for _ in range(4):
        y, p = rng.uniform(-3.5, 3.5, n), rng.uniform(-1.2, 2.5, n)
        cands.append((y, p, rng.uniform(size=n) < 0.8))
    cands[2] = (cands[0][0].copy(), cands[0][1].copy(), cands[2][2])  # ties with the first
    for previous in (None, (rng.uniform(-3, 3, n), rng.uniform(-1, 2, n))):
        got, inside = pick_arrays(chain, cands, previous)
        for i in range(n):
            one = [(float(c[0][i]), float(c[1][i]), k) for k, c in enumerate(cands) if c[2][i]]
            if not one:
                assert got[i] == -1
                continue
            prev = None if previous is None else (float(previous[0][i]), float(previous[1][i]))
            angles, within, _, k = pick(chain, one, prev)
            assert got[i] == k and inside[i] == within, (i, got[i], k)
