"""gimbalpin: kinematics of a camera on a stabilized 2-axis gimbal carried by a UAV.

Load a rig once, then for any state get the camera's pose and twist (Pinocchio) and the
velocity of world points in the camera frame; the note's hand derivation and finite
differences check every number. Frames and conventions: README, "Frames and conventions".

Example:
    >>> import gimbalpin as gp
    >>> rig = gp.Rig.default()
    >>> state = gp.State.from_rpy([0, 0, 30], [0.1, 0.05, 0.7], linear_velocity=[8, 0, 0])
    >>> motion = gp.camera_motion(rig, state)
    >>> gp.point_velocity(motion, [20.0, 28.0, 0.0]).shape
    (3,)
"""

__version__ = "0.2.0"

import importlib as _importlib
import warnings as _warnings

from . import _legacy, euler
from .configuration import STABILIZER_SINGULARITY_TOL, JointSolution
from .errors import (
    GimbalpinDeprecationWarning,
    GimbalpinError,
    GimbalpinWarning,
    InputFileError,
    InvalidInputError,
    JointLimitError,
    MissingDependencyError,
    MissingMeshWarning,
    MissingNameError,
    RigError,
    SingularityError,
)
from .flight.track import TrackResult, track_flight
from .model.camera import Intrinsics
from .model.config import RigConfig, config_template, load_config
from .model.settings import RigSettings, default_config_path, default_urdf_path
from .motion.batch import BatchFrame, BatchMotion, batch_motion
from .motion.engine import Engine, Rig, configure
from .motion.kinematics import CameraMotion, FrameMotion, camera_motion, frame_pose
from .motion.pipeline import Pipeline
from .motion.points import point_position, point_velocity
from .routes import derivation
from .routes.check import CheckReport, run_check, sample_scenarios
from .scenario import Scenario, demo_scenario, load_scenario
from .sensor.aim import AIM_SINGULARITY_TOL, AimResult, aim
from .sensor.blur import MotionBlur, blur_length, motion_blur
from .sensor.depth_files import load_depth
from .sensor.flow import FlowParts, flow_field, flow_parts
from .sensor.ground import ground_depth
from .sensor.locate import LocateResult, locate
from .state import State, StateBatch

_legacy.install()  # gimbalpin 0.1's module paths (gimbalpin.optics, ...) keep working, warned

#: gimbalpin 0.1's top-level names that moved: name -> (module, name there).
_MOVED_NAMES = {
    "BatchResult": ("gimbalpin.motion.batch", "BatchMotion"),
    "ComposedMotion": ("gimbalpin.routes.composition", "ComposedMotion"),
    "NoteGeometry": ("gimbalpin.model.note", "NoteGeometry"),
    "composed_motion": ("gimbalpin.routes.composition", "composed_motion"),
}


def __getattr__(name: str) -> object:
    """Gimbalpin 0.1's names: old modules and moved names, with a deprecation warning."""
    if name in _legacy.MOVED_MODULES:
        return _legacy.moved_module(name)
    if name in _MOVED_NAMES:
        module, new = _MOVED_NAMES[name]
        _warnings.warn(f"gimbalpin.{name} is deprecated; use {module}.{new}",
                       GimbalpinDeprecationWarning, stacklevel=2)
        return getattr(_importlib.import_module(module), new)
    raise AttributeError(f"module 'gimbalpin' has no attribute {name!r}")


__all__ = [
    "AIM_SINGULARITY_TOL",
    "AimResult",
    "BatchFrame",
    "BatchMotion",
    "CameraMotion",
    "CheckReport",
    "Engine",
    "FlowParts",
    "FrameMotion",
    "GimbalpinError",
    "GimbalpinWarning",
    "InputFileError",
    "Intrinsics",
    "InvalidInputError",
    "JointLimitError",
    "JointSolution",
    "LocateResult",
    "MissingDependencyError",
    "MissingMeshWarning",
    "MissingNameError",
    "MotionBlur",
    "Pipeline",
    "Rig",
    "RigConfig",
    "RigError",
    "RigSettings",
    "STABILIZER_SINGULARITY_TOL",
    "Scenario",
    "SingularityError",
    "State",
    "StateBatch",
    "TrackResult",
    "__version__",
    "aim",
    "batch_motion",
    "blur_length",
    "camera_motion",
    "config_template",
    "configure",
    "default_config_path",
    "default_urdf_path",
    "demo_scenario",
    "derivation",
    "euler",
    "flow_field",
    "flow_parts",
    "frame_pose",
    "ground_depth",
    "load_config",
    "load_depth",
    "load_scenario",
    "locate",
    "motion_blur",
    "point_position",
    "point_velocity",
    "run_check",
    "sample_scenarios",
    "track_flight",
]
