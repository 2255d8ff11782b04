"""The jets (gimbalpin.uncertainty.jet, jet_rules) against closed-form derivatives: every
numpy function and operator they support, with scalars and arrays on either side and
broadcast, nested (a time direction over the input directions: second derivatives), the
array functions, comparisons, setitem; within 1e-12 of the largest derivative compared. And
the configuration core run on jets against central differences of the core on floats (2-axis
follow and lock, a 3-axis head)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from gimbalpin.numerics import SCALAR
from gimbalpin.routes.check import sample_scenarios
from gimbalpin.uncertainty.jet import INPUTS, TIME, Jet, base, constant, derivatives, seed, value
from gimbalpin.uncertainty.jet_rules import JET
from head3_rigs import HEAD_RIGS
from rigs import mode_rig

#: Jets against closed forms: the derivatives are the formulas', to rounding.
TOL = 1e-12


def close(got, want, tol=TOL, what=""):
    """|got - want|_inf <= tol * |want|_inf (1 where want is zero)."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape, f"{what}: shape {got.shape} != {want.shape}"
    scale = float(np.max(np.abs(want))) if want.size else 0.0
    diff = float(np.max(np.abs(got - want))) if got.size else 0.0
    assert diff <= tol * (scale if scale > 0 else 1.0), f"{what}: {diff:.3e} (scale {scale:.3g})"


X = np.array([0.3, -0.7, 1.2, 0.45])


def xs():
    """x (4,) as jets of its own 4 directions: d x_i / d dir_j = delta_ij."""
    return seed(X, 0, 4)


# ------------------------------------------------------------------ unary functions

UNARY = [  # (numpy function, derivative in closed form, the values it is taken at)
    (np.sqrt, lambda v: 1.0 / (2.0 * np.sqrt(v)), np.abs(X) + 0.1),
    (np.sin, np.cos, X),
    (np.cos, lambda v: -np.sin(v), X),
    (np.tan, lambda v: 1.0 + np.tan(v) ** 2, X),
    (np.exp, np.exp, X),
    (np.log, lambda v: 1.0 / v, np.abs(X) + 0.1),
    (np.arctan, lambda v: 1.0 / (1.0 + v * v), X),
    (np.arcsin, lambda v: 1.0 / np.sqrt((1.0 - v) * (1.0 + v)), X / 2),
    (np.arccos, lambda v: -1.0 / np.sqrt((1.0 - v) * (1.0 + v)), X / 2),
    (np.square, lambda v: 2.0 * v, X),
    (np.absolute, np.sign, X),
    (np.negative, lambda v: -np.ones_like(v), X),
    (np.positive, np.ones_like, X),
]


@pytest.mark.parametrize("f, df, at", UNARY, ids=[u[0].__name__ for u in UNARY])
def test_unary_functions(f, df, at):
    j = f(seed(at, 0, 4))
    close(j.val, f(at), what="value")
    close(j.der, np.diag(df(at)), what=f"d {f.__name__}")
    one = f(seed(at[1], 1, 3))  # a 0-d jet: the same derivative, in its own direction
    close(one.der, [0.0, df(at[1]), 0.0], what=f"0-d {f.__name__}")
    assert np.ndim(one.val) == 0 and one.ndim == 0 and one.shape == () and one.k == 3


def test_the_cores_numerics_on_floats_give_floats():
    for name in ("sqrt", "cos", "sin", "abs"):
        got = getattr(JET, name)(0.25)
        assert got == getattr(np, name)(0.25) and not isinstance(got, Jet)
    got = JET.atan2(0.3, -0.2)
    assert got == np.arctan2(0.3, -0.2) and not isinstance(got, Jet)
    assert JET.where(True, 1.0, 2.0) == 1.0 and JET.clip(5.0, 0.0, 1.0) == 1.0


# ------------------------------------------------------------------ arithmetic


