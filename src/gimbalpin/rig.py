"""The rig: a URDF loaded once into a Pinocchio model, with its roles resolved to ids.

A :class:`Rig` is built once (parsing, name look-ups, index tables, a Pinocchio ``Data``
buffer) and then reused for any number of states. It is not thread-safe: each thread should
use its own rig (``Rig.copy()``).

Roles (see README, "Frames and conventions"): ``base_link`` (frame B, the root link),
``stabilizer_roll`` and ``stabilizer_pitch`` (the two revolute joints that level S, in either
order along the chain), ``stabilizer_frame`` (S), ``gimbal_yaw`` and ``gimbal_pitch`` (revolute),
``camera_frame`` (C, any frame carried by the gimbal) and ``optical_frame`` (O; when a rig has
none, gimbalpin adds ``<camera>_optical`` with the ROS optical rotation). Every other joint of
the URDF (rotors, landing gear) is held at a fixed value (default: its neutral value) and never
moves.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from .conventions import DEFAULT_RIG_NAMES, R_CO_OPTICAL
from .errors import InputFileError, InvalidInputError, MissingNameError, RigError
from .urdfio import check_untrusted_xml, read_urdf_text, warn_missing_meshes

if TYPE_CHECKING:
    from .state import State

__all__ = [
    "STABILIZER_MODES",
    "JointLimitError",
    "JointSlot",
    "NoteGeometry",
    "Rig",
    "RigSettings",
    "default_config_path",
    "default_urdf_path",
]

#: Stabilizer modes (see RigSettings.stabilizer_mode).
STABILIZER_MODES = ("follow", "lock", "none")
JOINT_ROLES = ("stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch")
FRAME_ROLES = ("base_link", "stabilizer_frame", "camera_frame", "optical_frame")
_AXIS_OF = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
            "JointModelRZ": (0.0, 0.0, 1.0)}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
_LIMIT_TOL = 1e-12


class JointLimitError(InvalidInputError):
    """A gimbal angle lies outside its joint's URDF limits."""

    def __init__(self, field: str, joint: str, value: float, lower: float, upper: float) -> None:
        self.joint = joint
        self.value = value
        self.lower = lower
        self.upper = upper
        super().__init__(
            field,
            f"an angle within the limits of joint {joint!r}, [{lower:.6g}, {upper:.6g}] rad "
            f"([{math.degrees(lower):.1f}, {math.degrees(upper):.1f}] deg); to allow it, load the "
            "rig with enforce_limits=False ([limits] enforce = false in the config)",
            f"{value:.6g} rad ({math.degrees(value):.1f} deg)",
        )


def default_urdf_path() -> Path:
    """Path of the bundled default rig ``uav_gimbal.urdf`` (inside the installed package)."""
    return _bundled("uav_gimbal.urdf")


def default_config_path() -> Path:
    """Path of the bundled default rig's config ``uav_gimbal.toml`` (beside its URDF)."""
    return _bundled("uav_gimbal.toml")


