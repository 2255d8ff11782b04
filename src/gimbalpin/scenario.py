"""A scenario: one state and one world point, as read from a state file (JSON).

The state file (all vectors in the frames of the README, "Frames and conventions")::

    {"body": {"position": [x, y, z],                      # p_b_w [m]
              "rpy": [roll, pitch, yaw]                   # [rad], R_wb = Rz Ry Rx
              | "quaternion": [x, y, z, w]                # B to W
              | "rotation": [[...], [...], [...]],        # R_wb rows
              "linear_velocity": [vx, vy, vz],            # v_b_w [m/s], in W
              "angular_velocity": [wx, wy, wz]},          # omega_b_b [rad/s], in B
     "gimbal": {"yaw": a, "pitch": b,                     # alpha, beta [rad], relative to S
                "yaw_rate": ad, "pitch_rate": bd},        # [rad/s]
     "point": {"position": [x, y, z],                     # p_i_w [m]
               "velocity": [vx, vy, vz]}}                 # v_i_w [m/s], optional, default 0
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import InputFileError, InvalidInputError
from .files import MAX_JSON_BYTES, read_input_text
from .inputs import as_mapping, as_vector, no_unknown_keys
from .state import State

__all__ = ["Scenario", "demo_scenario", "load_scenario"]


@dataclass(frozen=True, eq=False)
class Scenario:
    """A state, one world point p_i_w (3,) [m] and its velocity v_i_w (3,) [m/s], both in W.

    p_i_w and v_i_w are None for a file without a point read with ``require_point=False``.
    """

    state: State
    p_i_w: np.ndarray
    v_i_w: np.ndarray

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, require_point: bool = True) -> Scenario:
        """Scenario from a parsed state file (module docstring); errors name the field.

        ``require_point=False``: the point may be absent (commands that need only the state).
        """
        if not isinstance(data, Mapping):
            raise InvalidInputError("(top level)", "a JSON object", type(data).__name__)
        no_unknown_keys(data, "", {"body", "gimbal", "point"})
        state = State.from_dict(data)
        if not require_point and "point" not in data:
            return cls(state, None, None)  # type: ignore[arg-type]
        point = as_mapping(data, "point", what="a JSON object with a 'position' [m]")
        no_unknown_keys(point, "point", {"position", "velocity"})
        if "position" not in point:
            raise InvalidInputError("point.position", "a list of 3 numbers [m]", "nothing")
        p_i_w = as_vector(point["position"], "point.position")
        v_i_w = as_vector(point.get("velocity", (0.0, 0.0, 0.0)), "point.velocity")
        return cls(state, p_i_w, v_i_w)

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a state-file dictionary."""
        d = self.state.to_dict()
        d["point"] = {"position": self.p_i_w.tolist(), "velocity": self.v_i_w.tolist()}
        return d


def load_scenario(path: str | os.PathLike[str], *, require_point: bool = True) -> Scenario:
    """Read a state file (JSON, module docstring); ``require_point=False``: the point may be absent.

    Raises:
        InputFileError: missing or unreadable file, invalid JSON.
        InvalidInputError: a missing key or malformed value (the message names the field).
    """
    text = read_input_text(path, "a state JSON file", MAX_JSON_BYTES)  # regular, UTF-8, limit
    try:
        data = json.loads(text)  # NaN/Infinity parse here and are refused by field below
    except RecursionError:
        raise InputFileError(str(path), "nested too deeply to be a state file") from None
    except json.JSONDecodeError as exc:
        raise InputFileError(
            str(path), f"invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"
        ) from None
    return Scenario.from_dict(data, require_point=require_point)


def demo_scenario() -> Scenario:
    """The built-in scenario of ``gimbalpin demo``.

    A quadrotor 30 m up, banked 10 deg right and pitched 5 deg nose-down while turning (yaw
    40 deg), flying forward at 8 m/s and climbing at 0.5 m/s; the gimbal is yawed 20 deg left of
    the nose and tilted 35 deg down, panning at 0.3 rad/s; the point is a static ground mark
    35 m ahead and to the left.
    """
    state = State.from_rpy(
        position=[0.0, 0.0, 30.0],
        rpy=np.radians([10.0, 5.0, 40.0]),
        linear_velocity=[6.13, 5.14, 0.5],
        angular_velocity=[0.05, -0.02, 0.15],
        gimbal_yaw=np.radians(20.0),
        gimbal_pitch=np.radians(35.0),
        gimbal_yaw_rate=0.3,
        gimbal_pitch_rate=-0.1,
    )
    return Scenario(state, np.array([20.0, 28.0, 0.0]), np.zeros(3))
