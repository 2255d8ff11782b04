"""One comparison for every route to the camera's motion and the point's camera-frame velocity.

A *route* is a function ``(rig, state, p_i_w, v_i_w) -> RouteResult`` computing the same
quantities another way. Routes are registered in :data:`ROUTES`; :func:`run_check` runs all that
apply to the rig, compares every pair, and compares each against central finite differences of
the poses along the exact motion (:func:`finite_difference_route`). Later routes (the adjoint
composition, the batch path) join by adding themselves to :data:`ROUTES`.

Tolerances (a difference passes when ``|a - b|_inf <= tol * max(1, |b|_inf)``, i.e. absolute
below unit magnitude and relative above it):

* route vs route: :data:`TOL_ROUTES` = 1e-12;
* route vs finite differences: :data:`TOL_FD` = 1e-7;
* Remark 1's skew-symmetry residual of the bracket matrix: :data:`TOL_REMARK1` = 1e-12.

The random states of :func:`sample_scenarios` are documented there.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from ..configuration.stabilizer import levelling_margin
from ..errors import InvalidInputError, RigError
from ..motion.kinematics import camera_motion, frame_pose
from ..motion.points import point_position, point_velocity
from ..scenario import Scenario
from ..state import State, StateBatch
from . import derivation
from .composition import composed_motion

if TYPE_CHECKING:
    from ..model.rig import NoteGeometry, Rig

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
    "closed_form_route",
    "finite_difference_route",
    "pinocchio_route",
    "run_check",
    "sample_scenarios",
]

TOL_ROUTES = 1e-12
TOL_FD = 1e-7
TOL_REMARK1 = 1e-12
#: Step [s] of the 5-point central difference. Truncation error is O(h^4), round-off about
#: 1e-16 |f| / h; at 1e-4 both stay below 1e-10 (scaled) on the states of sample_scenarios,
#: measured: 1e-3 fails (the stabilizer's yaw rate near 80 deg pitch has large higher
#: derivatives), 3e-4 gives 6e-9, 1e-4 gives 9e-11, 3e-5 gives 3e-10 (round-off takes over).
FD_STEP = 1e-4

#: quantity -> (description with frame and unit, True if it is a time derivative).
QUANTITIES = {
    "R_wc": ("camera attitude R_WC (C to W)", False),
    "p_c_w": ("camera position in W [m]", False),
    "omega_s_w": ("stabilizer angular velocity in W [rad/s]", True),
    "omega_c_w": ("camera angular velocity in W [rad/s]", True),
    "v_c_w": ("velocity of C's origin in W [m/s]", True),
    "p_i_c": ("point in C [m]", False),
    "pdot_i_c": ("point velocity relative to C, in C [m/s]", True),
}


@dataclass(frozen=True, eq=False)
class RouteResult:
    """What one route computes at one scenario (all in the frames named by the field names)."""

    R_wc: np.ndarray
    p_c_w: np.ndarray
    omega_s_w: np.ndarray
    omega_c_w: np.ndarray
    v_c_w: np.ndarray
    p_i_c: np.ndarray
    pdot_i_c: np.ndarray
    remark1_residual: float | None = None


Route = Callable[["Rig", State, np.ndarray, np.ndarray], RouteResult]


def _from_motion(m: Any, p_i_w: np.ndarray, v_i_w: np.ndarray) -> RouteResult:
    """A RouteResult from anything with ``camera`` and ``stabilizer`` FrameMotions."""
    return RouteResult(
        R_wc=m.camera.R_wf,
        p_c_w=m.camera.p_f_w,
        omega_s_w=m.stabilizer.omega_f_w,
        omega_c_w=m.camera.omega_f_w,
        v_c_w=m.camera.v_f_w,
        p_i_c=point_position(m.camera, p_i_w),
        pdot_i_c=point_velocity(m.camera, p_i_w, v_i_w),
    )


def pinocchio_route(rig: Rig, state: State, p_i_w: np.ndarray, v_i_w: np.ndarray) -> RouteResult:
    """Pinocchio: stabilizer from the levelling constraint, getFrameVelocity, eq. (18) in C."""
    return _from_motion(camera_motion(rig, state), p_i_w, v_i_w)


def closed_form_route(rig: Rig, state: State, p_i_w: np.ndarray, v_i_w: np.ndarray) -> RouteResult:
    """The note's hand derivation (:mod:`gimbalpin.derivation`), eq. (1)-(18)."""
    h = derivation.derive(state, _note_offset(rig), p_i_w, v_i_w)
    assert h.p_i_c is not None and h.pdot_i_c is not None
    return RouteResult(
        R_wc=h.R_wc, p_c_w=h.p_c_w, omega_s_w=h.omega_s_w, omega_c_w=h.omega_c_w,
        v_c_w=h.v_c_w, p_i_c=h.p_i_c, pdot_i_c=h.pdot_i_c, remark1_residual=h.remark1_residual,
    )