def test_arithmetic_between_jets_and_with_constants_on_either_side():
    x, c = xs(), np.array([1.5, -2.0, 0.25, 3.0])
    y = x[::-1] + 2.0  # y_i = X_{3-i} + 2: d y_i / d dir_j = [j == 3 - i]
    ex, ey, xv, yv = np.eye(4), np.eye(4)[::-1], X, X[::-1] + 2.0
    cases = {
        "x + y": (x + y, xv + yv, ex + ey), "x - y": (x - y, xv - yv, ex - ey),
        "x * y": (x * y, xv * yv, ex * yv[:, None] + ey * xv[:, None]),
        "x / y": (x / y, xv / yv, ex / yv[:, None] - ey * (xv / yv**2)[:, None]),
        "x + c": (x + c, xv + c, ex), "c + x": (c + x, c + xv, ex),
        "x - c": (x - c, xv - c, ex), "c - x": (c - x, c - xv, -ex),
        "x * c": (x * c, xv * c, ex * c[:, None]), "c * x": (c * x, c * xv, ex * c[:, None]),
        "x / c": (x / c, xv / c, ex / c[:, None]),
        "c / x": (c / x, c / xv, -ex * (c / xv**2)[:, None]),
        "x + 2": (x + 2.0, xv + 2.0, ex), "2 - x": (2.0 - x, 2.0 - xv, -ex),
        "3 * x": (3 * x, 3 * xv, 3 * ex), "x / 4": (x / 4.0, xv / 4.0, ex / 4.0),
        "2 / x": (2.0 / x, 2.0 / xv, -ex * (2.0 / xv**2)[:, None]),
        "-x": (-x, -xv, -ex), "+x": (+x, xv, ex),
        "x ** 3": (x**3, xv**3, ex * (3 * xv**2)[:, None]),
        "|x| ** 0.5": (np.abs(x) ** 0.5, np.abs(xv) ** 0.5,
                     ex * (np.sign(xv) * 0.5 / np.sqrt(np.abs(xv)))[:, None]),
    }
    for name, (j, v, d) in cases.items():
        assert isinstance(j, Jet) and j.tag == INPUTS, name
        close(j.val, v, what=f"{name} value")
        close(j.der, d, what=f"{name} der")
    for name, (j, v, d) in {"np.add": (np.add(c, x), c + xv, ex),
                            "np.subtract": (np.subtract(c, x), c - xv, -ex),
                            "np.multiply": (np.multiply(c, x), c * xv, ex * c[:, None]),
                            "np.divide": (np.divide(x, y), xv / yv,
                                          ex / yv[:, None] - ey * (xv / yv**2)[:, None])}.items():
        close(j.val, v, what=name)
        close(j.der, d, what=name)


def test_broadcasting_between_shapes_and_a_0d_jet():
    a = seed([0.5, 2.0, -1.0], 0, 5)  # (3,): directions 0-2
    b = seed([[1.5], [-0.25]], 3, 5)  # (2, 1): directions 3-4
    p = a * b  # (2, 3): p_ij = a_j b_i
    assert p.shape == (2, 3) and p.der.shape == (2, 3, 5)
    want = np.zeros((2, 3, 5))
    for i in range(2):
        for j in range(3):
            want[i, j, j] = b.val[i, 0]
            want[i, j, 3 + i] = a.val[j]
    close(p.der, want, what="a * b")
    s = seed(0.7, 4, 5)  # a 0-d jet times a (3,) jet and a (2, 3) constant
    close((s * a).der, np.column_stack([np.diag([0.7] * 3), np.zeros((3, 1)), a.val]),
          what="0-d * (3,)")
    m = np.arange(6.0).reshape(2, 3) - 2.0
    q = m + s
    assert q.shape == (2, 3)
    close(q.der, np.broadcast_to([0, 0, 0, 0, 1.0], (2, 3, 5)), what="(2, 3) + 0-d")
    r = m / s
    close(r.der[..., 4], -m / 0.49, what="(2, 3) / 0-d")
    t = a[None, :] - b  # (1, 3) - (2, 1)
    close(t.der[1, 2], [0, 0, 1, 0, -1], what="a - b")


def test_refusals_and_float():
    x = seed(0.5, 0, 1)
    with pytest.raises(TypeError, match="drop its derivatives"):
        float(x)
    with pytest.raises(TypeError, match="constant exponent"):
        x ** x
    with pytest.raises(TypeError, match="not differentiated"):
        2.0 ** x
    assert value(x) == 0.5 and np.array_equal(derivatives(x, 1), [1.0])
    assert np.array_equal(derivatives(3.0, 2), [0.0, 0.0]) and value(3.0) == 3.0


