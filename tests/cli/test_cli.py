"""The command line, through main(argv) and through a subprocess; every bad input is one line."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.scenario import Scenario

from conftest import assert_close

STATE = {
    "body": {"position": [1.0, -2.0, 30.0], "rpy": [0.1, -0.2, 0.7],
             "linear_velocity": [5.0, 1.0, -0.5], "angular_velocity": [0.2, -0.3, 0.4]},
    "gimbal": {"yaw": 0.3, "pitch": 0.5, "yaw_rate": 0.2, "pitch_rate": -0.1},
    "point": {"position": [30.0, 10.0, 0.0], "velocity": [1.0, 0.0, 0.0]},
}


def write(tmp_path, obj, name="state.json"):
    path = tmp_path / name
    path.write_text(obj if isinstance(obj, str) else json.dumps(obj))
    return str(path)


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_velocity_json_has_the_documented_keys_and_numbers(tmp_path, capsys, rig):
    code, out, err = run(["velocity", write(tmp_path, STATE), "--json"], capsys)
    assert code == 0, err
    res = json.loads(out)
    cam = res["camera"]
    assert set(cam) == {"frame", "position", "rotation", "twist_local", "twist_world_aligned",
                        "twist_spatial"}  # no twist_world (0.1's key, retired in 0.3.0)
    for key in ("twist_local", "twist_world_aligned", "twist_spatial"):
        assert set(cam[key]) == {"linear", "angular"}
    assert set(res["point"]) >= {"position_camera", "velocity_camera", "position_optical",
                                 "velocity_optical"}
    assert "velocity_camera" in res["hand_derivation"]
    assert isinstance(res["max_abs_difference"], float)
    assert set(res["image"]) >= {"pixel", "pixel_velocity", "depth", "interaction_matrix"}
    assert res["max_abs_difference"] < 1e-12
    # the numbers are the library's
    sc = Scenario.from_dict(STATE)
    m = gp.camera_motion(rig, sc.state)
    assert_close(cam["position"], m.camera.p_f_w, 1e-15, "position")
    assert_close(cam["rotation"], m.camera.R_wf, 1e-15, "rotation rows")
    assert_close(cam["twist_local"]["linear"], m.camera.v_f_f, 1e-15, "v in C")
    assert_close(cam["twist_world_aligned"]["linear"], m.camera.v_f_w, 1e-15,
                 "v of C's origin in W")
    assert_close(cam["twist_world_aligned"]["angular"], m.camera.omega_f_w, 1e-15, "omega in W")
    assert_close(cam["twist_spatial"]["linear"], m.camera.v_f_w + np.cross(m.camera.p_f_w,
                 m.camera.omega_f_w), 1e-13, "spatial: the point at W's origin")
    assert_close(res["point"]["velocity_camera"], gp.point_velocity(m, sc.p_i_w, sc.v_i_w),
                 1e-15, "point velocity")
    assert_close(res["hand_derivation"]["velocity_camera"], res["point"]["velocity_camera"],
                 1e-12, "hand vs Pinocchio")


def test_velocity_text_and_quaternion_input(tmp_path, capsys):
    state = json.loads(json.dumps(STATE))
    del state["body"]["rpy"]
    state["body"]["quaternion"] = [0.0, 0.0, 0.0, 1.0]
    del state["point"]["velocity"]
    code, out, err = run(["velocity", write(tmp_path, state)], capsys)
    assert code == 0, err
    assert "C_pdot_i" in out and "hand derivation" in out


def test_demo_runs_with_no_arguments(capsys):
    code, out, err = run(["demo"], capsys)
    assert code == 0, err
    for text in ("stabilizer S at B_t_S", "twist in C (LOCAL)", "C_pdot_i",
                 "max |Pinocchio - hand derivation|"):
        assert text in out
    diff = float(out.split("C_p_i, C_pdot_i: ")[1].split()[0])
    assert diff < 1e-12


def test_check_passes_and_reports_json(capsys):
    code, out, err = run(["check", "--samples", "50", "--seed", "7", "--json"], capsys)
    assert code == 0, err
    rep = json.loads(out)
    assert rep["passed"] and rep["samples"] == 50 and rep["seed"] == 7
    assert rep["routes"] == ["pinocchio", "closed_form", "adjoint", "batch", "hotpath"]
    assert {c["quantity"] for c in rep["comparisons"]} >= {"R_wc", "omega_c_w", "v_c_w",
                                                           "p_i_c", "pdot_i_c"}
    assert rep["mode"] == "follow" and not rep["skipped_modes"]
    assert [o["mode"] for o in rep["other_modes"]] == ["lock", "none"]
    assert all(o["passed"] and "closed_form" not in o["routes"] for o in rep["other_modes"])
    code, out, err = run(["check", "--samples", "20"], capsys)
    assert code == 0 and "all differences within tolerance" in out
    for mode in ("follow", "lock", "none"):
        assert f"gimbalpin check, {mode} mode" in out
    code, out, err = run(["check", "--samples", "20", "--mode", "lock", "--json"], capsys)
    rep = json.loads(out)
    assert code == 0 and rep["mode"] == "lock" and rep["other_modes"] == []


def test_check_exit_code_is_one_when_a_difference_exceeds_tolerance(capsys, monkeypatch):
    from gimbalpin.routes import check

    monkeypatch.setattr(check, "TOL_FD", 1e-16)  # impossible: FD cannot be that exact
    code, out, _ = run(["check", "--samples", "5"], capsys)
    assert code == 1 and "FAIL" in out


def test_help_explains_frames_and_units(capsys):
    for argv in (["--help"], ["velocity", "--help"], ["check", "--help"], ["demo", "--help"]):
        code, out, _ = run(argv, capsys)
        assert code == 0
        assert "frames and units" in out and "rad/s" in out and "z up" in out


def _bad_states():
    def mod(path, value):
        s = json.loads(json.dumps(STATE))
        node = s
        for k in path[:-1]:
            node = node[k]
        if value is KeyError:
            del node[path[-1]]
        else:
            node[path[-1]] = value
        return s

    return {
        "missing key": (mod(["body", "position"], KeyError), "body.position"),
        "missing point": (mod(["point"], KeyError), "point"),
        "short vector": (mod(["body", "linear_velocity"], [1, 2]), "body.linear_velocity"),
        "NaN": ('{"body": {"position": [0, 0, NaN], "rpy": [0, 0, 0]}, '
                '"gimbal": {"yaw": 0, "pitch": 0}, "point": {"position": [1, 1, 1]}}',
                "body.position"),
        "infinity": ('{"body": {"position": [0, 0, 0], "rpy": [0, 0, 1e999]}, '
                     '"gimbal": {"yaw": 0, "pitch": 0}, "point": {"position": [1, 1, 1]}}',
                     "body.rpy"),
        "NaN gimbal": (mod(["gimbal", "yaw_rate"], "nan"), "gimbal.yaw_rate"),
        "zero quaternion": (mod(["body"], {"position": [0, 0, 0],
                                           "quaternion": [0, 0, 0, 0]}), "zero quaternion"),
        "non-unit quaternion": (mod(["body"], {"position": [0, 0, 0],
                                               "quaternion": [0, 0, 0, 2]}), "norm 2"),
        "not a rotation": (mod(["body"], {"position": [0, 0, 0],
                                          "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}),
                           "body.rotation"),
        "unknown key": (mod(["gimbal", "yaw_rat"], 1.0), "gimbal.yaw_rat"),
        "not an object": ("[1, 2, 3]", "JSON object"),
        "invalid JSON": ('{"body": ', "invalid JSON"),
        "singular": (mod(["body", "rpy"], [0.1, 1.5707963267948966, 0.3]), "singular"),
    }


@pytest.mark.parametrize("case", sorted(_bad_states()))
def test_bad_state_files_give_one_line_and_exit_2(tmp_path, capsys, case):
    content, needle = _bad_states()[case]
    code, out, err = run(["velocity", write(tmp_path, content)], capsys)
    assert code == 2, (case, out, err)
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert needle in lines[0] and "Traceback" not in err


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["velocity", "/nonexistent/state.json"], "no such file"),
        (["velocity", "."], "folder"),
        (["check", "--samples", "0"], "positive integer"),
        (["check", "--seed", "x"], "integer"),
        (["frobnicate"], "invalid choice"),
        ([], "required"),
    ],
)
def test_bad_arguments_give_one_line(capsys, argv, needle):
    code, out, err = run(argv, capsys)
    assert code == 2
    assert len(err.strip().splitlines()) == 1, err
    assert needle in err


def test_bad_urdfs_give_one_line(tmp_path, capsys):
    state = write(tmp_path, STATE)
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name=")
    cases = {
        str(tmp_path / "nope.urdf"): "no such file",
        str(bad): "not valid XML",
    }
    renamed = tmp_path / "renamed.urdf"
    renamed.write_text(gp.default_urdf_path().read_text().replace('"gimbal_pitch"', '"tilt"'))
    cases[str(renamed)] = "no joint named 'gimbal_pitch'"
    semantic = tmp_path / "semantic.urdf"
    semantic.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>"
                        "<parent link='a'/><child link='missing'/></joint></robot>")
    cases[str(semantic)] = "joint 'j' names the child link 'missing'"
    odd = tmp_path / "odd.urdf"
    odd.write_text("<robot name='x'><link name='a'/><link name='b'/><joint name='j' "
                   "type='spinny'><parent link='a'/><child link='b'/></joint></robot>")
    cases[str(odd)] = "Pinocchio could not build"
    for path, needle in cases.items():
        code, out, err = run(["velocity", state, "--urdf", path], capsys)
        assert code == 2, err
        assert len(err.strip().splitlines()) == 1, err
        assert needle in err
    code, _, err = run(["velocity", state, "--urdf", str(renamed)], capsys)
    assert "tilt" in err and "gimbal_yaw" in err


def _subprocess(*args, **kw):
    env = dict(os.environ)
    env.pop("GIMBALPIN_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "gimbalpin", *args], capture_output=True,
                          text=True, env=env, timeout=120, **kw)


def test_subprocess_velocity_and_errors(tmp_path):
    path = write(tmp_path, STATE)
    proc = _subprocess("velocity", path, "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["max_abs_difference"] < 1e-12
    bad = write(tmp_path, {"body": {"position": [0, 0, 0]}}, "bad.json")
    proc = _subprocess("velocity", bad)
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    bad_urdf = tmp_path / "semantic.urdf"
    bad_urdf.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>"
                        "<parent link='a'/><child link='missing'/></joint></robot>")
    proc = _subprocess("velocity", path, "--urdf", str(bad_urdf))
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr  # urdfdom's noise captured


def test_console_script_demo():
    exe = os.path.join(os.path.dirname(sys.executable), "gimbalpin")
    if not os.path.exists(exe):
        pytest.skip("console script not installed in this environment")
    proc = subprocess.run([exe, "demo"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "C_pdot_i" in proc.stdout


def test_velocity_json_is_valid_for_a_point_behind_the_camera(tmp_path, capsys):
    state = json.loads(json.dumps(STATE))
    state["point"]["position"] = [-30.0, -10.0, 60.0]  # behind and above
    code, out, err = run(["velocity", write(tmp_path, state), "--json"], capsys)
    assert code == 0, err
    res = json.loads(out)  # strict JSON: no NaN
    assert res["image"]["behind_camera"] is True and res["image"]["pixel"] is None


def test_velocity_on_a_rig_without_the_notes_geometry(tmp_path, capsys):
    from gimbalpin.model.build import GimbalParams, build_rig, write_rig

    text, settings = build_rig(GimbalParams(stabilizer_order="pitch-roll"))
    _, cfg = write_rig(text, settings, tmp_path, "pr")
    code, out, err = run(["velocity", write(tmp_path, STATE), "--config", str(cfg), "--json"],
                         capsys)
    assert code == 0, err
    res = json.loads(out)
    assert res["hand_derivation"]["applies"] is False
    assert res["hand_derivation"]["velocity_camera"] is None
    assert res["max_abs_difference"] is None
    assert "not the child of the previous joint" in res["hand_derivation"]["reason"]
    code, out, _ = run(["velocity", write(tmp_path, STATE), "--config", str(cfg)], capsys)
    assert code == 0 and "hand derivation: does not apply" in out


@pytest.mark.parametrize("body, gimbal, said", [
    ({"position": [0, 0, 30], "quaternion": [1, 0, 0, 0]}, {}, "body.quaternion = [1, 0, 0, 0]"),
    ({"position": [0, 0, 30], "rpy": [0, 5, 30]}, {}, "body.rpy[2] = 30.0 rad"),
])
def test_a_value_in_the_wrong_convention_is_one_warning_line_and_the_result(tmp_path, capsys,
                                                                            body, gimbal, said):
    state = {**STATE, "body": body, "gimbal": {**STATE["gimbal"], **gimbal}}
    code, out, err = run(["velocity", write(tmp_path, state), "--json"], capsys)
    assert code == 0, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"gimbalpin velocity: warning: {said}"), err
    assert json.loads(out)["max_abs_difference"] < 1e-12  # computed as given