def adjoint_route(rig: Rig, state: State, p_i_w: np.ndarray, v_i_w: np.ndarray) -> RouteResult:
    """The slides' composition: adjoints of FK placements, joint axis twists, no Jacobian."""
    return _from_motion(composed_motion(rig, state), p_i_w, v_i_w)


def _note_offset(rig: Rig) -> NoteGeometry:
    cached = getattr(rig, "_note_geometry", None)
    if cached is None:
        cached = rig.note_geometry()
        rig._note_geometry = cached  # type: ignore[attr-defined]
    return cached


#: name -> route; every route here that applies to the rig takes part in :func:`run_check`.
ROUTES: dict[str, Route] = {
    "pinocchio": pinocchio_route,
    "closed_form": closed_form_route,
    "adjoint": adjoint_route,
}


def advance(state: State, t: float) -> State:
    """The state after ``t`` seconds of the exact motion the state's rates describe.

    Attitude: R_wb(t) = R_wb exp3(t omega_b_b) (constant body rate); position:
    p_b_w + t v_b_w; gimbal angles: alpha + t alpha_dot, beta + t beta_dot. Rates unchanged.
    """
    return State(
        p_b_w=state.p_b_w + t * state.v_b_w,
        R_wb=state.R_wb @ pin.exp3(t * state.omega_b_b),
        v_b_w=state.v_b_w,
        omega_b_b=state.omega_b_b,
        alpha=state.alpha + t * state.alpha_dot,
        beta=state.beta + t * state.beta_dot,
        alpha_dot=state.alpha_dot,
        beta_dot=state.beta_dot,
        lock_yaw=state.lock_yaw,
    )


_SAMPLE_MARGIN = 0.17
_STENCIL = ((-2.0, 1.0 / 12.0), (-1.0, -8.0 / 12.0), (1.0, 8.0 / 12.0), (2.0, -1.0 / 12.0))


