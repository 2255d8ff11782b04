"""The rig's model: URDF (untrusted) to a Pinocchio model with named roles, configs, builders.

Modules: :mod:`.urdf_io` (safe reading of URDF files, mesh references), :mod:`.settings`
(what a config says), :mod:`.roles` (roles resolved and checked on the model), :mod:`.chain`
(the stabilizer chain's constants), :mod:`.note` (the note's geometry), :mod:`.camera` (the
camera's intrinsics), :mod:`.lens_model` (a lens model's data and valid radius),
:mod:`.calibration` and :mod:`.calibration_text` (calibration files: ROS camera_info, OpenCV
FileStorage, Kalibr camchain), :mod:`.head` (a 3-axis head's chain), :mod:`.dynamics` (the
gimbal's motion limits), :mod:`.rig` (the :class:`~gimbalpin.model.rig.RigModel`),
:mod:`.rig_file` (TOML rig configs), :mod:`.build` (the yourdfpy rig builder and gimbal attach).
Nothing here solves a state: that is :mod:`gimbalpin.configuration`.
"""

from ..conventions import STABILIZER_MODES
from ..errors import JointLimitError
from .camera import DEFAULT_INTRINSICS, Intrinsics
from .note import NoteGeometry
from .rig import RigModel
from .rig_file import RigFile, config_template, dump_config, load_config, parse_config
from .settings import JointSlot, RigSettings, default_config_path, default_urdf_path

__all__ = [
    "DEFAULT_INTRINSICS",
    "STABILIZER_MODES",
    "Intrinsics",
    "JointLimitError",
    "JointSlot",
    "NoteGeometry",
    "RigModel",
    "RigFile",
    "RigSettings",
    "config_template",
    "default_config_path",
    "default_urdf_path",
    "dump_config",
    "load_config",
    "parse_config",
]
