"""The optical frame derived from the camera's (OffsetFrame) equals the one the pass writes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from gimbalpin.motion.batch import batch_motion
from gimbalpin.motion.batch_frames import BatchFrame, OffsetFrame
from gimbalpin.motion.batch_kernel import run_batch
from gimbalpin.motion.kernels import MIN_KERNEL_SIZE
from gimbalpin.routes.check import sample_scenarios
from gimbalpin.state import StateBatch
from rigs import general_rigs

from conftest import assert_close

pytest.importorskip("numba")
N = MIN_KERNEL_SIZE // 3 + 17
RIGS = general_rigs()
ATTRS = ("R_wf", "p_f_w", "omega_f_w", "v_f_w", "twist_local", "twist_spatial")


@pytest.mark.parametrize("name", sorted(RIGS))
def test_derived_optical_equals_written(name):
    rig = RIGS[name].with_settings(enforce_limits=False)
    sc = sample_scenarios(rig, N, seed=5)
    batch = StateBatch.from_states([s.state for s in sc])
    got = batch_motion(rig, batch).optical
    chain = rig.engine.chain
    bad, *_, arrays, _, _ = run_batch(chain.arrays, chain.solver, batch, ["camera", "optical"],
                                      "ignore")
    assert bad < 0
    ref = BatchFrame(*(a[1] for a in arrays))
    if chain._optical_in_c is not None:
        assert isinstance(got, OffsetFrame)
    for attr in ATTRS:  # one rotation product regrouped: a few ulp
        assert_close(getattr(got, attr), getattr(ref, attr), 1e-15, f"{name} optical {attr}")


def test_offset_frame_with_translation_equals_pinocchio():
    rig = RIGS["default"]
    sc = sample_scenarios(rig, 50, seed=9)
    cam = batch_motion(rig, StateBatch.from_states([s.state for s in sc])).camera
    M = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 1.1), np.array([0.05, -0.02, 0.1]))
    o = OffsetFrame(cam, M.rotation, M.translation)
    assert len(o) == len(cam)
    for i in range(len(cam)):
        M_wc = pin.SE3(cam.R_wf[i], cam.p_f_w[i])
        M_wo = M_wc * M
        assert_close(o.R_wf[i], M_wo.rotation, 1e-15, f"{i} R")
        assert_close(o.p_f_w[i], M_wo.translation, 1e-15, f"{i} p")
        twist = M.actInv(pin.Motion(cam.twist_local[i]))  # the body twist, in O's axes
        assert_close(o.twist_local[i], twist.vector, 1e-14, f"{i} twist")
