"""gimbalpin velocity on a 3-axis head: the head's joints in place of the stabilizer's, the
camera's attitude the commanded one, the closed form said not to apply."""

from __future__ import annotations

import json

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.cli import main
from head3_rigs import HEAD3_CONFIG, commanded

STATE = {"body": {"position": [0, 0, 30], "rpy": [0.1, -0.05, 0.6],
                  "linear_velocity": [8, 0, 0], "angular_velocity": [0.1, 0.2, 0.05]},
         "gimbal": {"yaw": 0.2, "pitch": 0.7, "roll": 0.03, "yaw_rate": 0.1,
                    "pitch_rate": -0.05, "roll_rate": 0.02},
         "point": {"position": [20, 10, 0]}}


def test_velocity_json_on_the_bundled_head(tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(STATE))
    code = main(["velocity", "--config", str(HEAD3_CONFIG), str(path), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0
    assert "stabilizer" not in out and out["head"]["order"] == "yaw-roll-pitch"
    rig = gp.Rig.from_config(HEAD3_CONFIG)
    state = gp.State.from_dict(STATE)
    q, v = rig.engine.solver.qv(state)
    for role in ("yaw", "roll", "pitch"):
        slot = rig.joints[f"gimbal_{role}"]
        assert out["head"][role] == q[slot.idx_q] and out["head"][f"{role}_rate"] == v[slot.idx_v]
    np.testing.assert_allclose(out["camera"]["rotation"], commanded(state, "follow"), rtol=0,
                               atol=1e-12)
    assert out["hand_derivation"]["applies"] is False


def test_velocity_text_names_the_head_joints(tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(json.dumps(STATE))
    assert main(["velocity", "--config", str(HEAD3_CONFIG), str(path)]) == 0
    out = capsys.readouterr().out
    assert "3-axis head (yaw-roll-pitch) joints: yaw " in out
    assert "hand derivation: does not apply (a 3-axis head has no stabilizer" in out


def test_aim_on_the_bundled_head_puts_the_target_on_the_axis_with_the_image_level(
        tmp_path, capsys):
    import pinocchio as pin

    path = tmp_path / "s.json"
    path.write_text(json.dumps(STATE))
    assert main(["aim", "--config", str(HEAD3_CONFIG), str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["joints"]) == {"gimbal_yaw", "gimbal_roll", "gimbal_pitch", "gimbal_yaw_rate",
                                  "gimbal_roll_rate", "gimbal_pitch_rate"}
    assert set(out["rate_limits"]) == {"gimbal_yaw", "gimbal_roll", "gimbal_pitch"}
    assert out["yaw_free"] is False and out["rates_within_limits"] is True
    # the printed gimbal block pasted back: the target on O's axis, O's x axis horizontal
    pasted = dict(STATE, gimbal=out["gimbal"])
    rig = gp.Rig.from_config(HEAD3_CONFIG)
    q, _ = rig.engine.solver.qv(gp.State.from_dict(pasted))
    data = rig.model.createData()
    pin.framesForwardKinematics(rig.model, data, q)
    M = data.oMf[rig.frame_ids["optical_frame"]]
    P = M.rotation.T @ (np.array(STATE["point"]["position"], float) - M.translation)
    assert np.hypot(P[0], P[1]) / np.linalg.norm(P) < 1e-9 and P[2] > 0
    assert abs(M.rotation[2, 0]) < 1e-9 and abs(out["gimbal"]["roll"]) < 1e-12


def test_series_on_a_3_axis_head_writes_the_head_joints_in_place_of_the_stabilizer(tmp_path):
    """The results CSV of a head: its three joints' angles (the core's, row by row) where a
    2-axis rig writes the stabilizer's, the camera's twist as the reference path's."""
    import csv as csv_module

    from gimbalpin.flight.series import HEAD_RESULT_COLUMNS, STATE_COLUMNS
    from gimbalpin.motion.kinematics import camera_motion

    rows = ["0,0,0,30,0,0,0.3,0.9539392014169456,1,0,0,0.1,0,0.2,0.5,0.4,0.1,0",
            "0.1,0.1,0,30,0,0,0.31,0.9507365565008536,1,0,0,0,0.1,0,0.52,0.41,0,0.2"]
    path = tmp_path / "s.csv"
    path.write_text(",".join(STATE_COLUMNS) + "\n" + "\n".join(rows) + "\n")
    out = tmp_path / "o.csv"
    png = tmp_path / "o.png"
    assert main(["series", str(path), "--point", "5", "0", "0", "--config", str(HEAD3_CONFIG),
                 "--out", str(out), "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # the head's joints plotted
    table = list(csv_module.DictReader(out.open()))
    assert set(HEAD_RESULT_COLUMNS) <= set(table[0]) and "stabilizer_roll" not in table[0]
    rig = gp.Rig.from_config(HEAD3_CONFIG)
    for line, row in zip(rows, table, strict=True):
        v = [float(x) for x in line.split(",")]
        state = gp.State.from_quaternion(v[1:4], v[4:8], v[8:11], v[11:14], gimbal_yaw=v[14],
                                         gimbal_pitch=v[15], gimbal_yaw_rate=v[16],
                                         gimbal_pitch_rate=v[17])
        q, _ = rig.engine.solver.qv(state)
        for role in ("yaw", "roll", "pitch"):
            assert float(row[f"head_{role}"]) == pytest.approx(
                q[rig.joints[f"gimbal_{role}"].idx_q], abs=1e-12)
        tw = camera_motion(rig, state).camera.twist_local
        got = [float(row[f"camera_twist_local_{k}_{a}"]) for k in ("linear", "angular")
               for a in "xyz"]
        np.testing.assert_allclose(got, tw, rtol=0, atol=1e-12)
