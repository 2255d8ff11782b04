"""Euler-angle rate maps: body angular velocity <-> Euler-angle rates, with their singularities.

Two parametrisations, each of a body attitude R_wb (B to W) with the body angular velocity
omega_b_b expressed in B:

* **ZYX, roll-pitch-yaw** (the note's eq. (1) and (7)): R_wb = Rz(yaw) Ry(pitch) Rx(roll),
  angles ordered [roll, pitch, yaw]. ``omega_b_b = E(rpy) rpy_dot`` with E =
  ``pin.rpy.computeRpyJacobian(rpy, pin.LOCAL)``; gimbalpin wraps it and its inverse
  (``computeRpyJacobianInverse``), adding the singularity check Pinocchio lacks (at
  pitch = +-90 deg Pinocchio's inverse returns entries of 1e16 without a word).
* **ZXY** (the slides' quadrotor parametrisation, slide "Angular Velocities and Euler Angles"):
  R_wb = Rz(psi) Rx(phi) Ry(theta), angles ordered [phi, theta, psi] and
  ``omega_b_b = T(phi, theta) [phi_dot, theta_dot, psi_dot]`` with::

      T = [[cos th, 0, -cos ph sin th],
           [0,      1,  sin ph       ],
           [sin th, 0,  cos ph cos th]],     det T = cos(phi).

  Pinocchio has no ZXY; T, its inverse and the angle read-out are written here (checked against
  finite differences of ``R^T Rdot`` in the tests).

Singularity: the rate maps from omega to angle rates divide by cos(pitch) (ZYX) or cos(phi)
(ZXY). Where that cosine is below :data:`EULER_SINGULARITY_TOL` = 1e-6 in magnitude (the angle
within 5.7e-5 deg of +-90 deg) a :class:`~gimbalpin.errors.SingularityError` is raised, never a
silent infinity.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from .checks.values import as_vector
from .errors import SingularityError

__all__ = [
    "EULER_SINGULARITY_TOL",
    "body_rates_from_rpy_rates",
    "body_rates_from_zxy_rates",
    "rpy_rates_from_body_rates",
    "zxy_from_matrix",
    "zxy_rate_matrix",
    "zxy_rate_matrix_inverse",
    "zxy_rates_from_body_rates",
    "zxy_to_matrix",
]

#: Smallest accepted |cos| of the middle angle (pitch for ZYX, phi for ZXY) when mapping body
#: rates to Euler-angle rates.
EULER_SINGULARITY_TOL = 1e-6


def _check(cos_middle: float, convention: str, angle: str) -> None:
    if abs(cos_middle) < EULER_SINGULARITY_TOL:
        raise SingularityError(
            f"the {convention} Euler-angle rate map",
            abs(cos_middle),
            EULER_SINGULARITY_TOL,
            f"{angle} is at +-90 deg (gimbal lock): the rates of the first and third angles are "
            "undefined; use the angular velocity itself or a quaternion there",
        )


# ------------------------------------------------------------------------------ ZYX (rpy)
def body_rates_from_rpy_rates(rpy: Any, rpy_dot: Any) -> np.ndarray:
    """Body angular velocity from roll-pitch-yaw rates (``pin.rpy.computeRpyJacobian``, LOCAL).

    Args:
        rpy: (3,) [roll, pitch, yaw] [rad], R_wb = Rz(yaw) Ry(pitch) Rx(roll).
        rpy_dot: (3,) their rates [rad/s].

    Returns:
        omega_b_b: (3,) angular velocity of B relative to W, expressed in B [rad/s].
    """
    a = as_vector(rpy, "rpy")
    return np.asarray(pin.rpy.computeRpyJacobian(a, pin.LOCAL)) @ as_vector(rpy_dot, "rpy_dot")


def rpy_rates_from_body_rates(rpy: Any, omega_b_b: Any) -> np.ndarray:
    """Roll-pitch-yaw rates from the body angular velocity (the note's eq. (7), corrected).

    Wraps ``pin.rpy.computeRpyJacobianInverse(rpy, pin.LOCAL)`` with a singularity check.

    Args:
        rpy: (3,) [roll, pitch, yaw] [rad].
        omega_b_b: (3,) body angular velocity in B [rad/s].

    Returns:
        (3,) [roll_dot, pitch_dot, yaw_dot] [rad/s] (note: eq. (7) orders them yaw, pitch, roll).

    Raises:
        SingularityError: |cos(pitch)| < EULER_SINGULARITY_TOL.
    """
    a = as_vector(rpy, "rpy")
    _check(math.cos(a[1]), "ZYX (roll-pitch-yaw)", "pitch")
    E_inv = np.asarray(pin.rpy.computeRpyJacobianInverse(a, pin.LOCAL))
    return E_inv @ as_vector(omega_b_b, "omega_b_b")


# ------------------------------------------------------------------------------ ZXY
def zxy_to_matrix(angles: Any) -> np.ndarray:
    """R_wb = Rz(psi) Rx(phi) Ry(theta) of ZXY angles [phi, theta, psi] [rad], shape (3, 3)."""
    phi, theta, psi = as_vector(angles, "angles")
    rot = pin.rpy.rotate
    return np.asarray(rot("z", psi) @ rot("x", phi) @ rot("y", theta))


def zxy_from_matrix(R_wb: Any) -> np.ndarray:
    """ZXY angles [phi, theta, psi] [rad] of R_wb = Rz(psi) Rx(phi) Ry(theta); phi in [-pi/2, pi/2].

    R[2, 1] = sin(phi), R[2, 0] = -cos(phi) sin(theta), R[2, 2] = cos(phi) cos(theta),
    R[0, 1] = -sin(psi) cos(phi), R[1, 1] = cos(psi) cos(phi). At phi = +-pi/2 only a combination
    of theta and psi is defined; theta is then set to 0.
    """
    R = np.asarray(R_wb, dtype=float)
    phi = math.atan2(R[2, 1], math.hypot(R[2, 0], R[2, 2]))
    if math.hypot(R[2, 0], R[2, 2]) < 1e-12:  # gimbal lock: theta and psi mix
        theta = 0.0
        psi = math.atan2(R[1, 0], R[0, 0])
    else:
        theta = math.atan2(-R[2, 0], R[2, 2])
        psi = math.atan2(-R[0, 1], R[1, 1])
    return np.array([phi, theta, psi])


def zxy_rate_matrix(angles: Any) -> np.ndarray:
    """The slides' matrix T(phi, theta), omega_b_b = T [phi_dot, theta_dot, psi_dot], (3, 3)."""
    phi, theta, _ = as_vector(angles, "angles")
    cph, sph, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    return np.array([[cth, 0.0, -cph * sth], [0.0, 1.0, sph], [sth, 0.0, cph * cth]])


def zxy_rate_matrix_inverse(angles: Any) -> np.ndarray:
    """The inverse of the slides' T, (3, 3).

    T^-1 = (1 / cos phi) [[c ph c th, 0, c ph s th], [s ph s th, c ph, -s ph c th],
    [-s th, 0, c th]].

    Raises:
        SingularityError: |cos(phi)| < EULER_SINGULARITY_TOL.
    """
    phi, theta, _ = as_vector(angles, "angles")
    cph, sph, cth, sth = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    _check(cph, "ZXY", "phi (the roll of the ZXY parametrisation)")
    return np.array(
        [[cph * cth, 0.0, cph * sth], [sph * sth, cph, -sph * cth], [-sth, 0.0, cth]]
    ) / cph


def body_rates_from_zxy_rates(angles: Any, angles_dot: Any) -> np.ndarray:
    """omega_b_b = T(phi, theta) [phi_dot, theta_dot, psi_dot] [rad/s], shape (3,)."""
    return zxy_rate_matrix(angles) @ as_vector(angles_dot, "angles_dot")


def zxy_rates_from_body_rates(angles: Any, omega_b_b: Any) -> np.ndarray:
    """[phi_dot, theta_dot, psi_dot] = T^-1 omega_b_b [rad/s], shape (3,).

    Raises:
        SingularityError: |cos(phi)| < EULER_SINGULARITY_TOL.
    """
    return zxy_rate_matrix_inverse(angles) @ as_vector(omega_b_b, "omega_b_b")
