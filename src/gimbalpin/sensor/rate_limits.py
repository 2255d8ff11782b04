"""The gimbal's rate limits [rad/s], and the announcement of rates beyond them.

:func:`gimbal_rate_limits` is the one place the aim, the track's plan through the nadir and
the MAVLink command read how fast each gimbal joint may turn: the smaller of the URDF's joint
``velocity`` limit (Pinocchio's ``model.velocityLimit`` at the joint's velocity index; a limit
that is not a positive finite number means none: ``inf``) and the rig config's gimbal dynamics'
``rate_limit`` for that axis (``[gimbal.dynamics]``, :mod:`gimbalpin.model.dynamics`), the
one the simulated gimbal of ``track`` turns at. Rates beyond them are announced by a
:class:`GimbalRateWarning` (one line) and a field (``rates_within_limits``), never silently.
"""

from __future__ import annotations

import math
import warnings
from typing import TYPE_CHECKING

from ..conventions import HEAD3_ROLES
from ..errors import GimbalRateWarning  # importable from here too

if TYPE_CHECKING:
    from ..motion.engine import Rig

__all__ = ["RATE_LIMIT_TOL", "GimbalRateWarning", "gimbal_rate_limits", "gimbal_roles",
           "warn_rates", "within_limits"]

#: A rate within this (relative) of its limit is within it (a ramp at the limit is).
RATE_LIMIT_TOL = 1e-9


def gimbal_roles(rig: Rig) -> tuple[str, ...]:
    """The gimbal's joint roles: (yaw, pitch) on a 2-axis gimbal, (yaw, roll, pitch) on a head."""
    return HEAD3_ROLES if rig.head == "3-axis" else ("gimbal_yaw", "gimbal_pitch")


def gimbal_rate_limits(rig: Rig) -> tuple[float, ...]:
    """The gimbal joints' rate limits [rad/s] (module docstring), in :func:`gimbal_roles` order.

    The smaller of the URDF's joint ``velocity`` limit as Pinocchio reads it (``inf`` where a
    joint gives none: zero, negative or not finite) and the config's dynamics' ``rate_limit``.
    """
    dynamics = getattr(rig.settings, "dynamics", None)

    def read() -> tuple[float, ...]:
        out = []
        for role in gimbal_roles(rig):
            x = float(rig.model.velocityLimit[rig.joints[role].idx_v])
            urdf = x if math.isfinite(x) and x > 0 else math.inf
            config = dynamics.axis(role).rate_limit if dynamics is not None else math.inf
            out.append(min(urdf, config))
        return tuple(out)

    return rig.engine.derived("sensor.rate_limits", read)


def within_limits(rates: tuple[float, ...], limits: tuple[float, ...]) -> bool:
    """Every joint rate [rad/s] within its limit (:data:`RATE_LIMIT_TOL`, relative)."""
    return all(abs(r) <= lim * (1.0 + RATE_LIMIT_TOL) for r, lim in zip(rates, limits,
                                                                         strict=True))


def warn_rates(what: str, rates: tuple[float, ...], limits: tuple[float, ...],
               note: str = "", stacklevel: int = 3) -> None:
    """One :class:`GimbalRateWarning` line naming the joint rates [rad/s] and their limits.

    ``rates`` and ``limits`` in :func:`gimbal_roles` order (2: yaw, pitch; 3: yaw, roll, pitch).
    """
    names = ("yaw", "pitch") if len(rates) == 2 else ("yaw", "roll", "pitch")
    given = ", ".join(f"{n} {r:.4g}" for n, r in zip(names, rates, strict=True))
    lims = ", ".join(f"{x:g}" for x in limits)
    warnings.warn(f"{what}: gimbal joint rates {given} rad/s beyond the rig's limits ({lims} "
                  f"rad/s){note}", GimbalRateWarning, stacklevel=stacklevel)
