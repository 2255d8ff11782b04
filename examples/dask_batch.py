"""The batch path on a local Dask cluster: camera twists and point velocities for many states.

A fleet's logs or a Monte-Carlo study can hold more states than one machine: the batch path is
a pure function of arrays, so gimbalpin maps it over Dask array blocks (needs
`pip install "gimbalpin[dask]"`). Here: 50,000 random states (or N) on two local worker processes,
checked against the in-memory batch path.

The states are made here, in this process, so their blocks are sent to the workers once with
``client.scatter`` and the Dask arrays are built from those futures (``da.from_delayed``):
the task graph holds references, not 10 MB of arrays (``da.from_array`` on a numpy array
embeds the data in the graph, and Dask warns "Sending large graph"). States that live in files
are better read by the workers themselves (``da.from_zarr``, ``da.from_npy_stack``, ...).

Run:  python examples/dask_batch.py [N]
"""

import sys

import numpy as np

import gimbalpin as gp
from gimbalpin.motion.distributed import dask_camera_motion
from gimbalpin.optional import require
from gimbalpin.routes.check import sample_scenarios
from gimbalpin.state import StateBatch

try:  # an optional part: say which extra to install, not a traceback
    da = require("dask.array", "this example")
    distributed = require("distributed", "this example")
except gp.MissingDependencyError as exc:
    sys.exit(f"dask_batch.py: {exc}")
Client, LocalCluster = distributed.Client, distributed.LocalCluster

FIELDS = ("p_b_w", "R_wb", "v_b_w", "omega_b_b", "gimbal_yaw", "gimbal_pitch", "gimbal_yaw_rate",
          "gimbal_pitch_rate")


def scattered(client: "Client", a: np.ndarray, chunk: int) -> "da.Array":
    """A Dask array of ``a`` (N, ...) in blocks of ``chunk`` states, each block on a worker."""
    starts = range(0, len(a), chunk)
    futures = client.scatter([a[i:i + chunk] for i in starts])  # one future per block
    return da.concatenate([da.from_delayed(f, shape=a[i:i + chunk].shape, dtype=a.dtype)
                           for i, f in zip(starts, futures, strict=True)])


def main(n: int) -> None:
    rig = gp.Rig.default()
    scenarios = sample_scenarios(rig, n, seed=0)        # in real use: arrays from logs
    batch = StateBatch.from_states([s.state for s in scenarios])
    points = np.array([s.p_i_w for s in scenarios])
    chunk = max(1, n // 8)
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None,
                      host="127.0.0.1") as cluster, Client(cluster) as client:
        arrays = [scattered(client, a, chunk) for a in
                  (*(getattr(batch, f) for f in FIELDS), points)]
        twist, pdot = dask_camera_motion(rig, *arrays)
        twist, pdot = client.compute([twist, pdot], sync=True)
    ref = gp.batch_motion(rig, batch, points)
    same = np.array_equal(pdot, ref.pdot_i_c) and np.array_equal(twist, ref.camera.twist_local)
    print(f"{n} states in {len(arrays[0].chunks[0])} blocks on 2 workers: "
          f"equal to the in-memory batch path: {same}")
    print("first point velocity in C [m/s]:", np.round(pdot[0], 4))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 and sys.argv[1].isdigit() else 50_000)
