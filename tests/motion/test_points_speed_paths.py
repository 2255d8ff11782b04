"""Points at copy speed in the default install (issue 16, item 5): every path, tested equal.

The compiled kernels (numba, a default dependency where it has wheels) check finiteness in the
pass that computes the result; the numpy code, the reference and the fallback, checks without
BLAS. Both are tested equal here (1e-14 where the points' kernels fuse a multiply-add, to the
bit for the batch path's kernel, which does not), both name the first bad point the same way,
and numba's on-disk cache is never an error. No timing here: speed is the benchmark's
(``gimbalpin bench``, cases (b) and (g)).
"""

from __future__ import annotations

import importlib.metadata
import os
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest
from packaging.requirements import Requirement

import gimbalpin as gp
from gimbalpin.inputs import as_points, check_finite_points, raise_non_finite_points
from gimbalpin.motion import kernels, points
from gimbalpin.motion.kinematics import FrameMotion

from conftest import assert_close

N = 5000  # 15000 elements: above kernels.MIN_KERNEL_SIZE
HAVE_NUMBA = kernels._load() is not None
needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")
FINITE = "finite numbers (no NaN or infinity)"


@pytest.fixture(params=["numba", "numpy"])
def accel(request):
    if request.param == "numba" and not HAVE_NUMBA:
        pytest.skip("numba is not installed")
    with kernels.using(request.param):
        yield request.param


def both(fn):
    """fn() with the compiled kernels and with the numpy code."""
    with kernels.using("numba"):
        a = fn()
    with kernels.using("numpy"):
        b = fn()
    return a, b


def _calls(m, rows, vel):
    cols, vcols = np.ascontiguousarray(rows.T), np.ascontiguousarray(vel.T)
    return {
        "velocity rows": lambda: gp.point_velocity(m, rows),
        "velocity columns": lambda: gp.point_velocity(m, cols, layout="columns"),
        "velocity F-order rows": lambda: gp.point_velocity(m, np.asfortranarray(rows)),
        "velocity strided rows": lambda: gp.point_velocity(m, rows[::2]),
        "velocity optical": lambda: gp.point_velocity(m, rows, None, "optical"),
        "moving rows": lambda: gp.point_velocity(m, rows, vel),
        "moving columns": lambda: gp.point_velocity(m, cols, vcols, layout="columns"),
        "moving rows, F-order velocities": lambda: gp.point_velocity(m, rows,
                                                                     np.asfortranarray(vel)),
        "one velocity for all": lambda: gp.point_velocity(m, rows, vel[0]),
        "one velocity for all, columns": lambda: gp.point_velocity(m, cols, vel[0],
                                                                   layout="columns"),
        "position rows": lambda: gp.point_position(m, rows),
        "position columns": lambda: gp.point_position(m, cols, "optical", layout="columns"),
    }


@needs_numba
def test_every_one_state_path_equals_the_numpy_reference(rig, generic_state):
    m = gp.camera_motion(rig, generic_state)
    rng = np.random.default_rng(21)
    rows = m.camera.p_f_w + rng.uniform(-60, 60, (2 * N, 3))
    vel = rng.uniform(-4, 4, (2 * N, 3))
    for what, fn in _calls(m, rows, vel).items():
        fast, ref = both(fn)
        assert fast.shape == ref.shape, what
        assert_close(fast, ref, 1e-14, what)


def test_small_calls_run_the_numpy_code_whatever_the_accelerator(rig, generic_state):
    """Below MIN_KERNEL_SIZE no kernel runs: the same bits with either accelerator."""
    m = gp.camera_motion(rig, generic_state)
    rng = np.random.default_rng(3)
    small = kernels.MIN_KERNEL_SIZE // 3 - 1
    for n in (1, 7, small):
        rows = rng.uniform(-9, 9, (n, 3))
        vel = rng.uniform(-1, 1, (n, 3))
        for what, fn in _calls(m, rows, vel).items():
            if HAVE_NUMBA:
                fast, ref = both(fn)
                np.testing.assert_array_equal(fast, ref, err_msg=f"{n} points, {what}")
    one = np.array([1.0, -2.0, 30.0])
    assert gp.point_velocity(m, one).shape == (3,)
    assert_close(gp.point_velocity(m, one), gp.point_velocity(m, one[None])[0], 0, "one point")


