"""The batch path under Dask equals the in-memory one.

To the bit where both run the same pass; within 1e-12 (scaled) where a chunk is below the
compiled pass's size (kernels.MIN_KERNEL_SIZE: 683 states) and runs the numpy walk instead.
"""

from __future__ import annotations

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.state import StateBatch

from conftest import TOL_EXACT, assert_close

da = pytest.importorskip("dask.array")
from gimbalpin.motion.distributed import dask_camera_motion  # noqa: E402
from gimbalpin.routes.check import sample_scenarios  # noqa: E402

FIELDS = ("p_b_w", "R_wb", "v_b_w", "omega_b_b", "gimbal_yaw", "gimbal_pitch", "gimbal_yaw_rate",
          "gimbal_pitch_rate")


def _inputs(rig, n, chunk):
    sc = sample_scenarios(rig, n, seed=6)
    batch = StateBatch.from_states([s.state for s in sc])
    P = np.array([s.p_i_w for s in sc])
    arrays = [da.from_array(getattr(batch, f), chunks=(chunk,) + getattr(batch, f).shape[1:])
              for f in FIELDS]
    return batch, P, arrays, da.from_array(P, chunks=(chunk, 3))


def test_dask_equals_in_memory_threaded(rig):
    batch, P, arrays, dP = _inputs(rig, 3000, 700)
    twist, pdot = dask_camera_motion(rig, *arrays, dP)
    assert twist.shape == (3000, 6) and pdot.shape == (3000, 3)
    twist, pdot = da.compute(twist, pdot, scheduler="threads")
    ref = gp.batch_motion(rig, batch, P)
    assert_close(twist, ref.camera.twist_local, TOL_EXACT, "twist")
    assert_close(pdot, ref.pdot_i_c, TOL_EXACT, "point velocity")


def test_dask_on_a_local_cluster_of_processes(rig):
    distributed = pytest.importorskip("distributed")
    batch, P, arrays, dP = _inputs(rig, 2000, 500)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, host="127.0.0.1") as cluster, \
            distributed.Client(cluster) as client:
        twist, pdot = client.compute(list(dask_camera_motion(rig, *arrays, dP)), sync=True)
    ref = gp.batch_motion(rig, batch, P)
    assert_close(twist, ref.camera.twist_local, TOL_EXACT, "twist")
    assert_close(pdot, ref.pdot_i_c, TOL_EXACT, "point velocity")


def test_mismatched_lengths_are_refused(rig):
    _, _, arrays, dP = _inputs(rig, 100, 50)
    with pytest.raises(gp.InvalidInputError, match="p_i_w"):
        dask_camera_motion(rig, *arrays, dP[:90])


# the example end to end on two worker processes (about 6 s)
@pytest.mark.slow
def test_the_dask_example_sends_no_large_graph(monkeypatch, capsys):
    """examples/dask_batch.py scatters its blocks: Dask's "Sending large graph" warning (a
    UserWarning from distributed) is an error here, and the result still equals the batch path."""
    import runpy
    import warnings
    from pathlib import Path

    pytest.importorskip("distributed")
    example = Path(__file__).resolve().parents[2] / "examples" / "dask_batch.py"
    if not example.is_file():
        pytest.skip("not run from a checkout")
    ns = runpy.run_path(str(example), run_name="dask_batch")
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message=".*large graph.*")
        ns["main"](50_000)
    assert "equal to the in-memory batch path: True" in capsys.readouterr().out
