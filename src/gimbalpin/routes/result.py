"""What a route computes at one scenario, in the frames its field names say."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["QUANTITIES", "RouteResult"]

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
    """What one route computes at one scenario (None: this route does not compute it)."""

    R_wc: np.ndarray
    p_c_w: np.ndarray
    omega_s_w: np.ndarray | None
    omega_c_w: np.ndarray
    v_c_w: np.ndarray
    p_i_c: np.ndarray
    pdot_i_c: np.ndarray
    remark1_residual: float | None = None