@pytest.mark.parametrize("layout", ["rows", "columns"])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_bad_coordinate_names_the_first_bad_point(rig, generic_state, accel, layout, bad):
    m = gp.camera_motion(rig, generic_state)
    rows = np.random.default_rng(4).uniform(-5, 5, (N, 3))
    for where in ((0, 0), (2345, 1), (N - 1, 2)):
        a = rows.copy()
        a[where] = bad
        arr = a if layout == "rows" else np.ascontiguousarray(a.T)
        for fn in (gp.point_velocity, gp.point_position):
            with pytest.raises(gp.InvalidInputError) as err:
                fn(m, arr, layout=layout)
            assert err.value.field == f"point.position[{where[0]}]", (fn, where)
            assert str(err.value).startswith(f"point.position[{where[0]}]: expected {FINITE}")
    # Two bad points: the first point is named, not the first bad number in memory (columns
    # store every x before any z).
    a = rows.copy()
    a[10, 2] = a[20, 0] = bad
    arr = a if layout == "rows" else np.ascontiguousarray(a.T)
    with pytest.raises(gp.InvalidInputError, match=r"point\.position\[10\]"):
        gp.point_velocity(m, arr, layout=layout)


def test_bad_velocities_are_named_after_good_positions(rig, generic_state, accel):
    m = gp.camera_motion(rig, generic_state)
    rng = np.random.default_rng(5)
    rows, vel = rng.uniform(-5, 5, (N, 3)), rng.uniform(-1, 1, (N, 3))
    for layout in ("rows", "columns"):
        v = vel.copy()
        v[777, 1] = np.nan
        pos = rows if layout == "rows" else np.ascontiguousarray(rows.T)
        vv = v if layout == "rows" else np.ascontiguousarray(v.T)
        with pytest.raises(gp.InvalidInputError, match=r"^point\.velocity\[777\]: expected fin"):
            gp.point_velocity(m, pos, vv, layout=layout)
        p = rows.copy()
        p[900, 0] = np.inf
        pp = p if layout == "rows" else np.ascontiguousarray(p.T)
        with pytest.raises(gp.InvalidInputError, match=r"^point\.position\[900\]"):
            gp.point_velocity(m, pp, vv, layout=layout)  # both bad: the positions first
    with pytest.raises(gp.InvalidInputError, match=r"^point\.velocity: expected finite"):
        gp.point_velocity(m, rows, [0.0, np.inf, 0.0])
    with pytest.raises(gp.InvalidInputError, match=r"^point\.position: expected finite"):
        gp.point_velocity(m, [1.0, np.nan, 2.0])


def test_the_check_does_not_depend_on_the_motion(accel):
    """A frame at rest (M = 0): 0 * inf is NaN, but the check reads the inputs, not results."""
    still = FrameMotion("still", np.eye(3), np.zeros(3), np.zeros(6), np.zeros(6), np.zeros(6))
    pts = np.ones((N, 3))
    pts[4000, 2] = np.inf
    with pytest.raises(gp.InvalidInputError, match=r"point\.position\[4000\]"):
        gp.point_velocity(still, pts)
    pts[4000, 2] = 1e308  # finite, however large: accepted (the result may overflow)
    assert gp.point_velocity(still, pts).shape == (N, 3)
    assert np.isfinite(gp.point_position(still, pts)).all()


