"""The rig's state at one instant (:class:`State`) and over many instants (:class:`StateBatch`).

A state holds what the note's problem statement gives (section 2): the body pose and velocity,
and the gimbal angles and rates relative to the stabilizer frame S. It does not hold the
stabilizer angles: those follow from the body attitude and the stabilizer mode (see
:mod:`gimbalpin.stabilizer`). Frames and names follow the README, "Frames and conventions".
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .conventions import QUATERNION_NORM_TOLERANCE, ROTATION_TOLERANCE
from .errors import InvalidInputError

__all__ = ["State", "StateBatch", "as_vector", "rotation_from_quaternion", "rotation_from_rpy"]


def _describe(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def as_vector(value: Any, field: str, n: int = 3) -> np.ndarray:
    """Convert ``value`` to a finite float vector of shape (n,), or raise InvalidInputError."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(field, f"a list of {n} numbers", _describe(value)) from None
    if arr.shape != (n,):
        raise InvalidInputError(field, f"a list of {n} numbers", f"shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(field, "finite numbers (no NaN or infinity)", _describe(value))
    return arr


def as_scalar(value: Any, field: str) -> float:
    """Convert ``value`` to a finite float, or raise InvalidInputError."""
    if isinstance(value, bool):
        raise InvalidInputError(field, "a number", _describe(value))
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidInputError(field, "a number", _describe(value)) from None
    if not math.isfinite(x):
        raise InvalidInputError(field, "a finite number (no NaN or infinity)", _describe(value))
    return x


def rotation_from_quaternion(quaternion_xyzw: Any, field: str = "quaternion") -> np.ndarray:
    """Rotation matrix of a unit quaternion given in [x, y, z, w] order.

    Args:
        quaternion_xyzw: (4,) quaternion [x, y, z, w]; a norm within 1e-6 of 1 is normalised.
        field: name of the field, for error messages.

    Returns:
        (3, 3) rotation matrix (for a body attitude: R_wb, taking B coordinates to W).

    Raises:
        InvalidInputError: wrong length, non-finite, zero, or norm far from 1.
    """
    qv = as_vector(quaternion_xyzw, field, 4)
    norm = float(np.linalg.norm(qv))
    if norm == 0.0:
        raise InvalidInputError(field, "a unit quaternion [x, y, z, w]", "the zero quaternion")
    if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
        raise InvalidInputError(
            field,
            f"a unit quaternion [x, y, z, w] (norm within {QUATERNION_NORM_TOLERANCE:g} of 1; "
            "normalise it first)",
            f"norm {norm:.9g}",
        )
    x, y, z, w = qv / norm
    return np.array(pin.Quaternion(w, x, y, z).toRotationMatrix())  # pin.Quaternion is w-first


def rotation_from_rpy(rpy: Any, field: str = "rpy") -> np.ndarray:
    """Rotation matrix R = Rz(yaw) Ry(pitch) Rx(roll) of roll-pitch-yaw angles [rad] (eq. (1))."""
    r, p, y = as_vector(rpy, field, 3)
    return np.array(pin.rpy.rpyToMatrix(r, p, y))


def _as_rotation(value: Any, field: str) -> np.ndarray:
    try:
        R = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(field, "a 3x3 rotation matrix", _describe(value)) from None
    if R.shape != (3, 3):
        raise InvalidInputError(field, "a 3x3 rotation matrix", f"shape {R.shape}")
    if not np.all(np.isfinite(R)):
        raise InvalidInputError(field, "a 3x3 rotation matrix of finite numbers", "NaN or infinity")
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    det = float(np.linalg.det(R))
    if err > ROTATION_TOLERANCE or det <= 0.0:
        raise InvalidInputError(
            field,
            f"a rotation matrix (orthonormal within {ROTATION_TOLERANCE:g}, determinant +1)",
            f"max|R^T R - I| = {err:.3g}, det = {det:.6g}",
        )
    if err <= 1e-13:
        return R
    # Project onto SO(3) (polar decomposition) so that downstream identities hold to round-off.
    U, _, Vt = np.linalg.svd(R)
    return U @ Vt


def _frozen(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class State:
    """The rig's state at one instant (the note's problem statement).

    Attributes:
        p_b_w: position of the body frame B's origin, expressed in W [m], shape (3,).
        R_wb: attitude of B, the rotation taking B coordinates to W coordinates, shape (3, 3).
        v_b_w: velocity of B's origin relative to W, expressed in W [m/s], shape (3,).
        omega_b_b: angular velocity of B relative to W, expressed in B [rad/s], shape (3,)
            (what an IMU gyro gives).
        alpha: gimbal yaw angle relative to S, about S's z axis [rad].
        beta: gimbal pitch angle relative to the yawed frame, about its y axis [rad]; positive
            tilts the optical axis down.
        alpha_dot: gimbal yaw rate [rad/s].
        beta_dot: gimbal pitch rate [rad/s].
        lock_yaw: the world heading a ``lock``-mode stabilizer holds [rad], or None for the
            rig config's ``[stabilizer] lock_yaw`` (ignored in other modes).

    Build one with :meth:`from_rpy`, :meth:`from_quaternion`, :meth:`from_matrix` or
    :meth:`from_dict`; every constructor validates its input and raises
    :class:`~gimbalpin.errors.InvalidInputError` naming the field.
    """

    p_b_w: np.ndarray
    R_wb: np.ndarray
    v_b_w: np.ndarray
    omega_b_b: np.ndarray
    alpha: float = 0.0
    beta: float = 0.0
    alpha_dot: float = 0.0
    beta_dot: float = 0.0
    lock_yaw: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if self.lock_yaw is not None:
            set_(self, "lock_yaw", as_scalar(self.lock_yaw, "gimbal.lock_yaw"))
        set_(self, "p_b_w", _frozen(as_vector(self.p_b_w, "body.position")))
        set_(self, "R_wb", _frozen(_as_rotation(self.R_wb, "body.rotation")))
        set_(self, "v_b_w", _frozen(as_vector(self.v_b_w, "body.linear_velocity")))
        set_(self, "omega_b_b", _frozen(as_vector(self.omega_b_b, "body.angular_velocity")))
        set_(self, "alpha", as_scalar(self.alpha, "gimbal.yaw"))
        set_(self, "beta", as_scalar(self.beta, "gimbal.pitch"))
        set_(self, "alpha_dot", as_scalar(self.alpha_dot, "gimbal.yaw_rate"))
        set_(self, "beta_dot", as_scalar(self.beta_dot, "gimbal.pitch_rate"))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_matrix(
        cls,
        position: Any,
        rotation: Any,
        linear_velocity: Any = (0.0, 0.0, 0.0),
        angular_velocity: Any = (0.0, 0.0, 0.0),
        gimbal_yaw: float = 0.0,
        gimbal_pitch: float = 0.0,
        gimbal_yaw_rate: float = 0.0,
        gimbal_pitch_rate: float = 0.0,
    ) -> State:
        """State from a body rotation matrix R_wb (3, 3); other arguments as in :class:`State`."""
        return cls(
            position, rotation, linear_velocity, angular_velocity,
            gimbal_yaw, gimbal_pitch, gimbal_yaw_rate, gimbal_pitch_rate,
        )

    @classmethod
    def from_rpy(
        cls,
        position: Any,
        rpy: Any,
        linear_velocity: Any = (0.0, 0.0, 0.0),
        angular_velocity: Any = (0.0, 0.0, 0.0),
        gimbal_yaw: float = 0.0,
        gimbal_pitch: float = 0.0,
        gimbal_yaw_rate: float = 0.0,
        gimbal_pitch_rate: float = 0.0,
    ) -> State:
        """State from body roll, pitch, yaw [rad], R_wb = Rz(yaw) Ry(pitch) Rx(roll) (eq. (1))."""
        return cls(
            position, rotation_from_rpy(rpy, "body.rpy"), linear_velocity, angular_velocity,
            gimbal_yaw, gimbal_pitch, gimbal_yaw_rate, gimbal_pitch_rate,
        )

    @classmethod
    def from_quaternion(
        cls,
        position: Any,
        quaternion: Any,
        linear_velocity: Any = (0.0, 0.0, 0.0),
        angular_velocity: Any = (0.0, 0.0, 0.0),
        gimbal_yaw: float = 0.0,
        gimbal_pitch: float = 0.0,
        gimbal_yaw_rate: float = 0.0,
        gimbal_pitch_rate: float = 0.0,
    ) -> State:
        """State from a body attitude quaternion [x, y, z, w] (B to W, Pinocchio/ROS order)."""
        return cls(
            position, rotation_from_quaternion(quaternion, "body.quaternion"),
            linear_velocity, angular_velocity,
            gimbal_yaw, gimbal_pitch, gimbal_yaw_rate, gimbal_pitch_rate,
        )

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> State:
        """State from the ``body`` and ``gimbal`` sections of a state file (see the README).

        ``{"body": {"position", "rpy" | "quaternion" | "rotation", "linear_velocity",
        "angular_velocity"}, "gimbal": {"yaw", "pitch", "yaw_rate", "pitch_rate"}}``; body
        velocities and gimbal entries default to zero, position and one attitude are required.
        """
        body = _section(data, "body")
        gimbal = _section(data, "gimbal", required=False)
        _no_unknown(body, "body", {"position", "rpy", "quaternion", "rotation",
                                   "linear_velocity", "angular_velocity"})
        _no_unknown(gimbal, "gimbal", {"yaw", "pitch", "yaw_rate", "pitch_rate", "lock_yaw"})
        if "position" not in body:
            raise InvalidInputError("body.position", "a list of 3 numbers [m]", "nothing")
        given = [k for k in ("rpy", "quaternion", "rotation") if k in body]
        if len(given) != 1:
            raise InvalidInputError(
                "body", "exactly one attitude: 'rpy' [r, p, y], 'quaternion' [x, y, z, w] "
                "or 'rotation' (3x3 rows)", f"{given or 'none'}",
            )
        if given[0] == "rpy":
            R_wb = rotation_from_rpy(body["rpy"], "body.rpy")
        elif given[0] == "quaternion":
            R_wb = rotation_from_quaternion(body["quaternion"], "body.quaternion")
        else:
            R_wb = _as_rotation(body["rotation"], "body.rotation")
        return cls(
            p_b_w=body["position"],
            R_wb=R_wb,
            v_b_w=body.get("linear_velocity", (0.0, 0.0, 0.0)),
            omega_b_b=body.get("angular_velocity", (0.0, 0.0, 0.0)),
            alpha=gimbal.get("yaw", 0.0),
            beta=gimbal.get("pitch", 0.0),
            alpha_dot=gimbal.get("yaw_rate", 0.0),
            beta_dot=gimbal.get("pitch_rate", 0.0),
            lock_yaw=gimbal.get("lock_yaw"),
        )

    # ------------------------------------------------------------------ views
    @property
    def rpy(self) -> np.ndarray:
        """Body roll, pitch, yaw [rad], shape (3,), pitch in [-pi/2, pi/2] (pin.rpy.matrixToRpy)."""
        return np.array(pin.rpy.matrixToRpy(self.R_wb))

    @property
    def quaternion(self) -> np.ndarray:
        """Body attitude quaternion [x, y, z, w] (B to W), shape (4,)."""
        return np.array(pin.Quaternion(self.R_wb).coeffs())

    def to_dict(self) -> dict[str, Any]:
        """The state as a state-file dictionary (attitude as a quaternion [x, y, z, w])."""
        return {
            "body": {
                "position": self.p_b_w.tolist(),
                "quaternion": self.quaternion.tolist(),
                "linear_velocity": self.v_b_w.tolist(),
                "angular_velocity": self.omega_b_b.tolist(),
            },
            "gimbal": {
                "yaw": self.alpha, "pitch": self.beta,
                "yaw_rate": self.alpha_dot, "pitch_rate": self.beta_dot,
                **({} if self.lock_yaw is None else {"lock_yaw": self.lock_yaw}),
            },
        }


def _section(data: Any, key: str, required: bool = True) -> Mapping[str, Any]:
    if not isinstance(data, Mapping):
        raise InvalidInputError("(top level)", "a JSON object", type(data).__name__)
    if key not in data:
        if required:
            raise InvalidInputError(key, f"a '{key}' object", "nothing")
        return {}
    section = data[key]
    if not isinstance(section, Mapping):
        raise InvalidInputError(key, "a JSON object", type(section).__name__)
    return section


def _no_unknown(section: Mapping[str, Any], name: str, known: set[str]) -> None:
    unknown = sorted(set(section) - known)
    if unknown:
        raise InvalidInputError(
            f"{name}.{unknown[0]}", f"one of the keys {sorted(known)} (check for a typo)",
            f"unknown key(s) {unknown}",
        )


@dataclass(frozen=True, eq=False)
class StateBatch:
    """N states as arrays: the batch counterpart of :class:`State` (same fields, leading axis N).

    Lock mode's held heading comes from the rig config for a whole batch.

    Attributes:
        p_b_w: (N, 3) body positions in W [m].
        R_wb: (N, 3, 3) body attitudes (B to W).
        v_b_w: (N, 3) body velocities in W [m/s].
        omega_b_b: (N, 3) body angular velocities in B [rad/s].
        alpha, beta, alpha_dot, beta_dot: (N,) gimbal angles [rad] and rates [rad/s].
    """

    p_b_w: np.ndarray
    R_wb: np.ndarray
    v_b_w: np.ndarray
    omega_b_b: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    alpha_dot: np.ndarray
    beta_dot: np.ndarray

    def __post_init__(self) -> None:
        R = np.asarray(self.R_wb, dtype=float)
        if R.ndim != 3 or R.shape[1:] != (3, 3):
            raise InvalidInputError("R_wb", "an array of shape (N, 3, 3)", f"shape {R.shape}")
        n = R.shape[0]
        shapes = {
            "p_b_w": (n, 3), "v_b_w": (n, 3), "omega_b_b": (n, 3),
            "alpha": (n,), "beta": (n,), "alpha_dot": (n,), "beta_dot": (n,),
        }
        for name, shape in shapes.items():
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != shape:
                raise InvalidInputError(name, f"an array of shape {shape}", f"shape {arr.shape}")
            if not np.all(np.isfinite(arr)):
                bad = int(np.argwhere(~np.isfinite(arr))[0][0])
                raise InvalidInputError(f"{name}[{bad}]", "finite numbers", "NaN or infinity")
            object.__setattr__(self, name, _frozen(arr))
        if not np.all(np.isfinite(R)):
            raise InvalidInputError("R_wb", "finite numbers", "NaN or infinity")
        err = np.max(np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)), axis=(1, 2))
        det = np.linalg.det(R) if n else np.zeros(0)
        bad = np.flatnonzero((err > ROTATION_TOLERANCE) | (det <= 0.0))
        if bad.size:
            i = int(bad[0])
            raise InvalidInputError(
                f"R_wb[{i}]", "a rotation matrix",
                f"max|R^T R - I| = {err[i]:.3g}, det {det[i]:.3g}",
            )
        object.__setattr__(self, "R_wb", _frozen(R))

    def __len__(self) -> int:
        return int(self.R_wb.shape[0])

    def __getitem__(self, i: int) -> State:
        return State(
            self.p_b_w[i], self.R_wb[i], self.v_b_w[i], self.omega_b_b[i],
            float(self.alpha[i]), float(self.beta[i]),
            float(self.alpha_dot[i]), float(self.beta_dot[i]),
        )

    def __iter__(self) -> Iterator[State]:
        for i in range(len(self)):
            yield self[i]

    @classmethod
    def from_states(cls, states: Sequence[State]) -> StateBatch:
        """Stack single states into a batch."""
        return cls(
            p_b_w=np.array([s.p_b_w for s in states]).reshape(-1, 3),
            R_wb=np.array([s.R_wb for s in states]).reshape(-1, 3, 3),
            v_b_w=np.array([s.v_b_w for s in states]).reshape(-1, 3),
            omega_b_b=np.array([s.omega_b_b for s in states]).reshape(-1, 3),
            alpha=np.array([s.alpha for s in states], dtype=float),
            beta=np.array([s.beta for s in states], dtype=float),
            alpha_dot=np.array([s.alpha_dot for s in states], dtype=float),
            beta_dot=np.array([s.beta_dot for s in states], dtype=float),
        )