def finite_difference_route(
    rig: Rig, state: State, p_i_w: np.ndarray, v_i_w: np.ndarray, h: float = FD_STEP
) -> RouteResult:
    """Velocities by 5-point central differences of poses along the exact motion (:func:`advance`).

    Only poses are evaluated (``framesForwardKinematics`` with the stabilizer angles of eq. (3)):
    no velocity of Pinocchio or of the note enters. omega is read as vee(Rdot R^T), v as
    d/dt p_c_w, and the point velocity as d/dt of p_i_c(t) = R_wc(t)^T (p_i_w + t v_i_w - p_c_w(t)).
    The pose fields of the result are those at t = 0.
    """
    def poses(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        s = advance(state, t)
        cam = frame_pose(rig, s, "camera")
        stab = frame_pose(rig, s, "stabilizer")
        p_i_c = cam.rotation.T @ (p_i_w + t * v_i_w - cam.translation)
        return cam.rotation, cam.translation, stab.rotation, p_i_c

    R0, p0, Rs0, pic0 = poses(0.0)
    dR = np.zeros((3, 3))
    dp = np.zeros(3)
    dRs = np.zeros((3, 3))
    dpic = np.zeros(3)
    for k, w in _STENCIL:
        R, p, Rs, pic = poses(k * h)
        dR += w * R
        dp += w * p
        dRs += w * Rs
        dpic += w * pic
    dR /= h
    dp /= h
    dRs /= h
    dpic /= h
    return RouteResult(
        R_wc=R0, p_c_w=p0,
        omega_s_w=derivation.vee(dRs @ Rs0.T),
        omega_c_w=derivation.vee(dR @ R0.T),
        v_c_w=dp, p_i_c=pic0, pdot_i_c=dpic,
    )


def sample_scenarios(rig: Rig, n: int, seed: int = 0) -> list[Scenario]:
    """Random scenarios, drawn with ``numpy.random.default_rng(seed)`` (reproducible).

    Distribution (all uniform, independent):

    * body position: x, y in [-50, 50] m, z in [0, 120] m;
    * attitude: roll in [-pi, pi], pitch in [-80, 80] deg (10 deg away from the stabilizer's
      singularity), yaw in [-pi, pi]; on rigs whose stabilizer has another singular set (pitch
      joint outermost: roll at +-90 deg), attitudes with
      :func:`~gimbalpin.stabilizer.levelling_margin` below 0.17 (= cos 80 deg, the same
      distance) are drawn again;
    * body velocity in W: each component in [-15, 15] m/s; body rates in B: [-3, 3] rad/s;
    * gimbal yaw and pitch within the rig's URDF limits (1e-3 rad inside them, so that the
      finite-difference steps stay inside too); their rates in [-2, 2] rad/s;
    * point: body position + d u, u uniform on the unit sphere, d in [1, 100] m;
    * point velocity: zero for even-numbered samples (the note's static point), else each
      component in [-10, 10] m/s.
    """
    if n < 1:
        raise InvalidInputError("samples", "a positive number of samples", str(n))
    rng = np.random.default_rng(seed)
    yaw_j, pitch_j = rig.joints["gimbal_yaw"], rig.joints["gimbal_pitch"]
    lo = np.array([yaw_j.lower, pitch_j.lower])
    hi = np.array([yaw_j.upper, pitch_j.upper])
    lo = np.where(np.isfinite(lo) & (lo > -1e3), lo + 1e-3, -math.pi)
    hi = np.where(np.isfinite(hi) & (hi < 1e3), hi - 1e-3, math.pi)
    pos = np.column_stack([rng.uniform(-50, 50, (n, 2)), rng.uniform(0, 120, n)])
    rpy = np.column_stack([
        rng.uniform(-math.pi, math.pi, n),
        rng.uniform(-math.radians(80), math.radians(80), n),
        rng.uniform(-math.pi, math.pi, n),
    ])
    vel = rng.uniform(-15, 15, (n, 3))
    omega = rng.uniform(-3, 3, (n, 3))
    gimbal = rng.uniform(lo, hi, (n, 2))
    gimbal_rates = rng.uniform(-2, 2, (n, 2))
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    d = rng.uniform(1, 100, (n, 1))
    v_i = rng.uniform(-10, 10, (n, 3))
    v_i[0::2] = 0.0
    R = np.array([pin.rpy.rpyToMatrix(*a) for a in rpy])
    for _ in range(100):  # rejection: stay as far from any stabilizer flip as the pitch cap
        bad = [i for i in range(n) if levelling_margin(rig, R[i]) < _SAMPLE_MARGIN]
        if not bad:
            break
        for i in bad:
            R[i] = pin.rpy.rpyToMatrix(rng.uniform(-math.pi, math.pi),
                                       rng.uniform(-math.radians(80), math.radians(80)),
                                       rng.uniform(-math.pi, math.pi))
    else:  # pragma: no cover - a rig that is almost never levelled
        raise RigError("cannot draw attitudes this rig's stabilizer levels with a margin")
    batch = StateBatch(pos, R, vel, omega, gimbal[:, 0], gimbal[:, 1],
                       gimbal_rates[:, 0], gimbal_rates[:, 1])
    p_i = pos + d * u
    return [Scenario(batch[i], p_i[i], v_i[i]) for i in range(n)]


@dataclass
class ComparisonRow:
    """The worst difference of one quantity between two routes over all scenarios."""

    quantity: str
    a: str
    b: str
    tolerance: float
    worst_abs: float = 0.0
    worst_rel: float = 0.0
    worst_scaled: float = 0.0
    worst_index: int = -1

    @property
    def passed(self) -> bool:
        """True when every scenario's difference is within tolerance."""
        return self.worst_scaled <= self.tolerance

    def update(self, index: int, a: np.ndarray, b: np.ndarray) -> None:
        """Fold one scenario's values into the row (b is the reference)."""
        diff = float(np.max(np.abs(np.asarray(a) - np.asarray(b))))
        mag = float(np.max(np.abs(b)))
        rel = diff / mag if mag > 0 else (0.0 if diff == 0 else math.inf)
        scaled = diff / max(1.0, mag)
        self.worst_abs = max(self.worst_abs, diff)
        self.worst_rel = max(self.worst_rel, rel)
        if scaled > self.worst_scaled or self.worst_index < 0:
            self.worst_scaled = max(self.worst_scaled, scaled)
            self.worst_index = index

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "quantity": self.quantity, "a": self.a, "b": self.b, "tolerance": self.tolerance,
            "worst_abs": self.worst_abs, "worst_rel": self.worst_rel,
            "worst_scaled": self.worst_scaled, "worst_index": self.worst_index,
            "passed": self.passed,
        }


