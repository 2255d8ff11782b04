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
               "velocity": [vx, vy, vz]},                 # v_i_w [m/s], optional, default 0
     "origin": {"lat": 47.397742, "lon": 8.545594,        # W's origin on WGS-84 [deg],
                "height": 488.0, "datum": "AMSL"},        # its height [m]; optional
     "uncertainty": {"attitude": {"std": [0.2, 0.2, 2],   # the inputs' errors; optional
                                  "units": "deg"}, ...}}  # (gimbalpin.uncertainty.inputs)

The ``uncertainty`` block is optional: the inputs' standard deviations or covariances, by
block, with units (:mod:`gimbalpin.uncertainty.inputs`, which checks it where a command uses
it; here it is kept as given, a JSON object).

The ``origin`` block is optional: W's origin on the Earth (W east-north-up about it), for the
commands that take or give geodetic positions (``aim --target-geo``, ``locate``); ``lat``,
``lon`` [deg] and ``height`` [m] are required in it, ``datum`` (``"AMSL"``, the default, or
``"ellipsoid"``) is the datum of its height and of every height the command takes with it
(:mod:`gimbalpin.earth.geodetic`, *Heights*). Here its values are checked as numbers and a
word; their ranges and the datum's name by :class:`gimbalpin.earth.geodetic.GeodeticOrigin`
where it is used (the errors name ``origin.lat``, ...).