# ------------------------------------------------------------------ two arguments


def test_arctan2_hypot_maximum_minimum():
    y, x = seed([0.3, -1.2, 0.8], 0, 6), seed([-0.9, 0.4, 0.8], 3, 6)
    yv, xv = y.val, x.val
    r2 = xv**2 + yv**2
    a = np.arctan2(y, x)
    close(a.val, np.arctan2(yv, xv))
    close(a.der, np.hstack([np.diag(xv / r2), np.diag(-yv / r2)]), what="atan2")
    h = np.hypot(y, x)
    close(h.der, np.hstack([np.diag(yv / np.sqrt(r2)), np.diag(xv / np.sqrt(r2))]), what="hypot")
    close(np.arctan2(y, 2.0).der, np.hstack([np.diag(2.0 / (4 + yv**2)), np.zeros((3, 3))]),
          what="atan2 of a constant x")
    close(np.arctan2(0.5, x).der, np.hstack([np.zeros((3, 3)),
                                             np.diag(-0.5 / (xv**2 + 0.25))]),
          what="atan2 of a constant y")
    close(JET.atan2(y, x).der, a.der, what="the core's atan2")
    hi, lo = np.maximum(y, x), np.minimum(y, x)
    close(hi.val, np.maximum(yv, xv))
    pick = yv >= xv
    eye = np.eye(3)
    close(hi.der, np.hstack([eye * pick[:, None], eye * ~pick[:, None]]), what="maximum")
    close(lo.der, np.hstack([eye * (yv <= xv)[:, None], eye * ~(yv <= xv)[:, None]]),
          what="minimum")
    close(np.maximum(y, 0.0).der, np.hstack([eye * (yv >= 0)[:, None], np.zeros((3, 3))]),
          what="maximum with a constant")


# ------------------------------------------------------------------ nested: second derivatives


def test_nested_time_over_inputs_gives_second_derivatives():
    """f(x + t v) with x the inputs (INPUTS) and t the time (TIME, inside): the TIME der is
    f'(x) v, and its INPUTS der is f''(x) v (+ f'(x) dv/dx where v depends on x)."""
    x = seed([0.4, -0.3], 0, 2)
    v = np.array([0.7, 1.3])
    tx = Jet(x, constant(v, 2)[..., None], TIME)  # x moving at v: der (2, 1) of INPUTS jets
    f = np.sin(tx[0]) * np.exp(tx[1]) / (1.0 + tx[0] * tx[0])
    a, b = 0.4, -0.3
    g = math.sin(a) * math.exp(b) / (1 + a * a)
    ga = (math.cos(a) / (1 + a * a) - 2 * a * math.sin(a) / (1 + a * a) ** 2) * math.exp(b)
    gb = g
    n = 1 + a * a
    gaa = math.exp(b) * (-math.sin(a) / n - 2 * a * math.cos(a) / n**2
                         - (2 * math.sin(a) + 2 * a * math.cos(a)) / n**2
                         + 8 * a * a * math.sin(a) / n**3)
    gab, gbb = ga, g
    assert f.tag == TIME and f.val.tag == INPUTS and f.der.tag == INPUTS
    close(base(f), g, what="value")
    close(f.val.der, [ga, gb], what="first derivatives")
    close(base(f.der), [ga * v[0] + gb * v[1]], what="the time derivative")
    close(f.der.der, [[gaa * v[0] + gab * v[1], gab * v[0] + gbb * v[1]]],
          what="the time derivative's derivatives (second order)")