def test_huge_finite_numbers_are_not_refused(rig, generic_state, accel):
    """The numpy check sums the coordinates; a sum that overflows is looked at element-wise."""
    m = gp.camera_motion(rig, generic_state)
    pts = np.full((N, 3), 1.0e308)
    pts[::2] *= -1
    with np.errstate(over="ignore", invalid="ignore"):
        assert gp.point_position(m, pts).shape == (N, 3)
    assert as_points(pts, "x")[0] is pts  # the validator: no copy, no refusal
    check_finite_points(np.full((3, 3), 1e308), "x")
    assert raise_non_finite_points(pts, "x") is None  # a pass that said no by mistake: no error


@needs_numba
def test_the_compiled_pass_is_the_only_check(rig, generic_state, monkeypatch):
    """With the kernels no separate pass (no BLAS, no numpy reduction) checks the points."""
    m = gp.camera_motion(rig, generic_state)
    rows = np.random.default_rng(6).uniform(-5, 5, (N, 3))

    def refuse(*args, **kwargs):
        raise AssertionError("a separate finiteness pass ran")

    monkeypatch.setattr(points, "check_finite_points", refuse)
    with kernels.using("numba"):
        gp.point_velocity(m, rows)
        gp.point_velocity(m, np.ascontiguousarray(rows.T), layout="columns")
        gp.point_velocity(m, rows, rows)
        gp.point_position(m, rows)
    with kernels.using("numpy"), pytest.raises(AssertionError, match="separate"):
        gp.point_velocity(m, rows)


@needs_numba
def test_the_batch_kernel_equals_the_numpy_code_to_the_bit(rig, scenarios):
    states = [s.state for s in scenarios[:900]]
    batch = gp.batch_motion(rig, gp.StateBatch.from_states(states))
    n = len(states)
    assert 3 * n >= kernels.MIN_KERNEL_SIZE
    rng = np.random.default_rng(7)
    P = np.array([s.p_i_w for s in scenarios[:900]])
    V = rng.uniform(-3, 3, (n, 3))
    calls = {
        "velocity": lambda: gp.point_velocity(batch, P),
        "columns": lambda: gp.point_velocity(batch, P.T.copy(), V.T.copy(), layout="columns"),
        "moving": lambda: gp.point_velocity(batch, P, V, "optical"),
        "one point for all": lambda: gp.point_velocity(batch, P[0], V),
        "one velocity for all": lambda: gp.point_velocity(batch, P, V[0]),
        "position": lambda: gp.point_position(batch, P),
        "position columns": lambda: gp.point_position(batch, P.T.copy(), layout="columns"),
    }
    for what, fn in calls.items():
        fast, ref = both(fn)
        assert fast.shape == ref.shape and fast.flags.c_contiguous == ref.flags.c_contiguous
        np.testing.assert_array_equal(fast, ref, err_msg=what)
    for k in (0, 450, 899):
        one = gp.camera_motion(rig, states[k])
        assert_close(calls["moving"]()[k], gp.point_velocity(one, P[k], V[k], "optical"),
                     1e-12, "batch vs one state")


def test_a_bad_point_of_a_batch_names_its_state(rig, scenarios, accel):
    states = [s.state for s in scenarios[:900]]
    batch = gp.batch_motion(rig, gp.StateBatch.from_states(states))
    P = np.array([s.p_i_w for s in scenarios[:900]])
    P[612, 1] = np.nan
    with pytest.raises(gp.InvalidInputError, match=r"^point\.position\[612\]: expected fin"):
        gp.point_velocity(batch, P)
    with pytest.raises(gp.InvalidInputError, match=r"^point\.position\[612\]"):
        gp.point_position(batch, P.T.copy(), layout="columns")
    V = np.zeros((900, 3))
    V[5, 0] = -np.inf
    with pytest.raises(gp.InvalidInputError, match=r"^point\.velocity\[5\]"):
        gp.point_velocity(batch, P[0], V)
    with pytest.raises(gp.InvalidInputError, match=r"^point\.position: expected finite"):
        gp.point_velocity(batch, [np.nan, 0.0, 0.0])


