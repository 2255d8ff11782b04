"""The rig: a URDF loaded once into a Pinocchio model, with its roles resolved to ids.

A :class:`Rig` is built once (parsing, name look-ups, index tables, a Pinocchio ``Data``
buffer) and then reused for any number of states. It is not thread-safe: each thread should
use its own rig (``Rig.copy()``).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .conventions import DEFAULT_RIG_NAMES
from .errors import InputFileError, MissingNameError, RigError

if TYPE_CHECKING:
    from .state import State

__all__ = ["JointSlot", "Rig", "default_urdf_path"]

_JOINT_ROLES = ("stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch")
_FRAME_ROLES = ("base_link", "stabilizer_frame", "camera_frame", "optical_frame")
_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_AXIS_OF = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
            "JointModelRZ": (0.0, 0.0, 1.0)}


def default_urdf_path() -> Path:
    """Path of the bundled default rig ``uav_gimbal.urdf`` (inside the installed package)."""
    path = Path(str(resources.files("gimbalpin") / "urdf" / "uav_gimbal.urdf"))
    if not path.is_file():  # pragma: no cover - a broken installation
        raise InputFileError(str(path), "the bundled default rig is missing; reinstall gimbalpin")
    return path


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Capture what C++ code (urdfdom) writes to file descriptor 2, so the CLI stays one line."""
    out: list[str] = []
    try:
        fd = 2
        saved = os.dup(fd)
    except OSError:  # pragma: no cover - no stderr at all
        yield out
        return
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), fd)
        try:
            yield out
        finally:
            os.dup2(saved, fd)
            os.close(saved)
            tmp.seek(0)
            out.extend(tmp.read().decode("utf-8", "replace").splitlines())


@dataclass(frozen=True)
class JointSlot:
    """Where one 1-dof joint of the rig lives in Pinocchio's vectors.

    Attributes:
        name: joint name in the URDF.
        joint_id: Pinocchio joint index.
        idx_q: index of its angle in the configuration vector q.
        idx_v: index of its rate in the velocity vector v.
        axis: unit rotation axis, expressed in the joint's own frame, shape (3,).
        lower: lower position limit [rad] (from the URDF).
        upper: upper position limit [rad].
    """

    name: str
    joint_id: int
    idx_q: int
    idx_v: int
    axis: tuple[float, float, float]
    lower: float
    upper: float


