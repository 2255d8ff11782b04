"""Lock mode's arithmetic, once: the yaw joint that holds a world heading, and its inverse.

Straight-line arithmetic on components with numerics ``xp`` (:mod:`gimbalpin.numerics`): floats
for one state, (N,) arrays for N, and the compiled batch pass's per-state numbers
(:mod:`gimbalpin.motion._numba_batch` compiles these same functions). The solver
(:mod:`.solver`) calls them with its lock constants: ``sign`` (+1 where the gimbal yaw joint
turns about +z of S, -1 about -z) and ``h0``, the heading [rad] of the yaw link's x axis in S
at the joint's zero.

Angles [rad], rates [rad/s]; headings are about W's z axis, from W's x axis.
"""

from __future__ import annotations

import math
from typing import Any

from ..numerics import Numerics

__all__ = ["held_heading", "lock_joint", "lock_state_yaw", "wrap_pi"]

_TWO_PI = 2.0 * math.pi


def held_heading(config_yaw: float, lock_yaw: Any, xp: Numerics) -> Any:
    """The heading held [rad]: the state's ``lock_yaw``, or the config's where it is NaN."""
    return xp.where(xp.isnan(lock_yaw), config_yaw, lock_yaw)


def wrap_pi(x: Any, xp: Numerics) -> Any:
    """X [rad] wrapped to [-pi, pi] (round half to even at the ends)."""
    return x - _TWO_PI * xp.rint(x / _TWO_PI)


def lock_joint(sign: float, h0: float, held: Any, yaw: Any, yaw_rate: Any, x_s_x: Any,
               x_s_y: Any, omega_s_z: Any, xp: Numerics) -> tuple[Any, Any]:
    """(yaw joint angle [rad], its rate [rad/s]) heading the yaw link at ``held + yaw``.

    Args:
        sign: the lock sign (module docstring).
        h0: the yaw link's heading in S at the joint's zero [rad].
        held: the held heading [rad] (:func:`held_heading`).
        yaw: the state's gimbal_yaw [rad] (a heading in the world, from ``held``).
        yaw_rate: its rate [rad/s].
        x_s_x: S's horizontal x axis in W, x component (the levelling's).
        x_s_y: its y component.
        omega_s_z: S's yaw rate in W [rad/s] (the levelling's), which the joint makes up.
        xp: the numerics.
    """
    heading = xp.atan2(x_s_y, x_s_x) + h0
    return wrap_pi(sign * (held + yaw - heading), xp), sign * (yaw_rate - omega_s_z)


def lock_state_yaw(sign: float, h0: float, held: Any, joint_yaw: Any, x_s_x: Any, x_s_y: Any,
                   xp: Numerics) -> Any:
    """:func:`lock_joint`'s inverse: the state's gimbal_yaw [rad] putting the joint at joint_yaw."""
    heading = xp.atan2(x_s_y, x_s_x) + h0
    return wrap_pi(sign * joint_yaw + heading - held, xp)