@dataclass
class CheckReport:
    """The result of :func:`run_check`."""

    samples: int
    seed: int
    routes: list[str]
    skipped_routes: dict[str, str]
    rows: list[ComparisonRow] = field(default_factory=list)
    remark1_worst: float | None = None

    @property
    def passed(self) -> bool:
        """True when every comparison and the Remark-1 residual are within tolerance."""
        ok = all(r.passed for r in self.rows)
        if self.remark1_worst is not None:
            ok = ok and self.remark1_worst <= TOL_REMARK1
        return ok

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "samples": self.samples, "seed": self.seed, "routes": self.routes,
            "skipped_routes": self.skipped_routes,
            "comparisons": [r.to_dict() for r in self.rows],
            "remark1_residual": {"worst": self.remark1_worst, "tolerance": TOL_REMARK1,
                                 "passed": self.remark1_worst is None
                                 or self.remark1_worst <= TOL_REMARK1},
            "passed": self.passed,
        }

    def format_table(self) -> str:
        """A table for a terminal."""
        head = f"{'quantity':<10} {'comparison':<38} {'worst abs':>10} {'worst rel':>10} " \
               f"{'tolerance':>9}  ok"
        lines = [head, "-" * len(head)]
        for r in self.rows:
            lines.append(
                f"{r.quantity:<10} {r.a + ' vs ' + r.b:<38} {r.worst_abs:>10.2e} "
                f"{r.worst_rel:>10.2e} {r.tolerance:>9.0e}  {'ok' if r.passed else 'FAIL'}"
            )
        if self.remark1_worst is not None:
            ok = self.remark1_worst <= TOL_REMARK1
            lines.append(
                f"{'Remark 1':<10} {'closed_form bracket: max|A + A^T|':<38} "
                f"{self.remark1_worst:>10.2e} {'':>10} {TOL_REMARK1:>9.0e}  "
                f"{'ok' if ok else 'FAIL'}"
            )
        for name, why in self.skipped_routes.items():
            lines.append(f"route {name!r} skipped: {why}")
        lines.append(
            "tolerance: |a - b|_inf <= tol * max(1, |b|_inf); 'worst rel' = |a - b| / |b|"
        )
        return "\n".join(lines)


def run_check(
    rig: Rig,
    scenarios: Sequence[Scenario],
    routes: dict[str, Route] | None = None,
    fd_step: float = FD_STEP,
    seed: int = -1,
) -> CheckReport:
    """Compare every applicable route pairwise and against finite differences.

    Args:
        rig: the rig.
        scenarios: the scenarios (see :func:`sample_scenarios`).
        routes: name -> route; default :data:`ROUTES`. A route that raises RigError on the rig
            (e.g. the closed form on a rig without the note's geometry) is skipped and reported.
        fd_step: finite-difference step [s].
        seed: recorded in the report.

    Returns:
        A :class:`CheckReport`.
    """
    routes = dict(ROUTES if routes is None else routes)
    skipped: dict[str, str] = {}
    active: dict[str, Route] = {}
    if not scenarios:
        raise InvalidInputError("scenarios", "at least one scenario")
    first = scenarios[0]
    for name, route in routes.items():
        try:
            route(rig, first.state, first.p_i_w, first.v_i_w)
        except RigError as exc:
            skipped[name] = str(exc)
        else:
            active[name] = route
    names = list(active)
    rows: dict[tuple[str, str, str], ComparisonRow] = {}
    for qty, (_, is_rate) in QUANTITIES.items():
        for a, b in itertools.combinations(names, 2):
            rows[(qty, a, b)] = ComparisonRow(qty, a, b, TOL_ROUTES)
        if is_rate:
            for a in names:
                rows[(qty, a, "finite_diff")] = ComparisonRow(qty, a, "finite_diff", TOL_FD)
    remark1: float | None = None
    for i, sc in enumerate(scenarios):
        results = {n: r(rig, sc.state, sc.p_i_w, sc.v_i_w) for n, r in active.items()}
        results["finite_diff"] = finite_difference_route(rig, sc.state, sc.p_i_w, sc.v_i_w,
                                                         fd_step)
        for (qty, a, b), row in rows.items():
            row.update(i, getattr(results[a], qty), getattr(results[b], qty))
        for res in results.values():
            if res.remark1_residual is not None:
                remark1 = max(remark1 or 0.0, res.remark1_residual)
    return CheckReport(
        samples=len(scenarios), seed=seed, routes=names, skipped_routes=skipped,
        rows=list(rows.values()), remark1_worst=remark1,
    )
