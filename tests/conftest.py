"""Shared fixtures. Tolerances used across the suite are named here once."""

from __future__ import annotations

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.routes.check import sample_scenarios
from gimbalpin.scenario import Scenario

#: Two exact routes (Pinocchio, closed form) agree to this, scaled by max(1, |x|).
TOL_EXACT = 1e-12
#: An exact route agrees with 5-point finite differences to this, scaled by max(1, |x|).
TOL_FD = 1e-7


def assert_close(actual, expected, tol, what=""):
    """|actual - expected|_inf <= tol * max(1, |expected|_inf), with context on failure."""
    a = np.asarray(actual, dtype=float)
    b = np.asarray(expected, dtype=float)
    assert a.shape == b.shape, f"{what}: shape {a.shape} != {b.shape}"
    diff = float(np.max(np.abs(a - b))) if a.size else 0.0
    scale = max(1.0, float(np.max(np.abs(b))) if b.size else 0.0)
    assert diff <= tol * scale, f"{what}: |diff| = {diff:.3e} > {tol:g} * {scale:.3g}"


@pytest.fixture(scope="session")
def rig() -> gp.Rig:
    return gp.Rig.default()


@pytest.fixture(scope="session")
def free_rig() -> gp.Rig:
    """The default rig with its gimbal limits not enforced (for maths over any angle)."""
    return gp.Rig.default(enforce_limits=False)


@pytest.fixture(scope="session")
def scenarios(rig) -> list[Scenario]:
    return sample_scenarios(rig, 1000, seed=12345)


@pytest.fixture
def generic_state() -> gp.State:
    return gp.State.from_rpy(
        position=[3.0, -2.0, 25.0],
        rpy=[0.4, -0.6, 2.1],
        linear_velocity=[4.0, -1.5, 0.8],
        angular_velocity=[0.7, -1.1, 0.9],
        gimbal_yaw=0.6,
        gimbal_pitch=0.4,
        gimbal_yaw_rate=-0.8,
        gimbal_pitch_rate=1.3,
    )
