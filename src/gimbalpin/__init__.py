"""gimbalpin: kinematics of a camera on a stabilized 2-axis gimbal carried by a UAV.

Load a rig once, then for any state get the camera's pose and twist (Pinocchio) and the
velocity of world points in the camera frame; the note's hand derivation and finite
differences check every number. Frames and conventions: README, "Frames and conventions".

The top level holds what most users need: the rig, states, the motion paths (one state, a
batch, the pipeline), points, and the errors. The jobs built on them live in their
subpackages and are imported where used: :mod:`gimbalpin.sensor` (``aim``, ``locate``, flow,
blur, depth), :mod:`gimbalpin.flight` (logs, ``track``), :mod:`gimbalpin.routes` (the note's
derivation and the check of every path), :mod:`gimbalpin.viz` (meshcat).

Example:
    >>> import gimbalpin as gp
    >>> rig = gp.Rig.default()
    >>> state = gp.State.from_rpy([0, 0, 30], [0.1, 0.05, 0.7], linear_velocity=[8, 0, 0])
    >>> motion = gp.camera_motion(rig, state)
    >>> gp.point_velocity(motion, [20.0, 28.0, 0.0]).shape
    (3,)
"""

__version__ = "0.3.0"

from .configuration import STABILIZER_SINGULARITY_TOL, JointSolution
from .errors import (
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
from .model.camera import Intrinsics
from .model.rig_file import RigFile, config_template, load_config
from .model.settings import RigSettings, default_config_path, default_urdf_path
from .motion.batch import BatchMotion, batch_motion
from .motion.batch_frames import BatchFrame
from .motion.engine import Engine, Rig, configure
from .motion.kinematics import CameraMotion, FrameMotion, camera_motion, frame_pose
from .motion.pipeline import Pipeline
from .motion.points import point_position, point_velocity
from .state import State, StateBatch

__all__ = [
    "BatchFrame",
    "BatchMotion",
    "CameraMotion",
    "Engine",
    "FrameMotion",
    "GimbalpinError",
    "GimbalpinWarning",
    "InputFileError",
    "Intrinsics",
    "InvalidInputError",
    "JointLimitError",
    "JointSolution",
    "MissingDependencyError",
    "MissingMeshWarning",
    "MissingNameError",
    "Pipeline",
    "Rig",
    "RigError",
    "RigFile",
    "RigSettings",
    "STABILIZER_SINGULARITY_TOL",
    "SingularityError",
    "State",
    "StateBatch",
    "__version__",
    "batch_motion",
    "camera_motion",
    "config_template",
    "configure",
    "default_config_path",
    "default_urdf_path",
    "frame_pose",
    "load_config",
    "point_position",
    "point_velocity",
]
