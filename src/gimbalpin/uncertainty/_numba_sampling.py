"""The Monte Carlo's compiled pass (numba): the sampled attitudes exp([phi]x) R_WB of N samples.

:func:`gimbalpin.uncertainty.sampling.perturbed_states` calls it for large samples where the
accelerator runs (:mod:`gimbalpin.motion.kernels`); imported only then. Rodrigues' formula
per sample with the arithmetic of the numpy code (``sampling._perturbed_attitudes``) in the
same order (its series below 1e-4 rad; a body-frame error turned into the world frame first),
no ``fastmath``: the same values within a few 1e-16 (libm's sin and cos against numpy's).
"""

from __future__ import annotations

import math

import numpy as np

from ..motion._numba import _kernel


@_kernel(nogil=True, error_model="numpy")
def perturbed_attitudes(R: np.ndarray, phi: np.ndarray, world: bool, out: np.ndarray) -> None:
    """Out[n] = exp([phi_n]x) R (world) or R exp([phi_n]x) (body), (N, 3, 3) in place."""
    for n in range(phi.shape[0]):
        x, y, z = phi[n, 0], phi[n, 1], phi[n, 2]
        if not world:
            x, y, z = (R[0, 0] * x + R[0, 1] * y + R[0, 2] * z,
                       R[1, 0] * x + R[1, 1] * y + R[1, 2] * z,
                       R[2, 0] * x + R[2, 1] * y + R[2, 2] * z)
        xx, yy, zz = x * x, y * y, z * z
        t2 = xx + yy + zz
        t = math.sqrt(t2)
        if t < 1e-4:
            a, b = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0
        else:
            a, b = math.sin(t) / t, (1.0 - math.cos(t)) / t2
        bx, by = b * x, b * y
        xy, xz, yz = bx * y, bx * z, by * z
        ax, ay, az = a * x, a * y, a * z
        e00, e01, e02 = 1.0 - b * (yy + zz), xy - az, xz + ay
        e10, e11, e12 = xy + az, 1.0 - b * (xx + zz), yz - ax
        e20, e21, e22 = xz - ay, yz + ax, 1.0 - b * (xx + yy)
        for j in range(3):
            r0, r1, r2 = R[0, j], R[1, j], R[2, j]
            out[n, 0, j] = e00 * r0 + e01 * r1 + e02 * r2
            out[n, 1, j] = e10 * r0 + e11 * r1 + e12 * r2
            out[n, 2, j] = e20 * r0 + e21 * r1 + e22 * r2
