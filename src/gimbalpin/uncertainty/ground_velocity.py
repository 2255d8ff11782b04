"""The located target's velocity from its pixel's rate, with its first-order covariance.

:func:`gimbalpin.sensor.locate.locate` solves the target's velocity in the ground plane,
W_v = (vx, vy, 0), from its image velocity: the pixel's rate of a point at the located p moving
at W_v is affine in W_v, uv_dot = L (R_WO^T W_v - v_O - omega_O x P) with L = d pixel / d P
(the lens's exact Jacobian), so two equations r(vx, vy; inputs) = uv_dot - (du, dv) = 0. Their
solution is an implicit function of every input; by the implicit function theorem,
d(vx, vy) = -(dr/d(vx, vy))^-1 dr/d inputs, with dr/d(vx, vy) = L R_WO^T[:, :2] and dr/d inputs
from jets of the whole chain (the located point's own jets included: :mod:`.ground`).
On the plane only (a terrain's velocity follows its slopes, whose own change along the ground
is not propagated yet).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .chain import CameraJets, Layout, point_in_optical
from .image import camera_parameters, pixel_and_rate, pixel_of
from .jet import Jet, seed, value

if TYPE_CHECKING:
    from ..model.camera import Intrinsics

__all__ = ["VELOCITY_BLOCKS", "ground_velocity_jet"]

#: The blocks the located target's velocity depends on, beyond the point's.
VELOCITY_BLOCKS = ("velocity", "body_rate", "gimbal_rate", "pixel_rate")


def ground_velocity_jet(camera: Intrinsics, layout: Layout, cam: CameraJets, point: Jet,
                        velocity_w: np.ndarray, pixel_rate: np.ndarray) -> Jet:
    """(3,) jet of the target's velocity in W [m/s] on the plane (module docstring).

    Args:
        camera: the camera.
        layout: the inputs' columns (with :data:`VELOCITY_BLOCKS` where given).
        cam: O's pose and twist as jets.
        point: (3,) jet of the located point in W [m].
        velocity_w: (3,) the nominal velocity (locate's), its z 0.
        pixel_rate: (2,) the pixel's rate [px/s].
    """
    v0 = np.asarray(velocity_w, dtype=float)
    k = layout.k
    P, Pd = point_in_optical(cam, point, Jet(v0, np.zeros((3, k))))
    _, uv_dot = pixel_and_rate(camera_parameters(camera, layout), P, Pd)
    r = uv_dot - layout.seed("pixel_rate", pixel_rate)
    L = pixel_of(camera_parameters(camera), seed(value(P), 0, 3)).der  # (2, 3) d pixel / dP
    A = L @ value(cam.R_wo).T[:, :2]
    dv = -np.linalg.solve(A, r.der)
    return Jet(np.array([v0[0], v0[1], 0.0]), np.vstack([dv, np.zeros((1, k))]))
