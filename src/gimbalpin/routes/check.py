"""One comparison for every path and route to the camera's motion and the point's velocity.

The *paths* (what users call) share the configuration core and differ in their kinematics:

* ``pinocchio``: the reference path, :func:`gimbalpin.camera_motion` (Pinocchio's
  ``getFrameVelocity``) and :func:`gimbalpin.point_velocity`;
* ``batch``: :func:`gimbalpin.batch_motion`, all scenarios as one batch (its own vectorised
  chain);
* ``hotpath``: :class:`gimbalpin.Pipeline`, one state at a time (the core on floats).

The *routes* are independent of those on purpose (their docstrings say what they share):

* ``closed_form``: the note's hand derivation (:mod:`gimbalpin.routes.derivation`), where the
  rig has the note's geometry;
* ``adjoint``: the slides' adjoint composition with its own rates
  (:mod:`gimbalpin.routes.composition`);
* ``finite_diff``: 5-point central differences of poses (:mod:`.finite_differences`).

:func:`run_check` runs every path and route that applies to the rig (a route raising RigError
on it is skipped and reported), compares every pair, and each against finite differences.
A difference passes when ``|a - b|_inf <= tol * max(1, |b|_inf)`` (absolute below unit
magnitude, relative above): :data:`TOL_ROUTES` = 1e-12 between paths and routes,
:data:`TOL_FD` = 1e-7 against finite differences, :data:`TOL_REMARK1` = 1e-12 for Remark 1's
residual. A route is per scenario ``(rig, state, p_i_w, v_i_w) -> RouteResult``, or, marked
with :func:`many`, ``(rig, scenarios) -> list[RouteResult]``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidInputError, RigError
from ..motion.batch import batch_motion
from ..motion.kinematics import camera_motion
from ..motion.pipeline import Pipeline
from ..motion.points import point_position, point_velocity
from ..scenario import Scenario
from ..state import State, StateBatch
from . import derivation
from .composition import composed_motion
from .finite_differences import FD_STEP, advance, finite_difference_route
from .report import TOL_FD, TOL_REMARK1, TOL_ROUTES, CheckReport, ComparisonRow
from .result import QUANTITIES, RouteResult
from .sampling import sample_scenarios

if TYPE_CHECKING:
    from ..motion.engine import Rig

__all__ = [
    "FD_STEP",
    "QUANTITIES",
    "ROUTES",
    "TOL_FD",
    "TOL_REMARK1",
    "TOL_ROUTES",
    "CheckReport",
    "ComparisonRow",
    "RouteResult",
    "adjoint_route",
    "advance",
    "batch_route",
    "closed_form_route",
    "finite_difference_route",
    "hotpath_route",
    "many",
    "pinocchio_route",
    "run_check",
    "sample_scenarios",
]

Route = Callable[..., Any]


def many(route: Route) -> Route:
    """Mark a route that takes all scenarios at once: ``(rig, scenarios) -> list[RouteResult]``."""
    route.many = True  # type: ignore[attr-defined]
    return route


def _from_motion(m: Any, p_i_w: np.ndarray, v_i_w: np.ndarray) -> RouteResult:
    """A RouteResult from anything with ``camera`` and ``stabilizer`` FrameMotions."""
    return RouteResult(
        R_wc=m.camera.R_wf, p_c_w=m.camera.p_f_w, omega_s_w=m.stabilizer.omega_f_w,
        omega_c_w=m.camera.omega_f_w, v_c_w=m.camera.v_f_w,
        p_i_c=point_position(m.camera, p_i_w), pdot_i_c=point_velocity(m.camera, p_i_w, v_i_w),
    )


def pinocchio_route(rig: Rig, state: State, p_i_w: np.ndarray, v_i_w: np.ndarray) -> RouteResult:
    """The reference path: the core's (q, v), getFrameVelocity, eq. (18) in C."""
    return _from_motion(camera_motion(rig, state), p_i_w, v_i_w)


def closed_form_route(rig: Rig, state: State, p_i_w: np.ndarray, v_i_w: np.ndarray) -> RouteResult:
    """The note's hand derivation (:mod:`gimbalpin.routes.derivation`), eq. (1)-(18)."""
    h = derivation.derive(state, rig.note_geometry(), p_i_w, v_i_w)
    if h.p_i_c is None or h.pdot_i_c is None:  # pragma: no cover - a point was given
        raise RigError("the closed form computed no point")
    return RouteResult(
        R_wc=h.R_wc, p_c_w=h.p_c_w, omega_s_w=h.omega_s_w, omega_c_w=h.omega_c_w,
        v_c_w=h.v_c_w, p_i_c=h.p_i_c, pdot_i_c=h.pdot_i_c, remark1_residual=h.remark1_residual,
    )


def adjoint_route(rig: Rig, state: State, p_i_w: np.ndarray, v_i_w: np.ndarray) -> RouteResult:
    """The slides' composition: adjoints of FK placements, joint axis twists, no Jacobian."""
    return _from_motion(composed_motion(rig, state), p_i_w, v_i_w)


