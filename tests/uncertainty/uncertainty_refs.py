"""The reference for the uncertainty tests: an input vector applied to a state, a camera, a
target, then the library's ordinary paths (camera_motion, image_motion, locate, aim), so that
central finite differences of it check the jets' Jacobians independently."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import gimbalpin as gp
from gimbalpin.model.camera import Intrinsics

#: Central differences' step (the inputs are O(1) in SI units).
STEP = 1e-6


def perturbed_state(state, x, cols, frame="world", head=False):
    """The state with the input vector x added (the attitude by exp, as the layout says)."""
    def part(name, n):
        return x[cols(name)] if name in cols.blocks else np.zeros(n)

    a = part("attitude", 3)
    R = pin.exp3(a) @ state.R_wb if frame == "world" else state.R_wb @ pin.exp3(a)
    ng = 3 if head else 2
    g, gr = part("gimbal", ng), part("gimbal_rate", ng)
    kw = dict(gimbal_yaw=state.gimbal_yaw + g[0], gimbal_pitch=state.gimbal_pitch + g[1],
              gimbal_yaw_rate=state.gimbal_yaw_rate + gr[0],
              gimbal_pitch_rate=state.gimbal_pitch_rate + gr[1], lock_yaw=state.lock_yaw)
    if head:
        kw.update(gimbal_roll=state.gimbal_roll + g[2],
                  gimbal_roll_rate=state.gimbal_roll_rate + gr[2],
                  gimbal_joints=state.gimbal_joints)
    return gp.State.from_matrix(state.p_b_w + part("position", 3), R,
                                state.v_b_w + part("velocity", 3),
                                state.omega_b_b + part("body_rate", 3), **kw)


def perturbed_camera(camera, x, cols):
    """The camera with the intrinsics and distortion parts of x added."""
    if "intrinsics" not in cols.blocks and "distortion" not in cols.blocks:
        return camera
    ii = x[cols("intrinsics")] if "intrinsics" in cols.blocks else np.zeros(4)
    skew = camera.skew + (ii[4] if len(ii) > 4 else 0.0)
    co = tuple(np.array(camera.coefficients) + x[cols("distortion")]) \
        if "distortion" in cols.blocks else camera.coefficients
    return Intrinsics(fx=camera.fx + ii[0], fy=camera.fy + ii[1], cx=camera.cx + ii[2],
                      cy=camera.cy + ii[3], width=camera.width, height=camera.height,
                      model=camera.model, coefficients=co, skew=skew)


class Cols:
    """Callable column slices of a layout, and its blocks."""

    def __init__(self, layout):
        self.blocks = layout.blocks
        self._layout = layout

    def __call__(self, name):
        return self._layout.columns(name)


def central(f, k, step=STEP):
    """(m, k) central differences of f: R^k -> R^m at 0."""
    eye = np.eye(k)
    return np.array([(f(step * e) - f(-step * e)) / (2 * step) for e in eye]).T


def target_in_view(rig, state, rng, camera=None, off=0.25, distance=(5.0, 60.0)):
    """A world point seen off the optical axis by up to ``off`` in normalized coordinates."""
    pose = gp.frame_pose(rig, state, "optical")
    d = np.array([rng.uniform(-off, off), rng.uniform(-off, off), 1.0])
    d /= np.linalg.norm(d)
    return pose.translation + rng.uniform(*distance) * (pose.rotation @ d)