def test_nested_velocity_depending_on_the_inputs_and_constants_of_either_level():
    """P moving at Pd(x): d/dt (P0 / P2) = (Pd0 P2 - P0 Pd2) / P2^2, and its x derivative."""
    x = seed([2.0, 5.0], 0, 3)
    w = seed(0.5, 2, 3)  # the velocity's own input
    P = np.stack([x[0], x[1] * 0.0 + 1.0, x[1]])
    Pd = np.stack([w * x[1], w * 0.0 + 0.1, w])  # Pd0 = w x1, Pd2 = w
    tp = Jet(P, Pd[..., None], TIME)
    r = tp[0] / tp[2]
    x0, x1, wv = 2.0, 5.0, 0.5
    rate = (wv * x1 * x1 - x0 * wv) / x1**2  # = w (1 - x0 / x1^2)
    close(base(r.der), [rate])
    close(r.der.der, [[-wv / x1**2, 2 * x0 * wv / x1**3, 1 - x0 / x1**2]],
          what="d rate / d(x0, x1, w)")
    k = constant(3.0, 3)  # an INPUTS constant times the TIME jet: a constant of time
    s = k * r
    assert s.tag == TIME
    close(base(s.der), [3.0 * rate])
    s2 = r * x[0]  # an INPUTS jet times the TIME jet: a constant of time, not of the inputs
    assert s2.tag == TIME and s2.val.tag == INPUTS
    close(s2.val.der, [2 * x0 / x1, -x0 * x0 / x1**2, 0.0], what="d (x0 / x1) x0")
    close(s2.der.der, [[wv - 2 * wv * x0 / x1**2, 2 * wv * x0 * x0 / x1**3,
                        x0 - x0 * x0 / x1**2]], what="d (rate x0)")


# ------------------------------------------------------------------ array functions


def test_where_stack_concatenate_column_stack_sum_matmul():
    x = xs()
    e = np.eye(4)
    w = np.where(X > 0, x * 2.0, 5.0)
    close(w.val, np.where(X > 0, 2 * X, 5.0))
    close(w.der, e * np.where(X > 0, 2.0, 0.0)[:, None], what="where")
    w2 = np.where(X > 0, 1.0, x)
    close(w2.der, e * (X <= 0)[:, None], what="where, a constant first")
    s = np.stack([x[0], x[2], 7.0])
    close(s.val, [X[0], X[2], 7.0])
    close(s.der, [e[0], e[2], np.zeros(4)], what="stack")
    s1 = np.stack([x[:2], x[2:]], axis=1)  # (2, 2)
    close(s1.der, np.stack([e[:2], e[2:]], axis=1), what="stack on axis 1")
    c = np.concatenate([x[:2], np.array([9.0]), x[3:]])
    close(c.der, [e[0], e[1], np.zeros(4), e[3]], what="concatenate")
    cs = np.column_stack([x[:2], x[2:], np.ones(2)])
    close(cs.val, np.column_stack([X[:2], X[2:], np.ones(2)]))
    close(cs.der[:, 1], e[2:], what="column_stack")
    close(cs.der[:, 2], np.zeros((2, 4)), what="column_stack's constant")
    close(np.sum(x).der, np.ones(4), what="sum")
    A = seed(np.arange(6.0).reshape(2, 3) / 7.0, 0, 6)  # dA_ij / d dir_(3i + j) = 1
    b = np.array([0.5, -1.0, 2.0])
    Ab = A @ b
    close(Ab.val, A.val @ b)
    want = np.zeros((2, 6))
    want[0, :3], want[1, 3:] = b, b
    close(Ab.der, want, what="matmul (2, 3) @ (3,)")
    y = seed([1.0, 2.0, 3.0], 0, 3)
    My = np.array([[1.0, 2.0, 3.0], [0.0, -1.0, 4.0]]) @ y
    close(My.der, [[1.0, 2.0, 3.0], [0.0, -1.0, 4.0]], what="constant @ jet")
    Bv = np.array([[1.0, 0.5, -0.2], [0.3, 2.0, 0.1], [-1.0, 0.4, 0.7]])
    B = seed(Bv, 0, 9)  # (3, 3) @ (3, 3) of jets: dC = E_ab B + B E_ab along entry (a, b)
    C = B @ B
    close(C.val, Bv @ Bv)
    E = np.eye(9).reshape(3, 3, 9)
    close(C.der, np.stack([E[..., m] @ Bv + Bv @ E[..., m] for m in range(9)], axis=-1),
          what="B @ B")
    close(A.T.der[2, 1], np.eye(6)[5], what="transpose")
    close(np.sum(A, axis=1).der, [[1, 1, 1, 0, 0, 0], [0, 0, 0, 1, 1, 1]], what="sum axis 1")


