"""How sure a track's commands are: the target's pixel and the aim's angles per command (issue 21).

At each command k of a track (:mod:`gimbalpin.flight.track`; sample j = ``commands.index[k]``),
with that sample's input errors (:class:`~gimbalpin.flight.uncertain_inputs.FlightErrors`):

* **the target's pixel**: :func:`~gimbalpin.uncertainty.image.pixel_uncertainty` at the
  *commanded* state (:func:`commanded_states`: the sample's body, the command's gimbal fields,
  as the aim left them) and the target then (W_p_t(t_j), its velocity W_v_t). The aim puts the
  target at the principal point (cx, cy) of that state, so the pixel's covariance [px^2] is how
  far the inputs' errors move the target off it: the command's error budget in the image (a
  command clamped to the joint limits: about the pixel the clamped state images it at);
* **the aim**: :func:`~gimbalpin.uncertainty.aim.aim_uncertainty` at the sample's body state
  and the same target, the solution nearest the command's own joint angles (``previous``:
  so the aim propagated is the command's branch): the covariance of the commanded gimbal
  fields [rad] and rates [rad/s].

Where one cannot be computed the command's cells are NaN (empty in the CSV) and the reason
counted (:attr:`TrackUncertainty.reasons`): no errors at that sample (``no_errors``), the
target behind the camera or beyond the lens's valid radius (``not_imaged``: no pixel, so no
pixel's error), the command out of reach (clamped: not the aim's function) or singular (held),
the yaw free at the nadir (``yaw_free``: its error unbounded), another refusal
(``refused``). At most :data:`MAX_UNCERTAIN_COMMANDS` commands a run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..checks.costs import MAX_UNCERTAIN_COMMANDS
from ..errors import GimbalpinError, InvalidInputError, SingularityError
from ..state import StateBatch
from ..uncertainty.aim import AIM_BLOCKS, aim_uncertainty
from ..uncertainty.ellipse import ellipse_of
from ..uncertainty.image import PIXEL_BLOCKS, pixel_uncertainty
from .track_states import with_gimbal

if TYPE_CHECKING:
    from ..motion.engine import Rig
    from ..uncertainty.propagate import Propagated
    from .track import TrackResult
    from .uncertain_inputs import FlightErrors

__all__ = ["MAX_UNCERTAIN_COMMANDS", "NEEDED_BLOCKS", "TrackUncertainty",
           "check_uncertainty_cost", "commanded_states", "track_uncertainty"]

#: The blocks the pixel or the aim depends on.
NEEDED_BLOCKS = tuple(dict.fromkeys(PIXEL_BLOCKS + AIM_BLOCKS))
_SCALE_95 = math.sqrt(-2.0 * math.log(0.05))


@dataclass(frozen=True, eq=False)
class TrackUncertainty:
    """The commands' uncertainties (module docstring); arrays over the K commands, NaN: none.

    Attributes:
        index: (K,) each command's sample.
        pixel: (K, 2) the target's pixel (u, v) [px] at the commanded state.
        pixel_covariance: (K, 2, 2) its covariance [px^2].
        pixel_rate_std: (K, 2) the std of its rate (du/dt, dv/dt) [px/s].
        angles_std: (K, m) the std of the commanded gimbal fields [rad] (yaw, pitch; and
            roll on a 3-axis head); rates_std: (K, m) of their rates [rad/s].
        fields: the gimbal fields' names (``("yaw", "pitch")`` or with ``"roll"``).
        pixel_dominant, aim_dominant: (K,) the input block of the largest share of the
            pixel's (u + v) or the angles' (summed) variance, or "" (none).
        pixel_reason, aim_reason: (K,) why there is none ("" where computed; module docstring).
        sources: block -> where its errors come from.
    """

    index: np.ndarray
    pixel: np.ndarray
    pixel_covariance: np.ndarray
    pixel_rate_std: np.ndarray
    angles_std: np.ndarray
    rates_std: np.ndarray
    fields: tuple[str, ...]
    pixel_dominant: np.ndarray
    aim_dominant: np.ndarray
    pixel_reason: np.ndarray
    aim_reason: np.ndarray
    sources: dict[str, str]

    def pixel_ellipses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K,) 1-sigma semi-major, semi-minor [px] and the major axis's angle [rad].

        The angle from the image's u axis towards its v axis (down the image), in
        (-pi/2, pi/2]; NaN where there is no pixel covariance.
        """
        K = len(self.index)
        a, b, ang = np.full(K, np.nan), np.full(K, np.nan), np.full(K, np.nan)
        for k in np.flatnonzero(np.isfinite(self.pixel_covariance[:, 0, 0])):
            e = ellipse_of(self.pixel[k], self.pixel_covariance[k])  # (e, n) = (u, v)
            a[k], b[k] = e.semi_major, e.semi_minor
            ang[k] = math.radians(90.0 - e.azimuth_deg)  # its azimuth: from v towards u
        return a, b, ang

    def columns(self, n: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The per-sample CSV's columns (N = ``n`` rows; values at the command rows only).

        ``command_pixel_u_std``, ``command_pixel_v_std`` [px], ``command_pixel_uv_correlation``,
        ``command_pixel_semi_major``, ``command_pixel_semi_minor`` (1 sigma) and
        ``..._95`` [px], ``command_pixel_ellipse_angle`` [rad] (:meth:`pixel_ellipses`),
        ``command_pixel_u_rate_std``, ``command_pixel_v_rate_std`` [px/s],
        ``command_gimbal_yaw_std``, ``command_gimbal_pitch_std`` (, ``..._roll_std``) [rad],
        ``command_gimbal_yaw_rate_std``, ... [rad/s].

        Returns:
            (name -> (N,) values, name -> (N,) bool: where NaN by design: not a command's
            row, or its uncertainty not computed).
        """
        cov = self.pixel_covariance
        su, sv = np.sqrt(cov[:, 0, 0]), np.sqrt(cov[:, 1, 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            rho = np.where(su * sv > 0, cov[:, 0, 1] / (su * sv), 0.0)
        rho = np.where(np.isfinite(su), rho, np.nan)
        a, b, ang = self.pixel_ellipses()
        per = {"pixel_u_std": su, "pixel_v_std": sv, "pixel_uv_correlation": rho,
               "pixel_semi_major": a, "pixel_semi_minor": b,
               "pixel_semi_major_95": _SCALE_95 * a, "pixel_semi_minor_95": _SCALE_95 * b,
               "pixel_ellipse_angle": ang, "pixel_u_rate_std": self.pixel_rate_std[:, 0],
               "pixel_v_rate_std": self.pixel_rate_std[:, 1]}
        for i, f in enumerate(self.fields):
            per[f"gimbal_{f}_std"] = self.angles_std[:, i]
        for i, f in enumerate(self.fields):
            per[f"gimbal_{f}_rate_std"] = self.rates_std[:, i]
        cols, undefined = {}, {}
        for name, v in per.items():
            col = np.full(n, np.nan)
            col[self.index] = v
            cols[f"command_{name}"] = col
            undefined[f"command_{name}"] = ~np.isfinite(col)
        return cols, undefined

    @property
    def reasons(self) -> dict[str, dict[str, int]]:
        """{"pixel": {reason: commands}, "aim": {...}}: why some have none."""
        return {what: {r: int(np.sum(x == r)) for r in sorted(set(x.tolist())) if r}
                for what, x in (("pixel", self.pixel_reason), ("aim", self.aim_reason))}

    def summary(self) -> dict[str, Any]:
        """The ``uncertainty`` object of ``gimbalpin track --json`` (units in it)."""
        a = self.pixel_ellipses()[0]
        out = {"sources": self.sources,
               "state": "the commanded state (the command's sample, its gimbal fields) and the "
                        "target then",
               "commands": len(self.index),
               "pixel_computed": int(np.sum(self.pixel_reason == "")),
               "aim_computed": int(np.sum(self.aim_reason == "")),
               "not_computed": self.reasons,
               "pixel_semi_major_95": _stats(_SCALE_95 * a),
               "pixel_u_std": _stats(np.sqrt(self.pixel_covariance[:, 0, 0])),
               "pixel_v_std": _stats(np.sqrt(self.pixel_covariance[:, 1, 1]))}
        for i, f in enumerate(self.fields):
            out[f"gimbal_{f}_std"] = _stats(self.angles_std[:, i])
        out["dominant"] = {w: _counts(x) for w, x in (("pixel", self.pixel_dominant),
                                                       ("aim", self.aim_dominant))}
        out["units"] = ("pixel [px] (95 %: the 95 % ellipse's semi-major), gimbal fields' std "
                        "[rad]; each {median, p95, max} over the commands computed")
        return out

    def lines(self) -> list[str]:
        """The text report's lines."""
        s = self.summary()
        a, y = s["pixel_semi_major_95"], s.get("gimbal_yaw_std")
        shown = "none computed" if a is None else (
            f"median {a['median']:.3g} px, p95 {a['p95']:.3g} px, max {a['max']:.3g} px")
        dom = ", ".join(f"{b} {n}" for b, n in s["dominant"]["pixel"].items())
        out = [f"  inputs' errors: the target's 95 % pixel ellipse at each command (semi-major) "
               f"{shown}" + (f"; dominant: {dom}" if dom else "")]
        if y is not None:
            p = s["gimbal_pitch_std"]
            out.append(f"    the aim's 1-sigma: yaw median {math.degrees(y['median']):.3g} deg, "
                       f"pitch median {math.degrees(p['median']):.3g} deg")
        left = "; ".join(f"{w}: " + ", ".join(f"{r.replace('_', ' ')} {n}" for r, n in x.items())
                         for w, x in s["not_computed"].items() if x)
        if left:
            out.append(f"    commands without: {left}")
        return out


def _stats(x: np.ndarray) -> dict[str, float] | None:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if not x.size:
        return None
    return {"median": float(np.median(x)), "p95": float(np.percentile(x, 95)),
            "max": float(np.max(x))}


def _counts(x: np.ndarray) -> dict[str, int]:
    names, n = np.unique(x[x != ""], return_counts=True)
    return {str(b): int(c) for b, c in sorted(zip(names, n, strict=True), key=lambda p: -p[1])}


def _dominant(p: Propagated) -> str:
    var = {b: float(np.trace(c)) for b, c in p.budget.items()}
    best = max(var, key=var.__getitem__, default="")
    return best if best and var[best] > 0 else ""


def check_uncertainty_cost(commands: int, field: str = "--command-rate") -> None:
    """Refuse more than :data:`MAX_UNCERTAIN_COMMANDS` commands with input errors."""
    if commands > MAX_UNCERTAIN_COMMANDS:
        raise InvalidInputError(field, f"at most {MAX_UNCERTAIN_COMMANDS:,} commands with input "
                                "errors (one pixel and one aim uncertainty each); a lower "
                                "command rate", f"{commands:,} commands")


def _previous(rig: Rig, result: TrackResult) -> np.ndarray:
    """(K, 2|3) each command's joint angles: the aim's ``previous`` (its own branch)."""
    c = result.commands
    if c.head_joints is not None:
        return np.asarray(c.head_joints, dtype=float).T
    sol = rig.engine.solver.solve(c.states, limits="ignore")
    return np.column_stack([sol.angles["gimbal_yaw"], sol.angles["gimbal_pitch"]])


def commanded_states(result: TrackResult) -> StateBatch:
    """The K commanded states: each command's sample with its gimbal fields (state-file meaning).

    ``commands.states``, except a 3-axis head's: those hold its joint angles
    (``gimbal_joints``), replaced here by the commanded camera attitude (``gimbal_yaw``,
    ``gimbal_pitch``, ``gimbal_roll`` and their rates), which the same head holds.
    """
    c = result.commands
    if c.head_joints is None:
        return c.states
    return with_gimbal(result.series.states, c.index, c.gimbal_yaw, c.gimbal_pitch,
                       c.gimbal_yaw_rate, c.gimbal_pitch_rate, c.gimbal_roll, c.gimbal_roll_rate)


def track_uncertainty(rig: Rig, result: TrackResult, errors: FlightErrors) -> TrackUncertainty:
    """Each command's pixel and aim uncertainty (module docstring).

    Args:
        rig: the rig the track was computed with.
        result: the track.
        errors: the input errors per sample of ``result.series``.

    Raises:
        InvalidInputError: more commands than :data:`MAX_UNCERTAIN_COMMANDS`; errors of the
            wrong size for the rig, or of no block the pixel or the aim depends on.
    """
    c = result.commands
    K = len(c)
    check_uncertainty_cost(K)
    errors.check(rig, result.intrinsics, NEEDED_BLOCKS, "--uncertainty" if errors.file
                 is not None else "--uncertainty-from-log")
    m = 3 if c.head_joints is not None else 2
    nan2 = np.full((K, 2), np.nan)
    pixel, cov, rate = nan2.copy(), np.full((K, 2, 2), np.nan), nan2.copy()
    ang, rat = np.full((K, m), np.nan), np.full((K, m), np.nan)
    pdom, adom = np.full(K, "", dtype=object), np.full(K, "", dtype=object)
    preason, areason = np.full(K, "", dtype=object), np.full(K, "", dtype=object)
    prev = _previous(rig, result)
    commanded = commanded_states(result)
    v = result.target_velocity_w
    states = result.series.states
    for k, j in enumerate(np.asarray(c.index).tolist()):
        e = errors.at(j)
        target = result.target_w[j]
        if e is None:
            preason[k] = areason[k] = "no_errors"
            continue
        try:
            p = pixel_uncertainty(rig, commanded[k], target, v, e, result.intrinsics)
            pixel[k], cov[k], rate[k] = p.pixel.value, p.pixel.covariance, p.pixel_rate.std
            pdom[k] = _dominant(p.pixel)
        except GimbalpinError as exc:  # (the target has no pixel: behind, beyond the lens)
            preason[k] = "not_imaged" if getattr(exc, "field", None) == "target" else "refused"
        if c.out_of_reach[k] or c.singular[k]:
            areason[k] = "out_of_reach" if c.out_of_reach[k] else "singular"
            continue
        if c.yaw_free[k]:  # the yaw held (the nadir, or a plan): not the aim's function
            areason[k] = "yaw_free"
            continue
        try:
            a = aim_uncertainty(rig, states[j], target, v, e, previous=tuple(prev[k]),
                                warn=False)
            ang[k], rat[k] = a.angles.std, a.rates.std
            adom[k] = _dominant(a.angles)
        except SingularityError:
            areason[k] = "yaw_free"
        except GimbalpinError:
            areason[k] = "refused"
    return TrackUncertainty(np.asarray(c.index), pixel, cov, rate, ang, rat,
                            ("yaw", "pitch", "roll")[:m], pdom.astype(str), adom.astype(str),
                            preason.astype(str), areason.astype(str), errors.sources())
