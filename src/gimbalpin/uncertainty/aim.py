"""The aim's angles and rates with their first-order covariances.

The aim (:func:`gimbalpin.sensor.aim.aim`) solves the gimbal's fields g so that the target is
on the optical axis: r(g; inputs) = (X / Z, Y / Z) = 0 (P the target in O), and on a 3-axis head
with the image level: O's x axis horizontal, (R_WO)_{zx} = 0. Its rates g' keep them so:
r'(g, g'; inputs) = 0 (the time derivatives, along the point's motion in O). Both are implicit
functions; the implicit function theorem gives, exactly,

    dg = -(dr/dg)^-1 dr/d inputs,
    dg' = -(dr'/dg')^-1 (dr'/d inputs + dr'/dg dg),

with every partial derivative from one jet evaluation of the chain (:mod:`.chain`) at the aimed
state. Where the yaw is free (the nadir, ``hold_yaw``) or the aim is held at a pixel, the aim is
not this function and is refused.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..checks.costs import MAX_AIM_SAMPLES
from ..errors import InvalidInputError, SingularityError
from ..sensor.aim import aim
from ..sensor.aimed import AimResult
from .chain import camera_jets, cross, layout_for, point_in_optical
from .inputs import InputErrors, as_errors
from .propagate import Propagated, propagate

if TYPE_CHECKING:
    from ..motion.engine import Rig
    from ..state import State

__all__ = ["AIM_BLOCKS", "MAX_AIM_SAMPLES", "AimUncertainty", "aim_uncertainty", "monte_carlo_aim"]

#: The blocks an aim depends on.
AIM_BLOCKS = ("attitude", "position", "velocity", "body_rate", "target", "target_velocity")


@dataclass(frozen=True, eq=False)
class AimUncertainty:
    """An aim with the covariances of its angles and rates.

    Attributes:
        aim: the nominal :class:`~gimbalpin.sensor.aimed.AimResult`.
        angles: :class:`~.propagate.Propagated` of the state's gimbal fields [rad] (yaw,
            pitch; and roll on a head).
        rates: of their rates [rad/s].
    """

    aim: AimResult
    angles: Propagated
    rates: Propagated

    def to_dict(self) -> dict[str, Any]:
        """The angles' and rates' covariances and budgets, for JSON."""
        return {"angles": self.angles.to_dict(), "rates": self.rates.to_dict()}


def _cols(layout: Any, names: tuple[str, ...]) -> np.ndarray:
    return np.concatenate([np.arange(*_range(layout.blocks[n])) for n in names
                           if n in layout.blocks]).astype(int) if any(
        n in layout.blocks for n in names) else np.zeros(0, dtype=int)


def _range(block: tuple[int, int]) -> tuple[int, int]:
    return block[0], block[0] + block[1]


def aim_uncertainty(rig: Rig, state: State, target_w: Any, target_velocity_w: Any = None,
                    errors: InputErrors | None = None, **aim_options: Any) -> AimUncertainty:
    """The aim at a target with its angles' and rates' first-order covariances.

    Args:
        rig: the rig.
        state: its state (the body's; its gimbal fields are the aim's output).
        target_w: (3,) the target in W [m].
        target_velocity_w: (3,) its velocity in W [m/s], or None (static).
        errors: the inputs' covariances (blocks of :data:`AIM_BLOCKS`; others ignored).
        aim_options: passed to the aim (``previous``, ``current_yaw``, ``clamp``).

    Raises:
        SingularityError: the yaw is free there (the nadir: the yaw's error is unbounded).
        InvalidInputError: ``hold_yaw`` or ``pixel`` among the options (not propagated).
    """
    for name in ("hold_yaw", "pixel"):
        if aim_options.get(name) is not None:
            raise InvalidInputError(name, "no such option for the aim's uncertainty (only the "
                                    "aim on the optical axis is propagated)", "given")
    errors = as_errors(errors)
    result = aim(rig, state, target_w, target_velocity_w, **aim_options)
    if result.yaw_free:
        raise SingularityError("the aim's yaw", 0.0, 0.0, "the target is on the yaw axis "
                               "(the nadir): the yaw is free, its error unbounded; aim "
                               "off the nadir")
    names = (*AIM_BLOCKS, "gimbal", "gimbal_rate")
    layout = layout_for(rig, rig.intrinsics, names, errors)
    t = layout.seed("target", result.target_w)
    tv = layout.seed("target_velocity", result.target_velocity_w)
    cam = camera_jets(rig, result.state, layout)
    P, Pd = point_in_optical(cam, t, tv)
    x, y = P[0] / P[2], P[1] / P[2]
    xd, yd = (Pd[0] - x * Pd[2]) / P[2], (Pd[1] - y * Pd[2]) / P[2]
    head = rig.head == "3-axis"
    r, rd = [x, y], [xd, yd]
    if head:  # the image level: O's x axis horizontal, and kept so
        r.append(cam.R_wo[2, 0])
        rd.append((cam.R_wo @ cross(cam.omega_o_o, np.array([1.0, 0.0, 0.0])))[2])
    R = np.stack(r).der
    Rd = np.stack(rd).der
    g, gr = _cols(layout, ("gimbal",)), _cols(layout, ("gimbal_rate",))
    others = _cols(layout, AIM_BLOCKS)
    A = R[:, g]
    dg = -np.linalg.solve(A, R[:, others])
    C = Rd[:, gr]
    dgr = -np.linalg.solve(C, Rd[:, others] + Rd[:, g] @ dg)
    sub = layout_for(rig, rig.intrinsics, AIM_BLOCKS, errors)
    fields = ("yaw", "pitch", "roll") if head else ("yaw", "pitch")
    st = result.state
    vals = [st.gimbal_yaw, st.gimbal_pitch, st.gimbal_roll][:len(fields)]
    rates = [st.gimbal_yaw_rate, st.gimbal_pitch_rate, st.gimbal_roll_rate][:len(fields)]
    angles = propagate(fields, ("rad",) * len(fields), vals, dg, sub, errors)
    rate_out = propagate(tuple(f"{f}_rate" for f in fields), ("rad/s",) * len(fields), rates,
                         dgr, sub, errors)
    return AimUncertainty(result, angles, rate_out)





def monte_carlo_aim(rig: Rig, state: State, target_w: Any, target_velocity_w: Any,
                    errors: InputErrors, n: int, seed: int | None = 0,
                    nominal: AimUncertainty | None = None) -> tuple[Any, Any]:
    """Samples of the aim's angles [rad] and rates [rad/s] (:mod:`.monte_carlo`'s sampling).

    Each sample is one aim (the solution nearest the nominal one) of a perturbed state and
    target; a sample the aim refuses (beyond the limits, at the nadir) has NaN values (lost).

    Raises:
        InvalidInputError: ``n`` beyond :data:`MAX_AIM_SAMPLES`.
    """
    from ..errors import GimbalpinError
    from .sampling import Samples, draws, perturbed_states

    if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= MAX_AIM_SAMPLES:
        raise InvalidInputError("monte_carlo", f"2 .. {MAX_AIM_SAMPLES} samples for an aim (one "
                                "aim each)", repr(n))
    errors = as_errors(errors)
    rng = np.random.default_rng(seed)
    d = draws(errors, rig, rig.intrinsics, AIM_BLOCKS, n, rng)
    batch = perturbed_states(state, d, n, errors.attitude_frame, rig.head == "3-axis")
    t = np.broadcast_to(np.asarray(target_w, float) + d.get("target", 0.0), (n, 3))
    tv0 = np.zeros(3) if target_velocity_w is None else np.asarray(target_velocity_w, float)
    tv = np.broadcast_to(tv0 + d.get("target_velocity", 0.0), (n, 3))
    head = rig.head == "3-axis"
    prev = None if nominal is None else nominal.aim
    out = np.full((n, 6 if head else 4), np.nan)
    for i in range(n):
        try:
            a = aim(rig, batch[i], t[i], tv[i], previous=prev, warn=False)
        except GimbalpinError:
            continue
        s = a.state
        g = [s.gimbal_yaw, s.gimbal_pitch] + ([s.gimbal_roll] if head else [])
        r = [s.gimbal_yaw_rate, s.gimbal_pitch_rate] + ([s.gimbal_roll_rate] if head else [])
        out[i] = g + r
    m = out.shape[1] // 2
    return Samples(out[:, :m]), Samples(out[:, m:])
