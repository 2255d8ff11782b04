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

from . import derivation, euler
from .batch import BatchKinematics, BatchResult, batch_motion
from .check import CheckReport, run_check, sample_scenarios
from .composition import ComposedMotion, composed_motion
from .config import RigConfig, config_template, load_config
from .errors import (
    GimbalpinError,
    InputFileError,
    InvalidInputError,
    MissingNameError,
    RigError,
    SingularityError,
)
from .kinematics import CameraMotion, FrameMotion, camera_motion, frame_pose, frame_twist
from .pipeline import Pipeline
from .points import point_position, point_velocity
from .rig import (
    JointLimitError,
    NoteGeometry,
    Rig,
    RigSettings,
    default_config_path,
    default_urdf_path,
)
from .scenario import Scenario, demo_scenario, load_scenario
from .stabilizer import STABILIZER_SINGULARITY_TOL
from .state import State, StateBatch
from .urdfio import GimbalpinWarning, MissingMeshWarning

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