@many
def batch_route(rig: Rig, scenarios: Sequence[Scenario]) -> list[RouteResult]:
    """The batch path on all scenarios at once (one StateBatch, per-state points)."""
    batch = StateBatch.from_states([s.state for s in scenarios])
    P = np.array([s.p_i_w for s in scenarios])
    V = np.array([s.v_i_w for s in scenarios])
    m = batch_motion(rig, batch, P, V)
    cam, stab = m.camera, m.stabilizer
    assert stab is not None and m.p_i_c is not None and m.pdot_i_c is not None
    R, p, w, v, ws = cam.R_wf, cam.p_f_w, cam.omega_f_w, cam.v_f_w, stab.omega_f_w
    return [RouteResult(R_wc=R[i], p_c_w=p[i], omega_s_w=ws[i], omega_c_w=w[i], v_c_w=v[i],
                        p_i_c=m.p_i_c[i], pdot_i_c=m.pdot_i_c[i])
            for i in range(len(scenarios))]


@many
def hotpath_route(rig: Rig, scenarios: Sequence[Scenario]) -> list[RouteResult]:
    """The single-state hot path, one scenario at a time (S's motion it does not give)."""
    pipe = Pipeline(rig)
    out = []
    for s in scenarios:
        twist, pdot = pipe.state(s.state, s.p_i_w, s.v_i_w)
        R, p = pipe.camera_pose()
        out.append(RouteResult(R_wc=R, p_c_w=p, omega_s_w=None, omega_c_w=R @ twist[3:],
                               v_c_w=R @ twist[:3], p_i_c=R.T @ (s.p_i_w - p), pdot_i_c=pdot))
    return out


#: name -> route; every route here that applies to the rig takes part in :func:`run_check`.
ROUTES: dict[str, Route] = {
    "pinocchio": pinocchio_route,
    "closed_form": closed_form_route,
    "adjoint": adjoint_route,
    "batch": batch_route,
    "hotpath": hotpath_route,
}


def _run(route: Route, rig: Rig, scenarios: Sequence[Scenario]) -> list[RouteResult]:
    if getattr(route, "many", False):
        return route(rig, scenarios)
    return [route(rig, s.state, s.p_i_w, s.v_i_w) for s in scenarios]


def run_check(
    rig: Rig,
    scenarios: Sequence[Scenario],
    routes: dict[str, Route] | None = None,
    fd_step: float = FD_STEP,
    seed: int = -1,
) -> CheckReport:
    """Compare every applicable path and route pairwise and against finite differences.

    Args:
        rig: the rig (in its own stabilizer mode).
        scenarios: the scenarios (see :func:`sample_scenarios`).
        routes: name -> route; default :data:`ROUTES`. A route that raises RigError on the
            rig's first scenario (e.g. the closed form on a rig without the note's geometry) is
            skipped and reported.
        fd_step: finite-difference step [s].
        seed: recorded in the report.

    Returns:
        A :class:`CheckReport`.
    """
    routes = dict(ROUTES if routes is None else routes)
    if not scenarios:
        raise InvalidInputError("scenarios", "at least one scenario")
    skipped: dict[str, str] = {}
    results: dict[str, list[RouteResult]] = {}
    for name, route in routes.items():
        try:
            _run(route, rig, scenarios[:1])
        except RigError as exc:
            skipped[name] = str(exc)
            continue
        results[name] = _run(route, rig, scenarios)
    names = list(results)
    results["finite_diff"] = [finite_difference_route(rig, s.state, s.p_i_w, s.v_i_w, fd_step)
                              for s in scenarios]
    rows: dict[tuple[str, str, str], ComparisonRow] = {}
    for qty, (_, is_rate) in QUANTITIES.items():
        for a, b in itertools.combinations(names, 2):
            rows[(qty, a, b)] = ComparisonRow(qty, a, b, TOL_ROUTES)
        if is_rate:
            for a in names:
                rows[(qty, a, "finite_diff")] = ComparisonRow(qty, a, "finite_diff", TOL_FD)
    remark1: float | None = None
    for (qty, a, b), row in list(rows.items()):
        ra, rb = results[a], results[b]
        if getattr(ra[0], qty) is None or getattr(rb[0], qty) is None:
            del rows[(qty, a, b)]  # a path that does not compute this quantity
            continue
        for i in range(len(scenarios)):
            row.update(i, getattr(ra[i], qty), getattr(rb[i], qty))
    for res in results.values():
        for r in res:
            if r.remark1_residual is not None:
                remark1 = max(remark1 or 0.0, r.remark1_residual)
    return CheckReport(
        samples=len(scenarios), seed=seed, routes=names, skipped_routes=skipped,
        rows=list(rows.values()), remark1_worst=remark1, mode=rig.settings.stabilizer_mode,
    )