def test_comparisons_are_on_values_and_indexing_setitem():
    x = xs()
    assert np.array_equal(x < 0.4, X < 0.4) and np.array_equal(x >= seed(X, 0, 4), [True] * 4)
    assert np.array_equal(x == X, [True] * 4) and not np.any(x != X)
    assert np.array_equal(np.less(x, 0.0), X < 0) and np.array_equal(x > x * 0.5, X > X / 2)
    assert bool(seed(2.0, 0, 1)) and not bool(seed(0.0, 0, 1)) and x[1] <= -0.7
    assert np.array_equal(np.isnan(x), [False] * 4) and np.all(np.isfinite(x))
    bad = Jet(np.array([1.0, 2.0]), np.array([[0.0], [np.nan]]))
    assert np.array_equal(np.isfinite(bad), [True, False])  # a NaN derivative is not finite
    assert np.array_equal(np.rint(x * 2.0), np.rint(X * 2.0))
    y = seed(np.zeros(3), 0, 3)
    y[1] = seed(5.0, 2, 3)
    y[2] = 4.0
    close(y.val, [0.0, 5.0, 4.0])
    close(y.der, [[1, 0, 0], [0, 0, 1], [0, 0, 0]], what="setitem")
    with pytest.raises(TypeError):
        hash(x)


# ------------------------------------------------------------------ the core on jets


def _core(solver, head, R, w, g, gr, lock, xp):
    if head:
        return solver.joints(R, w, g[0], g[2], g[1], gr[0], gr[2], gr[1], lock, False, xp,
                             None, "ignore")
    return solver.joints(R, w, g[0], g[1], gr[0], gr[1], lock, xp, None, "ignore")


def _floats(solver, head, st, x):
    """The core on floats at the state perturbed by x (attitude in W, body rate, gimbal)."""
    n = 3 if head else 2
    R = pin.exp3(x[0:3]) @ st.R_wb
    g = [st.gimbal_yaw, st.gimbal_pitch, st.gimbal_roll][:n] + x[6:6 + n]
    gr = [st.gimbal_yaw_rate, st.gimbal_pitch_rate, st.gimbal_roll_rate][:n] + x[6 + n:]
    j = _core(solver, head, R.tolist(), (st.omega_b_b + x[3:6]).tolist(), g.tolist(),
              gr.tolist(), st.lock_yaw, SCALAR)
    return np.array([*j.angles, *j.rates], dtype=float)


HAT = [pin.skew(e) for e in np.eye(3)]


@pytest.mark.parametrize("name", ["follow", "lock", "head3"])
def test_the_core_on_jets_equals_central_differences_of_the_core_on_floats(name):
    rig = HEAD_RIGS["bundled"]("follow") if name == "head3" else mode_rig(name, enforce=False)
    head = rig.head == "3-axis"
    solver = rig.engine.solver
    n = 3 if head else 2
    k = 6 + 2 * n
    for sc in sample_scenarios(rig, 3, seed=4):
        st = sc.state
        R = st.R_wb
        dR = np.stack([HAT[i] @ R for i in range(3)], axis=-1)  # d(exp([d]x) R)/d d_i
        Rj = [[Jet(R[a, b], np.concatenate([dR[a, b], np.zeros(k - 3)])) for b in range(3)]
              for a in range(3)]
        w = seed(st.omega_b_b, 3, k)
        g = seed([st.gimbal_yaw, st.gimbal_pitch, st.gimbal_roll][:n], 6, k)
        gr = seed([st.gimbal_yaw_rate, st.gimbal_pitch_rate, st.gimbal_roll_rate][:n], 6 + n, k)
        j = _core(solver, head, Rj, [w[0], w[1], w[2]], [g[i] for i in range(n)],
                  [gr[i] for i in range(n)], st.lock_yaw, JET)
        out = [*j.angles, *j.rates]
        got = np.array([derivatives(q, k) for q in out])
        close([base(q) for q in out], _floats(solver, head, st, np.zeros(k)), 1e-14,
              what=f"{name} core values")
        h = 1e-6
        want = np.array([(_floats(solver, head, st, h * e) - _floats(solver, head, st, -h * e))
                         / (2 * h) for e in np.eye(k)]).T
        # central differences' own error: h^2 f''' / 6 and rounding 1e-16 / h, ~1e-10 here
        close(got, want, 1e-8, what=f"{name} core Jacobian")