def _run(code: str, env: dict[str, str] | None = None) -> str:
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                         text=True, env={**os.environ, **(env or {})}, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


COMPUTE = """
    import sys
    import numpy as np
    import gimbalpin as gp
    from gimbalpin.motion import kernels
    m = gp.camera_motion(gp.Rig.default(), gp.State.from_rpy([1, 2, 30], [0.1, 0.2, 0.3],
                         angular_velocity=[0.3, -0.2, 0.5], gimbal_pitch=0.4))
    pts = np.random.default_rng(0).uniform(-50, 50, (10_000, 3))
    fast = gp.point_velocity(m, pts)
    with kernels.using("numpy"):
        ref = gp.point_velocity(m, pts)
    assert np.max(np.abs(fast - ref)) < 1e-12
    K = kernels._load()
    print(K is not None and K.rows.cached)
"""


def test_small_calls_do_not_import_numba():
    code = """
        import sys
        import numpy as np
        import gimbalpin as gp
        m = gp.camera_motion(gp.Rig.default(), gp.State.from_rpy([0, 0, 30], [0, 0, 0]))
        gp.point_velocity(m, np.ones((100, 3)))
        before = "numba" in sys.modules
        gp.point_velocity(m, np.ones((10_000, 3)))
        print(before, "numba" in sys.modules)
    """
    assert _run(code) == f"False {HAVE_NUMBA}"


@needs_numba
@pytest.mark.slow
def test_no_usable_cache_directory_compiles_in_memory(tmp_path):
    """numba raises where no cache directory is usable; gimbalpin compiles in memory."""
    blocked = tmp_path / "a-file"
    blocked.write_text("not a directory")
    env = {"NUMBA_CACHE_DIR": str(blocked / "cache"),  # cannot be created, even by root
           "NUMBA_CACHE_LOCATOR_CLASSES": "UserProvidedCacheLocator"}  # and no other place
    import numba.core.config as config

    expected = "False" if hasattr(config, "CACHE_LOCATOR_CLASSES") else None
    got = _run(COMPUTE, env)
    assert expected is None or got == expected


@needs_numba
@pytest.mark.slow
def test_a_missing_or_corrupt_cache_is_not_an_error(tmp_path):
    cache = tmp_path / "new" / "numba-cache"  # missing: numba creates it
    env = {"NUMBA_CACHE_DIR": str(cache)}
    assert _run(COMPUTE, env) == "True"
    index = list(cache.rglob("*.nbi"))
    assert index, "nothing was cached"
    for path in index:
        path.write_bytes(b"not a pickle")
    assert _run(COMPUTE, env) == "False"  # read back failed: compiled in memory, same result


def test_numba_is_a_default_dependency_where_it_has_wheels():
    pyproject = Path(__file__).resolve().parents[2] / "pyproject.toml"
    if not pyproject.exists():
        pytest.skip("not a source tree")
    project = tomllib.loads(pyproject.read_text())["project"]
    (req,) = [Requirement(r) for r in project["dependencies"] if r.startswith("numba")]
    wheels = [("linux", "x86_64"), ("linux", "aarch64"), ("win32", "AMD64"),
              ("darwin", "arm64")]
    none = [("darwin", "x86_64"), ("linux", "ppc64le"), ("linux", "armv7l"), ("win32", "x86")]
    env = {"implementation_name": "cpython", "python_version": "3.12"}
    for platform, machine in wheels + none:
        expected = (platform, machine) in wheels
        here = {**env, "sys_platform": platform, "platform_machine": machine}
        assert req.marker.evaluate(here) is expected, (platform, machine)
    assert not req.marker.evaluate({**env, "implementation_name": "pypy"})
    assert not req.marker.evaluate({**env, "python_version": "3.16"})
    assert any(r.startswith("numba") for r in project["optional-dependencies"]["fast"])
    installed = importlib.metadata.requires("gimbalpin") or []
    assert any(r.startswith("numba") and "extra ==" not in r for r in installed)
