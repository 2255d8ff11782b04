"""``aim --pixel U V`` and ``locate`` through the rig's camera model (a lens in its config's
[camera]): the answer pasted back into ``velocity`` images the point at the pixel and holds it
still; the located point re-projects onto its pixel through the lens; bad pixels are one line,
exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

import gimbalpin as gp
from cli_runs import one_line_error, run_json, write
from gimbalpin.cli import main
from gimbalpin.motion import lens
from gimbalpin.motion.optics import image_motion

LENS = {"fx": 900.0, "fy": 900.0, "cx": 960.0, "cy": 540.0, "width": 1920, "height": 1080,
        "model": "plumb_bob", "coefficients": [-0.2, 0.05, 0.001, -0.0005, 0.0]}
FOLDED = dict(LENS, fx=500.0, fy=500.0, coefficients=[-0.3, 0.0, 0.0, 0.0])  # folds at 351 px
STATE = {"body": {"position": [0, 0, 30], "rpy": [0.17, 0.09, 0.70],
                  "linear_velocity": [6.1, 5.1, 0.5], "angular_velocity": [0.05, -0.02, 0.15]},
         "gimbal": {"yaw": 0.3, "pitch": 0.9, "yaw_rate": 0.2, "pitch_rate": -0.1},
         "point": {"position": [20, 28, 0], "velocity": [1.0, -0.5, 0.0]}}


def config(tmp_path, camera, name="lens.toml"):
    """The bundled rig's config with this [camera]."""
    text = gp.default_config_path().read_text().replace(
        'urdf = "', f'urdf = "{gp.default_urdf_path().parent}/')
    lines = [f"{k} = {json.dumps(v)}" for k, v in camera.items()]
    path = tmp_path / name
    path.write_text(text + "\n[camera]\n" + "\n".join(lines) + "\n")
    return str(path)


@pytest.mark.parametrize("pixel", [(1500.0, 300.0), (100.0, 900.0), (960.0, 540.0)])
def test_aim_at_a_pixel_pastes_back_imaged_there_and_still(tmp_path, capsys, pixel):
    cfg = config(tmp_path, LENS)
    argv = ["aim", write(tmp_path, STATE), "--config", cfg, "--pixel", *map(str, pixel)]
    res = run_json(capsys, [*argv, "--json"])
    assert res["pixel"] == list(pixel) and res["check"]["pixel_error"] <= 1e-9
    back = dict(STATE, gimbal=res["gimbal"])
    out = run_json(capsys, ["velocity", write(tmp_path, back, "b.json"), "--config", cfg,
                            "--json"])
    assert out["image"]["intrinsics"]["model"] == "plumb_bob"
    assert out["image"]["pixel"] == pytest.approx(list(pixel), abs=1e-9)
    assert out["image"]["pixel_velocity"] == pytest.approx([0.0, 0.0], abs=1e-6)
    # independently: the target's pixel through the lens at the pasted state
    rig = gp.Rig.from_config(cfg)
    s = gp.State.from_dict(back)
    P = gp.point_position(gp.camera_motion(rig, s), STATE["point"]["position"], "optical")
    assert np.max(np.abs(lens.project(rig.intrinsics, P).uv - pixel)) <= 1e-9
    assert res["target"]["range"] == pytest.approx(float(np.linalg.norm(P)), rel=1e-12)
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert f"held at pixel ({pixel[0]:g}, {pixel[1]:g})" in text and "pixel error" in text


def test_aim_without_a_pixel_is_unchanged_and_says_so(tmp_path, capsys):
    path = write(tmp_path, STATE)
    plain = run_json(capsys, ["aim", path, "--json"])
    assert plain["pixel"] is None and plain["check"]["pixel_error"] is None
    k = gp.Rig.default().intrinsics
    centre = run_json(capsys, ["aim", path, "--json", "--pixel", str(k.cx), str(k.cy)])
    assert centre["gimbal"] == plain["gimbal"] and centre["joints"] == plain["joints"]
    assert centre["mavlink"] == plain["mavlink"]
    assert main(["aim", path]) == 0
    assert "along the optical axis" in capsys.readouterr().out


def test_aim_bad_pixels_are_one_line_errors(tmp_path, capsys):
    path = write(tmp_path, STATE)
    cfg = config(tmp_path, LENS)
    one_line_error(capsys, ["aim", path, "--config", cfg, "--pixel", "1920", "10"],
                   "pixel", "inside the 1920x1080 image", "(1920, 10)")
    one_line_error(capsys, ["aim", path, "--config", cfg, "--pixel", "nan", "10"], "--pixel")
    one_line_error(capsys, ["aim", path, "--config", cfg, "--pixel", "10"], "--pixel")
    one_line_error(capsys, ["aim", path, "--config", config(tmp_path, FOLDED, "f.toml"),
                            "--pixel", "1900", "1000"], "pixel", "valid radius", "(1900, 1000)")
    # the point 10 deg from the nadir: a pixel whose ray is 25 deg off the centre column is
    # beyond a yaw-pitch gimbal's reach (its image's rows stay level)
    below = dict(STATE, body=dict(STATE["body"], rpy=[0, 0, 0.2]),
                 point={"position": [0.03 + 30 * 0.1763, 0.0, 0.0]})
    one_line_error(capsys, ["aim", write(tmp_path, below, "n.json"), "--pixel", "1457",
                            "540"], "pixel", "no joint angles image it there", "(1457, 540)")


def test_locate_through_the_lens_reprojects_onto_the_pixel(tmp_path, capsys):
    cfg = config(tmp_path, LENS)
    looking = dict(STATE, gimbal={"yaw": 0.3, "pitch": 0.9, "yaw_rate": 0.2, "pitch_rate": -0.1})
    res = run_json(capsys, ["locate", write(tmp_path, looking), "--config", cfg, "--pixel",
                            "1800", "1000", "--pixel-rate", "10", "-5", "--json"])
    rig = gp.Rig.from_config(cfg)
    m = gp.camera_motion(rig, gp.State.from_dict(looking))
    im = image_motion(m, res["point"]["position"], res["point"]["velocity"])
    assert np.max(np.abs(im.uv[0] - [1800, 1000])) <= 1e-9
    assert np.max(np.abs(im.uv_dot[0] - [10, -5])) <= 1e-9
    pinhole = run_json(capsys, ["locate", write(tmp_path, looking), "--pixel", "1800", "1000",
                                "--json"])  # the lens moves the point by metres at the corner
    assert np.linalg.norm(np.subtract(pinhole["point"]["position"],
                                      res["point"]["position"])) > 1.0
    one_line_error(capsys, ["locate", write(tmp_path, looking), "--config",
                            config(tmp_path, FOLDED, "f.toml"), "--pixel", "1900", "1000"],
                   "pixel", "valid radius", "(1900, 1000)")
    one_line_error(capsys, ["locate", write(tmp_path, looking), "--pixel", "-0.6", "3"],
                   "pixel", "-0.5 <= u < 1919.5")
