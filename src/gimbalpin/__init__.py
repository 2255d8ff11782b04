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

__version__ = "0.1.0"

from . import _legacy, euler
from .configuration.stabilizer import STABILIZER_SINGULARITY_TOL
from .errors import (
    GimbalpinError,
    InputFileError,
    InvalidInputError,
    MissingNameError,
    RigError,
    SingularityError,
)
from .model.config import RigConfig, config_template, load_config
from .model.rig import (
    JointLimitError,
    NoteGeometry,
    Rig,
    RigSettings,
    default_config_path,
    default_urdf_path,
)
from .model.urdf_io import GimbalpinWarning, MissingMeshWarning
from .motion.batch import BatchKinematics, BatchResult, batch_motion
from .motion.kinematics import CameraMotion, FrameMotion, camera_motion, frame_pose, frame_twist
from .motion.pipeline import Pipeline
from .motion.points import point_position, point_velocity
from .routes import derivation
from .routes.check import CheckReport, run_check, sample_scenarios
from .routes.composition import ComposedMotion, composed_motion
from .scenario import Scenario, demo_scenario, load_scenario
from .state import State, StateBatch

_legacy.install()  # gimbalpin 0.1's module paths (gimbalpin.optics, ...) keep working, warned


def __getattr__(name: str) -> object:
    """``gimbalpin.<old module>`` of version 0.1: the new module, with a DeprecationWarning."""
    if name in _legacy.MOVED_MODULES:
        return _legacy.moved_module(name)
    raise AttributeError(f"module 'gimbalpin' has no attribute {name!r}")


__all__ = [
    "BatchKinematics",
    "BatchResult",
    "CameraMotion",
    "CheckReport",
    "ComposedMotion",
    "FrameMotion",
    "GimbalpinError",
    "GimbalpinWarning",
    "InputFileError",
    "InvalidInputError",
    "JointLimitError",
    "MissingMeshWarning",
    "MissingNameError",
    "NoteGeometry",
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
    "__version__",
    "batch_motion",
    "camera_motion",
    "composed_motion",
    "config_template",
    "default_config_path",
    "default_urdf_path",
    "demo_scenario",
    "derivation",
    "euler",
    "frame_pose",
    "frame_twist",
    "load_config",
    "load_scenario",
    "point_position",
    "point_velocity",
    "run_check",
    "sample_scenarios",
]
