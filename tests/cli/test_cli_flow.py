"""``gimbalpin flow``: the numbers of the library, depth files, outputs, one-line errors."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.sensor.blur import motion_blur
from gimbalpin.sensor.depth_files import load_depth
from gimbalpin.sensor.flow import flow_field, flow_parts
from gimbalpin.sensor.ground import ground_depth

STATE = {
    "body": {"position": [1.0, -2.0, 30.0], "rpy": [0.1, -0.2, 0.7],
             "linear_velocity": [5.0, 1.0, -0.5], "angular_velocity": [0.2, -0.3, 0.4]},
    "gimbal": {"yaw": 0.3, "pitch": 0.2, "yaw_rate": 0.2, "pitch_rate": -0.1},
}


def no_constants(name):
    raise AssertionError(f"JSON has {name}")


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def state(tmp_path):
    path = tmp_path / "state.json"
    path.write_text(json.dumps(STATE))
    return str(path)


@pytest.fixture(scope="module")
def motion():
    rig = gp.Rig.default()
    return rig, gp.camera_motion(rig, gp.State.from_dict(STATE))


def test_ground_json_is_the_library_and_valid_json(state, capsys, motion, tmp_path):
    rig, m = motion
    out_npz = tmp_path / "f.npz"
    code, out, err = run(["flow", state, "--ground-height", "0", "--exposure", "0.002",
                          "--json", "--out", str(out_npz)], capsys)
    assert code == 0, err
    res = json.loads(out, parse_constant=no_constants)  # no NaN or Infinity tokens
    depth = ground_depth(m, 0.0)
    flow = flow_field(m, depth)
    valid = np.isfinite(flow).all(axis=-1)
    assert 0 < res["image"]["valid_pixels"] == int(valid.sum()) < valid.size  # horizon in view
    speed = np.linalg.norm(flow[valid], axis=-1)
    assert res["speed"]["flow"]["max"] == pytest.approx(float(speed.max()), rel=1e-12)
    assert res["speed"]["flow"]["median"] == pytest.approx(float(np.median(speed)), rel=1e-12)
    assert res["exposure_for_one_pixel"] == pytest.approx(1 / float(speed.max()), rel=1e-12)
    blur = motion_blur(flow_parts(m, depth), 0.002)
    assert res["blur"]["max"] == pytest.approx(blur.max, rel=1e-12)
    assert res["blur"]["worst_pixel"] == list(blur.worst_pixel)
    with np.load(out_npz, allow_pickle=False) as z:
        assert set(z.files) >= {"flow", "rotational", "translational", "depth", "blur"}
        np.testing.assert_array_equal(z["flow"], flow)
        np.testing.assert_array_equal(z["depth"], depth)
        np.testing.assert_allclose(z["rotational"] + z["translational"], flow, rtol=1e-12,
                                   atol=1e-9)


def test_text_output_and_a_state_with_a_point(tmp_path, capsys):
    path = tmp_path / "s.json"
    path.write_text(json.dumps({**STATE, "point": {"position": [1, 2, 0]}}))
    code, out, err = run(["flow", str(path), "--ground-height", "-1.5"], capsys)
    assert code == 0, err
    assert "flow speed:" in out and "rotational speed:" in out and "px/s" in out


def test_depth_npy_and_png_give_the_library_flow(state, capsys, motion, tmp_path):
    from PIL import Image

    rig, m = motion
    rng = np.random.default_rng(0)
    mm = rng.integers(0, 20000, (1080, 1920), dtype=np.uint16)  # 0: no depth
    png = tmp_path / "depth.png"
    Image.fromarray(mm).save(png)
    metres = mm.astype(np.float32) / np.float32(1000.0)
    npy = tmp_path / "depth.npy"
    np.save(npy, metres.astype(">f4"))  # another byte order is read as numbers
    for src in (png, npy):
        out = tmp_path / f"{src.stem}-{src.suffix[1:]}.npz"
        code, _, err = run(["flow", state, "--depth", str(src), "--out", str(out)], capsys)
        assert code == 0, err
        with np.load(out) as z:
            assert z["flow"].dtype == np.float32
            np.testing.assert_array_equal(z["depth"], metres)
            np.testing.assert_array_equal(z["flow"], flow_field(m, metres))
            assert np.isnan(z["flow"][mm == 0]).all()
    assert load_depth(png).dtype == np.float32


def test_plot_is_drawn(state, capsys, tmp_path):
    png = tmp_path / "flow.png"
    code, out, err = run(["flow", state, "--ground-height", "0", "--plot", str(png)], capsys)
    assert code == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f"wrote {png}" in out
    assert not list(tmp_path.glob(".*tmp*"))


def _bad_depth_files(tmp_path):
    from PIL import Image

    files = {}

    def npy(name, arr, **kw):
        files[name] = tmp_path / f"{name}.npy"
        np.save(files[name], arr, **kw)

    npy("wrong-shape", np.ones((100, 100), np.float32))
    npy("transposed", np.ones((1920, 1080), np.float32))
    npy("three-d", np.ones((1080, 1920, 1), np.float32))
    npy("integer", np.ones((1080, 1920), np.uint16))
    npy("complex", np.ones((1080, 1920), np.complex64))
    npy("objects", np.array([{"a": 1}] * 4, dtype=object), allow_pickle=True)
    raw = tmp_path / "pickle.npy"
    raw.write_bytes(pickle.dumps(np.ones((1080, 1920))))
    files["pickle"] = raw
    cut = tmp_path / "truncated.npy"
    np.save(cut, np.ones((1080, 1920), np.float32))
    cut.write_bytes(cut.read_bytes()[:5000])
    files["truncated"] = cut
    files["text"] = tmp_path / "depth.txt"
    files["text"].write_text("1 2 3\n")
    files["empty"] = tmp_path / "empty.npy"
    files["empty"].write_bytes(b"")
    for name, img in (("8-bit", Image.new("L", (1920, 1080))),
                      ("rgb", Image.new("RGB", (1920, 1080))),
                      ("small-16-bit", Image.fromarray(np.ones((10, 20), np.uint16)))):
        files[name] = tmp_path / f"{name}.png"
        img.save(files[name])
    broken = tmp_path / "broken.png"
    Image.fromarray(np.ones((1080, 1920), np.uint16)).save(broken)
    broken.write_bytes(broken.read_bytes()[:200])
    files["broken"] = broken
    files["folder"] = tmp_path / "a-folder.npy"
    files["folder"].mkdir()
    files["missing"] = tmp_path / "missing.npy"
    return files


NEEDLES = {"wrong-shape": "100x100", "transposed": "1080x1920", "three-d": "2-D",
           "integer": "uint16", "complex": "complex64", "objects": "pickle",
           "pickle": "neither", "truncated": "not a readable .npy", "text": "neither",
           "empty": "neither", "8-bit": "8-bit grayscale", "rgb": "RGB",
           "small-16-bit": "20x10", "broken": "not a readable PNG", "folder": "folder",
           "missing": "no such file"}


def test_bad_depth_files_are_one_line_and_nothing_is_written(state, capsys, tmp_path):
    files = _bad_depth_files(tmp_path)
    assert set(files) == set(NEEDLES)
    out, plot = tmp_path / "o.npz", tmp_path / "o.png"
    for name, path in files.items():
        code, stdout, err = run(["flow", state, "--depth", str(path), "--out", str(out),
                                 "--plot", str(plot)], capsys)
        assert code == 2, (name, err)
        assert err.count("\n") == 1 and err.startswith("gimbalpin flow: error:"), (name, err)
        assert NEEDLES[name] in err, (name, err)
        assert str(path) in err or name == "folder", (name, err)
        assert not out.exists() and not plot.exists() and stdout == ""
    assert not list(tmp_path.glob(".*tmp*"))


def test_other_bad_inputs(state, capsys, tmp_path, monkeypatch):
    out = tmp_path / "o.npz"
    for argv, needle in (
            (["--ground-height", "0", "--exposure", "0"], "--exposure"),
            (["--ground-height", "0", "--exposure", "-1"], "--exposure"),
            (["--ground-height", "nan"], "ground-height"),
            (["--ground-height", "0", "--plot", str(tmp_path / "no" / "f.png")], "folder"),
            (["--ground-height", "0", "--out", str(tmp_path / "no" / "f.npz")], "folder")):
        code, _, err = run(["flow", state, *argv, "--out", str(out)]
                           if "--out" not in argv else ["flow", state, *argv], capsys)
        assert code == 2 and needle in err and err.count("\n") == 1, (argv, err)
        assert not out.exists()
    code, _, err = run(["flow", state], capsys)  # neither scene
    assert code == 2 and "--ground-height" in err
    code, _, err = run(["flow", state, "--ground-height", "0", "--depth", "x.npy"], capsys)
    assert code == 2 and "not allowed" in err
    bad = tmp_path / "bad.json"
    bad.write_text('{"body": {"position": [0, 0, 1]}}')
    code, _, err = run(["flow", str(bad), "--ground-height", "0"], capsys)
    assert code == 2 and "body" in err
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # not installed
    code, _, err = run(["flow", state, "--ground-height", "0", "--plot",
                        str(tmp_path / "p.png"), "--out", str(out)], capsys)
    assert code == 2 and 'gimbalpin[plot]' in err and not out.exists()


def test_no_valid_pixel_is_null_not_nan(tmp_path, capsys):
    """A plane 70 m above a camera that looks 34 deg down: no ray meets it."""
    down = {"body": {**STATE["body"], "rpy": [0, 0, 0], "angular_velocity": [0, 0, 0.1]},
            "gimbal": {"yaw": 0.0, "pitch": 0.6}}
    path = tmp_path / "down.json"
    path.write_text(json.dumps(down))
    code, out, err = run(["flow", str(path), "--ground-height", "100", "--json",
                          "--exposure", "0.01"], capsys)
    assert code == 0, err
    res = json.loads(out, parse_constant=no_constants)
    assert res["image"]["valid_pixels"] == 0
    assert res["speed"]["flow"]["max"] is None and res["speed"]["worst_pixel"] is None
    assert res["blur"]["max"] is None and res["exposure_for_one_pixel"] is None


def test_the_subprocess_contract(state, tmp_path):
    bad = tmp_path / "bad.npy"
    np.save(bad, np.ones((3, 3)))
    r = subprocess.run([sys.executable, "-m", "gimbalpin", "flow", state, "--depth", str(bad),
                        "--out", str(tmp_path / "x.npz")], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert not (tmp_path / "x.npz").exists()


def test_the_text_states_the_speed_for_one_pixel_or_why_there_is_none(state, capsys, motion):
    """Never 'a camera speed of undefined': the library's number, or its reason in words."""
    rig, m = motion
    parts = flow_parts(m, ground_depth(m, 0.0))
    for exposure in ("0.0002", "0.5"):
        blur = motion_blur(parts, float(exposure))
        code, out, err = run(["flow", state, "--ground-height", "0", "--exposure", exposure],
                             capsys)
        assert code == 0, err
        last = out.strip().splitlines()[-1]
        assert "undefined" not in last
        if blur.speed_for_one_pixel is not None:
            assert f"camera speed of {blur.speed_for_one_pixel:.4g} m/s" in last
        else:
            assert f"no camera speed for one pixel of blur: {blur.speed_reason}" in last
    assert motion_blur(parts, 0.5).speed_for_one_pixel is None  # both branches were seen
    assert motion_blur(parts, 0.0002).speed_for_one_pixel is not None