class Rig:
    """A UAV + stabilizer + gimbal + camera, as a Pinocchio model with named roles.

    The model's root is a free-flyer: configuration q = [p_b_w (3), quaternion of R_wb
    [x, y, z, w] (4), one angle per revolute joint], velocity v = [R_wb^T v_b_w (3),
    omega_b_b (3), one rate per joint] (Pinocchio's free-flyer velocity is expressed in the body).

    Attributes:
        model: the ``pinocchio.Model``.
        data: a ``pinocchio.Data`` buffer reused by every computation on this rig.
        names: role -> URDF name (see :data:`gimbalpin.conventions.DEFAULT_RIG_NAMES`).
        joints: role -> :class:`JointSlot` for the four revolute roles.
        frame_ids: role -> Pinocchio frame id for the frame roles.
        source: where the model was read from.
    """

    def __init__(
        self, model: pin.Model, names: Mapping[str, str] | None = None, source: str = ""
    ) -> None:
        self.model = model
        self.data = model.createData()
        self.source = source
        self.names = dict(DEFAULT_RIG_NAMES if names is None else names)
        missing_roles = [r for r in (*_JOINT_ROLES, *_FRAME_ROLES) if r not in self.names]
        if missing_roles:
            raise RigError(f"rig names lack the role(s) {missing_roles}")
        joint_names = [str(n) for n in model.names[1:]]
        frame_names = [f.name for f in model.frames]
        self.joints: dict[str, JointSlot] = {}
        for role in _JOINT_ROLES:
            name = self.names[role]
            if not model.existJointName(name):
                raise MissingNameError("joint", name, joint_names, source)
            jid = model.getJointId(name)
            jmodel = model.joints[jid]
            kind = jmodel.shortname()
            if kind not in _REVOLUTE:
                raise RigError(
                    f"joint {name!r} (role {role}) must be revolute with one angle; "
                    f"Pinocchio made it {kind} (a 'continuous' joint has no limits: use "
                    "'revolute' with limits)"
                )
            axis = _AXIS_OF.get(kind) or tuple(float(a) for a in jmodel.extract().axis)
            self.joints[role] = JointSlot(
                name=name, joint_id=jid, idx_q=jmodel.idx_q, idx_v=jmodel.idx_v,
                axis=axis,  # type: ignore[arg-type]
                lower=float(model.lowerPositionLimit[jmodel.idx_q]),
                upper=float(model.upperPositionLimit[jmodel.idx_q]),
            )
        self.frame_ids: dict[str, int] = {}
        for role in _FRAME_ROLES:
            name = self.names[role]
            if not model.existFrame(name):
                raise MissingNameError("frame", name, frame_names, source)
            self.frame_ids[role] = model.getFrameId(name)
        if model.frames[self.frame_ids["base_link"]].parentJoint != 1:
            raise RigError(
                f"link {self.names['base_link']!r} must be the root link (carried by the "
                "free-flyer); it is not"
            )
        # Index arrays used in the hot path, built once.
        self.stabilizer_v = np.array(
            [self.joints["stabilizer_roll"].idx_v, self.joints["stabilizer_pitch"].idx_v]
        )
        self._q0 = pin.neutral(model)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_urdf(cls, path: str | os.PathLike[str], names: Mapping[str, str] | None = None) -> Rig:
        """Load a rig from a URDF file, adding a free-flyer root.

        Args:
            path: the URDF file.
            names: role -> name mapping; default: the default rig's names.

        Raises:
            InputFileError: the file is missing or unreadable.
            RigError: the file is not a valid URDF.
            MissingNameError: a named joint or frame is absent (the message lists those present).
        """
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise InputFileError(str(path), "no such file (give the path of a URDF file)") from None
        except IsADirectoryError:
            raise InputFileError(str(path), "is a folder, not a URDF file") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise InputFileError(str(path), f"cannot be read ({exc})") from None
        return cls.from_urdf_string(text, names=names, source=str(path))

    @classmethod
    def from_urdf_string(
        cls, xml: str, names: Mapping[str, str] | None = None, source: str = "<string>"
    ) -> Rig:
        """Load a rig from URDF text (see :meth:`from_urdf`)."""
        try:
            root = ET.fromstring(xml)
        except ET.ParseError as exc:
            raise RigError(f"{source}: not valid XML ({exc})") from None
        if root.tag != "robot":
            raise RigError(f"{source}: not a URDF (root element <{root.tag}>, expected <robot>)")
        with _captured_stderr() as messages:
            try:
                model = pin.buildModelFromXML(xml, pin.JointModelFreeFlyer())
            except (ValueError, RuntimeError) as exc:
                err = exc
            else:
                err = None
        if err is not None:
            detail = next((m.strip() for m in messages if m.strip()), str(err))
            raise RigError(f"{source}: Pinocchio could not build a model ({detail})")
        return cls(model, names=names, source=source)

    @classmethod
    def default(cls) -> Rig:
        """The bundled default rig, ``urdf/uav_gimbal.urdf``."""
        return cls.from_urdf(default_urdf_path())

    def copy(self) -> Rig:
        """A rig sharing the (read-only) model, with its own Data buffer."""
        new = object.__new__(Rig)
        new.__dict__.update(self.__dict__)
        new.data = self.model.createData()
        return new

    # ------------------------------------------------------------------ geometry
    def placement_in_body(self, role: str, q: np.ndarray | None = None) -> pin.SE3:
        """Placement of a frame role relative to B at configuration ``q`` (default: neutral).

        Returns:
            ``pin.SE3`` B_M_F: rotation taking F coordinates to B and F's origin in B [m].
        """
        q = self._q0 if q is None else q
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, q)
        oMb = data.oMf[self.frame_ids["base_link"]]
        return oMb.actInv(data.oMf[self.frame_ids[role]])

    def note_geometry(self) -> np.ndarray:
        """The stabilizer offset B_t_S if this rig has the note's geometry, else raise RigError.

        The note's closed form (:mod:`gimbalpin.derivation`) applies when: B is the root joint's
        frame; stabilizer roll (axis x) -> pitch (axis y) -> gimbal yaw (axis z) -> gimbal
        pitch (axis y) form a chain; only the first joint's placement is offset (by B_t_S, no
        rotation); and S and C are the bodies of the stabilizer pitch and gimbal pitch joints.

        Returns:
            (3,) B_t_S = B_t_C, expressed in B [m].
        """
        model = self.model
        chain = ["stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch"]
        axes = {"stabilizer_roll": (1.0, 0.0, 0.0), "stabilizer_pitch": (0.0, 1.0, 0.0),
                "gimbal_yaw": (0.0, 0.0, 1.0), "gimbal_pitch": (0.0, 1.0, 0.0)}
        reasons = []
        parent = 1
        for i, role in enumerate(chain):
            slot = self.joints[role]
            if model.parents[slot.joint_id] != parent:
                reasons.append(f"{slot.name!r} is not the child of the previous joint in the chain")
            if not np.allclose(slot.axis, axes[role], atol=1e-12):
                reasons.append(f"{slot.name!r} has axis {list(slot.axis)}, the note's is "
                               f"{list(axes[role])}")
            M = model.jointPlacements[slot.joint_id]
            if not np.allclose(M.rotation, np.eye(3), atol=1e-12):
                reasons.append(f"{slot.name!r} has a rotated origin")
            if i > 0 and not np.allclose(M.translation, 0.0, atol=1e-12):
                reasons.append(f"{slot.name!r} has an offset origin (the note has C at S's origin)")
            parent = slot.joint_id
        for role, joint_role in (("base_link", None), ("stabilizer_frame", "stabilizer_pitch"),
                                 ("camera_frame", "gimbal_pitch")):
            frame = model.frames[self.frame_ids[role]]
            want = 1 if joint_role is None else self.joints[joint_role].joint_id
            if frame.parentJoint != want or not frame.placement.isIdentity(1e-12):
                reasons.append(f"frame {frame.name!r} is not the body frame of its joint")
        if reasons:
            raise RigError(
                "the note's closed form does not apply to this rig: " + "; ".join(reasons)
            )
        return model.jointPlacements[self.joints["stabilizer_roll"].joint_id].translation.copy()

    def configuration(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio (q, v) of a state, with the stabilizer solved (see :mod:`.stabilizer`).

        Returns:
            q: (nq,) configuration; v: (nv,) velocity, layout as in the class docstring.
        """
        from .stabilizer import solve_configuration  # local: stabilizer needs a built Rig

        return solve_configuration(self, state)

    def describe(self) -> str:
        """A few lines saying what this rig is (joints, offsets, limits)."""
        t_bs = self.placement_in_body("stabilizer_frame").translation
        lines = [
            f"rig: {self.source or 'in-memory model'}",
            f"  model {self.model.name!r}: nq = {self.model.nq}, nv = {self.model.nv}, "
            f"{self.model.njoints - 1} joints (free-flyer root + {self.model.njoints - 2})",
            f"  stabilizer offset B_t_S = [{t_bs[0]:+.4f}, {t_bs[1]:+.4f}, {t_bs[2]:+.4f}] m",
        ]
        for role, slot in self.joints.items():
            lines.append(
                f"  {role:<17} joint {slot.name!r:<20} axis {list(slot.axis)} "
                f"limits [{np.degrees(slot.lower):+.1f}, {np.degrees(slot.upper):+.1f}] deg"
            )
        lines.append(
            f"  frames: body {self.names['base_link']!r}, S {self.names['stabilizer_frame']!r}, "
            f"C {self.names['camera_frame']!r}, optical {self.names['optical_frame']!r}"
        )
        return "\n".join(lines)