Body velocities, gimbal rates and the point's velocity default to 0. Where the file gives the
gimbal's actual state (``gimbalpin velocity``, ``gimbalpin view``: ``require_gimbal=True``),
``gimbal.yaw`` and ``gimbal.pitch`` are required: a missing angle would silently point the
camera straight ahead. A key given twice, a boolean or a string where a number belongs, and a
number beyond float range are errors naming the field (:func:`gimbalpin.io.reading.parse_json`,
:mod:`gimbalpin.checks.values`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .checks.values import as_mapping, as_scalar, as_vector, no_unknown_keys
from .conventions import STATE_FIELDS
from .errors import InvalidInputError
from .io.reading import MAX_JSON_BYTES, parse_json, read_input_text
from .state import State

__all__ = ["Scenario", "demo_scenario", "load_scenario"]


@dataclass(frozen=True, eq=False)
class Scenario:
    """A state, one world point p_i_w (3,) [m] and its velocity v_i_w (3,) [m/s], both in W.

    p_i_w and v_i_w are None for a file without a point read with ``require_point=False``.
    ``origin``: the file's ``origin`` block, ``{"lat": [deg], "lon": [deg], "height": [m],
    "datum": "AMSL" | "ellipsoid"}`` (module docstring), or None. ``uncertainty``: the file's
    ``uncertainty`` block as given (a mapping), or None.
    """

    state: State
    p_i_w: np.ndarray
    v_i_w: np.ndarray
    origin: dict[str, Any] | None = None
    uncertainty: Mapping[str, Any] | None = None

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, require_gimbal: bool = False,
                  require_point: bool = True) -> Scenario:
        """Scenario from a parsed state file (module docstring); errors name the field.

        Args:
            data: the parsed file.
            require_gimbal: the gimbal's yaw and pitch must be given (a file that gives the
                gimbal's actual state); otherwise they default to 0.
            require_point: the point must be given; otherwise it may be absent (commands that
                need only the state), and p_i_w, v_i_w are then None.
        """
        if not isinstance(data, Mapping):
            raise InvalidInputError("(top level)", "a JSON object", type(data).__name__)
        no_unknown_keys(data, "", {"body", "gimbal", "point", "origin", "uncertainty"})
        state = State.from_dict(data, require_gimbal=require_gimbal)
        origin = _origin(data)
        errors = as_mapping(data, "uncertainty", required=False, what="a JSON object of "
                            "blocks (attitude, position, ...)") or None
        if not require_point and "point" not in data:
            return cls(state, None, None, origin, errors)  # type: ignore[arg-type]
        point = as_mapping(data, "point", what="a JSON object with a 'position' [m]")
        no_unknown_keys(point, "point", {"position", "velocity"})
        if "position" not in point:
            raise InvalidInputError("point.position", "a list of 3 numbers [m]", "nothing")
        p_i_w = as_vector(point["position"], "point.position")
        v_i_w = as_vector(point.get("velocity", (0.0, 0.0, 0.0)), "point.velocity")
        return cls(state, p_i_w, v_i_w, origin, errors)

    def input_fields(self) -> dict[str, Any]:
        """State-file field -> value of every number given (``body.position``, ...).

        The body attitude is left out (a rotation is bounded); for
        :func:`gimbalpin.checks.results.ensure_finite`, which names the input of a result that
        overflowed.
        """
        st = self.state
        out: dict[str, Any] = {STATE_FIELDS[k]: getattr(st, k) for k in STATE_FIELDS
                               if k not in ("R_wb", "gimbal_joints")}
        out["point.position"] = self.p_i_w
        out["point.velocity"] = self.v_i_w
        return out

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a state-file dictionary."""
        d = self.state.to_dict()
        if self.p_i_w is not None:
            d["point"] = {"position": self.p_i_w.tolist(), "velocity": self.v_i_w.tolist()}
        if self.origin is not None:
            d["origin"] = dict(self.origin)
        if self.uncertainty is not None:
            d["uncertainty"] = dict(self.uncertainty)
        return d


def _origin(data: Mapping[str, Any]) -> dict[str, Any] | None:
    """The ``origin`` block checked as numbers and a word (module docstring), or None."""
    if "origin" not in data:
        return None
    block = as_mapping(data, "origin", what='a JSON object {"lat", "lon", "height", "datum"}')
    no_unknown_keys(block, "origin", {"lat", "lon", "height", "datum"})
    out: dict[str, Any] = {}
    for key, unit in (("lat", "deg"), ("lon", "deg"), ("height", "m")):
        if key not in block:
            raise InvalidInputError(f"origin.{key}", f"a number [{unit}]", "nothing")
        out[key] = as_scalar(block[key], f"origin.{key}")
    datum = block.get("datum", "AMSL")
    if not isinstance(datum, str):
        raise InvalidInputError("origin.datum", '"AMSL" or "ellipsoid"', repr(datum)[:40])
    out["datum"] = datum
    return out


def load_scenario(path: str | os.PathLike[str], *, require_gimbal: bool = False,
                  require_point: bool = True, ignore: tuple[str, ...] = ()) -> Scenario:
    """Read a state file (JSON, module docstring).

    Args:
        path: the file.
        require_gimbal: ``gimbal.yaw`` and ``gimbal.pitch`` must be given (a command that
            takes the gimbal's actual state from the file: ``velocity``, ``view``, ``flow``,
            ``locate``).
        require_point: the ``point`` must be given (``flow`` and ``locate`` need none).
        ignore: fields a command does not use, dropped before anything is checked (a
            section, ``"point"``, or a key in one, ``"gimbal.yaw"``): ``aim`` computes the
            gimbal's angles, so the file's are ignored; ``locate`` ignores the point.

    Raises:
        InputFileError: missing or unreadable file, invalid JSON, nested too deeply.
        InvalidInputError: a missing key, a key given twice or a malformed value (the message
            names the field).
    """
    text = read_input_text(path, "a state JSON file", MAX_JSON_BYTES)  # regular, UTF-8, limit
    data = parse_json(text, path, "a state file")  # NaN/Infinity parse: refused by field below
    if ignore and isinstance(data, dict):
        data = _without(data, ignore)
    return Scenario.from_dict(data, require_gimbal=require_gimbal, require_point=require_point)


def _without(data: dict[str, Any], ignore: tuple[str, ...]) -> dict[str, Any]:
    """``data`` without the ignored sections and keys (``"point"``, ``"gimbal.yaw"``)."""
    out = {k: v for k, v in data.items() if k not in ignore}
    for field in ignore:
        section, _, key = field.partition(".")
        if key and isinstance(out.get(section), dict):
            out[section] = {k: v for k, v in out[section].items() if k != key}
    return out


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
