"""Case (d): peers of the batch path, where installed (MuJoCo; Drake noted)."""

from __future__ import annotations

import os
import statistics

import numpy as np
import pinocchio as pin

from ..motion.engine import Rig
from ..motion.kinematics import camera_motion
from ..routes.sampling import sample_scenarios
from .timing import check_equal, time_per_call

__all__ = ["case_peers"]


def _mujoco_case(rig: Rig, repeats: int, batch_us: float) -> list[dict]:
    """MuJoCo's twist of the same chain: the URDF compiled by MuJoCo, a free joint added."""
    import mujoco

    text = rig.urdf_text or ""
    text = text.replace(f'<robot name="{rig.model.name}">',
                        f'<robot name="{rig.model.name}"><mujoco><compiler discardvisual="true" '
                        'fusestatic="false"/></mujoco>', 1)
    import tempfile

    m0 = mujoco.MjModel.from_xml_string(text)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "rig.xml")
        mujoco.mj_saveLastXML(path, m0)
        with open(path) as fh:
            xml = fh.read()
    base = rig.names["base_link"]
    xml = xml.replace(f'<body name="{base}">', f'<body name="{base}"><freejoint/>', 1)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, rig.names["camera_frame"])
    scen = sample_scenarios(rig, 300, seed=3)
    vel = np.zeros(6)
    states = []
    for s in scen:  # MuJoCo's free joint: quaternion w first, linear velocity in the world
        mo = camera_motion(rig, s.state)
        quat = pin.Quaternion(s.state.R_wb)
        qpos = np.r_[s.state.p_b_w, quat.w, quat.x, quat.y, quat.z, mo.q[7:]]
        qvel = np.r_[s.state.v_b_w, s.state.omega_b_b, mo.v[6:]]
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, bid, vel, 1)
        check_equal("(d) MuJoCo twist", np.r_[vel[3:], vel[:3]], mo.camera.twist_local)
        states.append((qpos, qvel))

    def peer() -> None:
        for qpos, qvel in states:
            d.qpos[:], d.qvel[:] = qpos, qvel
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_comVel(m, d)
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, bid, vel, 1)

    per = statistics.median(time_per_call(peer, 1) for _ in range(repeats)) / len(states)
    return [{"case": "d", "key": "d-mujoco", "what": "MuJoCo's camera twist per state (agrees "
             "to 1e-12) vs the batch path", "candidate_us_per_state": batch_us,
             "baseline_us_per_state": per * 1e6, "ratio": batch_us / (per * 1e6)}]


def case_peers(rig: Rig, repeats: int, batch_us: float) -> list[dict]:
    """(d) every peer that is installed, or a line saying it is skipped."""
    out: list[dict] = []
    try:
        __import__("pydrake")
    except ImportError:
        out.append({"case": "d", "what": "pydrake: not installed, skipped", "skipped": True})
    else:  # pragma: no cover - not installed here
        out.append({"case": "d", "what": "pydrake is installed; its rig model is not built by "
                    "this suite yet", "skipped": True})
    try:
        __import__("mujoco")
    except ImportError:
        out.append({"case": "d", "what": "mujoco: not installed, skipped", "skipped": True})
    else:
        out += _mujoco_case(rig, repeats, batch_us)
    return out