def _bundled(name: str) -> Path:
    path = Path(str(resources.files("gimbalpin") / "urdf" / name))
    if not path.is_file():  # pragma: no cover - a broken installation
        raise InputFileError(str(path), "a bundled file is missing; reinstall gimbalpin")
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
    """Where one 1-dof revolute joint of the rig lives in Pinocchio's vectors.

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


@dataclass(frozen=True)
class NoteGeometry:
    """The parameters of the note's closed form on a rig that has the note's geometry.

    Attributes:
        t_bs: (3,) stabilizer offset B_t_S = B_t_G, expressed in B [m].
        R_gc: (3, 3) rotation of the camera frame C relative to the gimbal pitch link G (the
            note's C); identity on the default rig.
        t_gc: (3,) C's origin in G [m]; zero on the default rig.
    """

    t_bs: np.ndarray
    R_gc: np.ndarray
    t_gc: np.ndarray


@dataclass(frozen=True)
class RigSettings:
    """How a URDF serves as a rig (what a config file says).

    Attributes:
        names: role -> URDF name; ``optical_frame`` may be None (one is then added).
        held: joint name -> value [rad or m] for joints the rig does not use (default neutral).
        enforce_limits: refuse gimbal angles outside the URDF limits.
        stabilizer_mode: ``"follow"`` (the note: S level, keeping the body's yaw), ``"lock"``
            (S level, the camera's heading held in the world: at gimbal yaw alpha the gimbal
            yaw link heads ``lock_yaw + alpha``) or ``"none"`` (no stabilizer: its joints at
            zero, S rigid on the body, as on an FPV drone).
        lock_yaw: the world heading held in lock mode [rad].
        camera: camera intrinsics (a later issue's optics), as given, or None.
        package_dirs: folders where ``package://`` mesh paths are looked up (for drawing).
    """

    names: Mapping[str, str | None] = field(default_factory=lambda: dict(DEFAULT_RIG_NAMES))
    held: Mapping[str, float] = field(default_factory=dict)
    enforce_limits: bool = True
    stabilizer_mode: str = "follow"
    lock_yaw: float = 0.0
    camera: Mapping[str, Any] | None = None
    package_dirs: tuple[str, ...] = ()


class Rig:
    """A UAV + stabilizer + gimbal + camera, as a Pinocchio model with named roles.

    The model's root is a free-flyer: configuration q = [p_b_w (3), quaternion of R_wb
    [x, y, z, w] (4), joint values], velocity v = [R_wb^T v_b_w (3), omega_b_b (3), joint rates]
    (Pinocchio's free-flyer velocity is expressed in the body).

    Attributes:
        model: the ``pinocchio.Model``.
        data: a ``pinocchio.Data`` buffer reused by every computation on this rig.
        settings: the :class:`RigSettings` it was built with.
        names: role -> URDF (or added) name.
        joints: role -> :class:`JointSlot` for the four revolute roles.
        frame_ids: role -> Pinocchio frame id for the frame roles.
        source: where the model was read from.
    """

    def __init__(
        self, model: pin.Model, settings: RigSettings | None = None, source: str = ""
    ) -> None:
        settings = RigSettings() if settings is None else settings
        self.settings = settings
        self.model = model
        self.source = source
        self.urdf_path: Path | None = None
        self.urdf_text: str | None = None
        names = dict(settings.names)
        optional = ("optical_frame", "stabilizer_frame")
        missing_roles = [r for r in (*JOINT_ROLES, *FRAME_ROLES)
                         if names.get(r) is None and r not in optional]
        if missing_roles:
            raise RigError(f"the rig's names lack the role(s) {missing_roles}")
        if settings.stabilizer_mode not in STABILIZER_MODES:
            raise InvalidInputError("stabilizer.mode", f"one of {list(STABILIZER_MODES)}",
                                    repr(settings.stabilizer_mode))
        self.joints = {role: self._joint_slot(role, str(names[role])) for role in JOINT_ROLES}
        if len({s.joint_id for s in self.joints.values()}) != len(JOINT_ROLES):
            raise RigError("the four joint roles must name four different joints")
        frame_names = [f.name for f in model.frames]
        if names.get("stabilizer_frame") is None:  # default: child link of the inner joint
            names["stabilizer_frame"] = self._inner_stabilizer_link()
        self.frame_ids: dict[str, int] = {}
        for role in FRAME_ROLES:
            name = names.get(role)
            if name is None:  # no optical frame: add the ROS one to the camera frame
                name = f"{names['camera_frame']}_optical"
                names[role] = name
                if not model.existFrame(name):
                    cam = model.frames[self.frame_ids["camera_frame"]]
                    model.addFrame(pin.Frame(
                        name, cam.parentJoint, self.frame_ids["camera_frame"],
                        cam.placement * pin.SE3(R_CO_OPTICAL.copy(), np.zeros(3)),
                        pin.FrameType.OP_FRAME,
                    ))
            elif not model.existFrame(name):
                raise MissingNameError("frame", name, frame_names, source)
            self.frame_ids[role] = model.getFrameId(name)
        self.names: dict[str, str] = {k: str(v) for k, v in names.items()}
        self._check_structure()
        self.data = model.createData()
        self._q0 = self._held_configuration(settings.held)
        self.stabilizer_v = np.array(
            [self.joints["stabilizer_roll"].idx_v, self.joints["stabilizer_pitch"].idx_v]
        )
        from .stabilizer import stabilizer_geometry  # needs the slots above

        self.stabilizer = stabilizer_geometry(self)

    # ------------------------------------------------------------------ validation
    def _inner_stabilizer_link(self) -> str:
        model = self.model
        roll, pitch = self.joints["stabilizer_roll"], self.joints["stabilizer_pitch"]
        inner = pitch if roll.joint_id in model.supports[pitch.joint_id] else roll
        for f in model.frames:
            if f.type == pin.FrameType.BODY and f.parentJoint == inner.joint_id:
                return str(f.name)
        raise RigError(f"joint {inner.name!r} has no child link to serve as the stabilizer "
                       "frame; name one with roles.stabilizer_frame")  # pragma: no cover

    def _joint_slot(self, role: str, name: str) -> JointSlot:
        model = self.model
        if not model.existJointName(name):
            fixed = [f.name for f in model.frames if f.type == pin.FrameType.FIXED_JOINT]
            if name in fixed:
                raise RigError(
                    f"joint {name!r} (role {role}) is a fixed joint in the URDF; the role needs "
                    "a revolute joint"
                )
            raise MissingNameError("joint", name, [str(n) for n in model.names[1:]], self.source)
        jid = model.getJointId(name)
        jmodel = model.joints[jid]
        kind = jmodel.shortname()
        if kind in _AXIS_OF:
            axis = np.array(_AXIS_OF[kind])
        elif kind == "JointModelRevoluteUnaligned":
            axis = np.array(jmodel.extract().axis, dtype=float)
            if not np.all(np.isfinite(axis)) or np.linalg.norm(axis) < 1e-9:
                raise RigError(f"joint {name!r} (role {role}) has a zero rotation axis; give "
                               "<axis xyz=...> a non-zero direction")
            axis = axis / np.linalg.norm(axis)
        else:
            what = ("prismatic" if kind in _PRISMATIC else
                    "continuous (revolute without limits)" if kind.startswith("JointModelRUB")
                    else kind)
            raise RigError(
                f"joint {name!r} (role {role}) must be revolute (type=\"revolute\" with "
                f"limits); it is {what}"
            )
        return JointSlot(
            name=name, joint_id=jid, idx_q=jmodel.idx_q, idx_v=jmodel.idx_v,
            axis=(float(axis[0]), float(axis[1]), float(axis[2])),
            lower=float(model.lowerPositionLimit[jmodel.idx_q]),
            upper=float(model.upperPositionLimit[jmodel.idx_q]),
        )

    def _check_structure(self) -> None:
        model = self.model
        base = model.frames[self.frame_ids["base_link"]]
        if base.parentJoint != 1 or not base.placement.isIdentity(1e-12):
            raise RigError(
                f"link {self.names['base_link']!r} must be the root link of the URDF (the one "
                "the free-flyer carries)"
            )

        def support(role: str) -> set[int]:
            return set(model.supports[model.frames[self.frame_ids[role]].parentJoint])

        ids = {r: s.joint_id for r, s in self.joints.items()}
        s_support, c_support = support("stabilizer_frame"), support("camera_frame")
        for r in ("stabilizer_roll", "stabilizer_pitch"):
            if ids[r] not in s_support:
                raise RigError(f"the stabilizer frame {self.names['stabilizer_frame']!r} is not "
                               f"carried by joint {self.names[r]!r} (role {r})")
        for r in ("gimbal_yaw", "gimbal_pitch"):
            if ids[r] in s_support:
                raise RigError(f"joint {self.names[r]!r} (role {r}) lies between the body and "
                               "the stabilizer frame; the gimbal must ride on S")
        for r in JOINT_ROLES:
            if ids[r] not in c_support:
                raise RigError(f"the camera frame {self.names['camera_frame']!r} is not carried "
                               f"by joint {self.names[r]!r} (role {r})")

    def _held_configuration(self, held: Mapping[str, float]) -> np.ndarray:
        model = self.model
        q0 = pin.neutral(model)
        role_ids = {s.joint_id for s in self.joints.values()}
        for name, value in held.items():
            if not model.existJointName(name):
                raise MissingNameError("joint", name, [str(n) for n in model.names[1:]],
                                       self.source)
            jid = model.getJointId(name)
            if jid in role_ids or jid == 1:
                raise RigError(f"joint {name!r} is driven by the rig (a role or the base); it "
                               "cannot be held")
            jm = model.joints[jid]
            x = float(value)
            if not math.isfinite(x):
                raise InvalidInputError(f"joints.{name}", "a finite number", repr(value))
            if jm.nq == 1:
                q0[jm.idx_q] = x
            elif jm.nq == 2 and jm.nv == 1:  # continuous: (cos, sin)
                q0[jm.idx_q:jm.idx_q + 2] = (math.cos(x), math.sin(x))
            else:
                raise RigError(f"joint {name!r} ({jm.shortname()}) cannot be held at one value")
        return q0

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        names: Mapping[str, str | None] | None = None,
        *,
        held: Mapping[str, float] | None = None,
        enforce_limits: bool = True,
        settings: RigSettings | None = None,
    ) -> Rig:
        """Load a rig from a URDF file, adding a free-flyer root.

        Args:
            path: the URDF file.
            names: role -> name mapping; default: the default rig's names.
            held: joint name -> fixed value for joints the rig does not use.
            enforce_limits: refuse gimbal angles outside the URDF limits.
            settings: all of the above at once (overrides them).

        Raises:
            InputFileError: the file is missing or unreadable.
            RigError: the file is not a valid URDF, or cannot serve as a rig.
            MissingNameError: a named joint or frame is absent (the message lists those present).
        """
        text = read_urdf_text(path)
        if settings is None:
            settings = RigSettings(
                names=dict(DEFAULT_RIG_NAMES if names is None else names),
                held=dict(held or {}), enforce_limits=enforce_limits,
            )
        rig = cls.from_urdf_string(text, settings=settings, source=str(path))
        warn_missing_meshes(text, Path(path).parent, str(path), settings.package_dirs)
        rig.urdf_path = Path(path)
        return rig

    @classmethod
    def from_urdf_string(
        cls,
        xml: str,
        names: Mapping[str, str | None] | None = None,
        source: str = "<string>",
        *,
        settings: RigSettings | None = None,
    ) -> Rig:
        """Load a rig from URDF text (see :meth:`from_urdf`)."""
        xml = check_untrusted_xml(xml, source)  # decoded as a parser would, DTDs refused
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
                err: Exception | None = exc
            else:
                err = None
        if err is not None:
            detail = next((m.strip() for m in messages if m.strip()), str(err))
            raise RigError(f"{source}: Pinocchio could not build a model ({detail})")
        if settings is None:
            settings = RigSettings(names=dict(DEFAULT_RIG_NAMES if names is None else names))
        rig = cls(model, settings=settings, source=source)
        rig.urdf_text = xml
        return rig

    @classmethod
    def from_config(cls, path: str | os.PathLike[str]) -> Rig:
        """Load a rig from a TOML config (format: README, "Rig configs")."""
        from .config import load_config

        return load_config(path).build()

    @classmethod
    def default(cls, *, enforce_limits: bool = True) -> Rig:
        """The bundled default rig, ``urdf/uav_gimbal.urdf`` with its config."""
        from .config import load_config

        cfg = load_config(default_config_path())
        if not enforce_limits:
            cfg = cfg.replace(enforce_limits=False)
        return cfg.build()

    def copy(self) -> Rig:
        """A rig sharing the (read-only) model, with its own Data buffer."""
        new = object.__new__(Rig)
        new.__dict__.update(self.__dict__)
        new.data = self.model.createData()
        return new

    # ------------------------------------------------------------------ geometry
    @property
    def neutral(self) -> np.ndarray:
        """(nq,) the rig's rest configuration: base at the origin, held joints at their values."""
        return self._q0.copy()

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

    def check_limits(self, state: State, yaw_joint: float | None = None) -> None:
        """Raise JointLimitError if a gimbal angle is outside its URDF limits (when enforced).

        ``yaw_joint``: the yaw joint's angle when it differs from the state's alpha (lock mode).
        """
        if not self.settings.enforce_limits:
            return
        yaw = state.alpha if yaw_joint is None else yaw_joint
        yaw_field = ("gimbal.yaw" if yaw_joint is None
                     else "gimbal.yaw (joint angle to hold the lock)")
        for role, value, fld in (("gimbal_yaw", yaw, yaw_field),
                                 ("gimbal_pitch", state.beta, "gimbal.pitch")):
            s = self.joints[role]
            if not (s.lower - _LIMIT_TOL <= value <= s.upper + _LIMIT_TOL):
                raise JointLimitError(fld, s.name, value, s.lower, s.upper)

    def note_geometry(self) -> NoteGeometry:
        """The note's parameters if this rig has the note's geometry, else raise RigError.

        The note's closed form (:mod:`gimbalpin.derivation`) applies when: B is the root joint's
        frame; stabilizer roll (axis x) -> pitch (axis y) -> gimbal yaw (axis z) -> gimbal
        pitch (axis y) form a chain; only the first joint's placement is offset (by B_t_S, no
        rotation); S is the body frame of the stabilizer pitch joint. The camera frame may be
        any frame fixed to the gimbal pitch joint (a mount offset R_gc, t_gc, gimbalpin's
        extension of the note).
        """
        model = self.model
        chain = ["stabilizer_roll", "stabilizer_pitch", "gimbal_yaw", "gimbal_pitch"]
        axes = {"stabilizer_roll": (1.0, 0.0, 0.0), "stabilizer_pitch": (0.0, 1.0, 0.0),
                "gimbal_yaw": (0.0, 0.0, 1.0), "gimbal_pitch": (0.0, 1.0, 0.0)}
        reasons = []
        if self.settings.stabilizer_mode != "follow":
            reasons.append(f"the stabilizer is in {self.settings.stabilizer_mode!r} mode (the "
                           "note's is 'follow')")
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
        s_frame = model.frames[self.frame_ids["stabilizer_frame"]]
        if (s_frame.parentJoint != self.joints["stabilizer_pitch"].joint_id
                or not s_frame.placement.isIdentity(1e-12)):
            reasons.append(f"frame {s_frame.name!r} is not the body frame of the stabilizer pitch")
        c_frame = model.frames[self.frame_ids["camera_frame"]]
        if c_frame.parentJoint != self.joints["gimbal_pitch"].joint_id:
            reasons.append(f"frame {c_frame.name!r} is not fixed to the gimbal pitch joint")
        if reasons:
            more = f" (and {len(reasons) - 1} more)" if len(reasons) > 1 else ""
            raise RigError(f"the note's closed form does not apply to this rig: {reasons[0]}{more}")
        return NoteGeometry(
            t_bs=model.jointPlacements[self.joints["stabilizer_roll"].joint_id].translation.copy(),
            R_gc=c_frame.placement.rotation.copy(),
            t_gc=c_frame.placement.translation.copy(),
        )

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
        n_other = self.model.njoints - 2 - len(JOINT_ROLES)
        lines = [
            f"rig: {self.source or 'in-memory model'}",
            f"  model {self.model.name!r}: nq = {self.model.nq}, nv = {self.model.nv}, "
            f"free-flyer root + {len(JOINT_ROLES)} rig joints + {n_other} held joints",
            f"  stabilizer S at B_t_S = [{t_bs[0]:+.4f}, {t_bs[1]:+.4f}, {t_bs[2]:+.4f}] m "
            f"({self.stabilizer.order}), mode {self.settings.stabilizer_mode}",
        ]
        for role, slot in self.joints.items():
            lines.append(
                f"  {role:<17} joint {slot.name!r:<20} axis "
                f"[{', '.join(f'{a:+.3g}' for a in slot.axis)}] "
                f"limits [{math.degrees(slot.lower):+.1f}, {math.degrees(slot.upper):+.1f}] deg"
            )
        lines.append(
            f"  frames: body {self.names['base_link']!r}, S {self.names['stabilizer_frame']!r}, "
            f"C {self.names['camera_frame']!r}, optical {self.names['optical_frame']!r}"
        )
        return "\n".join(lines)
