"""The meshcat layer and the loopback server (no browser needed here)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
import warnings
from pathlib import Path

import pytest

import gimbalpin as gp
from rigs import iris_urdf

meshcat = pytest.importorskip("meshcat")

from gimbalpin.cli import main  # noqa: E402
from gimbalpin.scenario import load_scenario  # noqa: E402
from gimbalpin.viz.meshcat_layer import RigView, new_visualizer  # noqa: E402
from gimbalpin.viz.scene import scene_frame, view_scenario  # noqa: E402
from gimbalpin.viz.server import ServerError, ViewerServer  # noqa: E402

#: How long a condition may take to come true on a loaded 2-core machine [s]: the tests return
#: as soon as it holds, so a generous deadline costs nothing when the machine is idle.
LOADED_DEADLINE = 60.0


def wait_until(condition, timeout: float) -> bool:
    """True as soon as ``condition()`` holds, False if it still does not after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        if condition():
            return True
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)


def process_gone(pid: int) -> bool:
    """The process has exited (no /proc entry, or a zombie waiting for its parent)."""
    try:
        return "zombie" in Path(f"/proc/{pid}/status").read_text().lower()
    except FileNotFoundError:
        return True


def _listening_addresses(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every listening TCP socket of a process, from /proc."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for table, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        if not os.path.exists(table):
            continue
        for line in Path(table).read_text().splitlines()[1:]:
            parts = line.split()
            local, state, inode = parts[1], parts[3], parts[9]
            if state != "0A" or inode not in inodes:  # 0A = LISTEN
                continue
            hex_addr, hex_port = local.split(":")
            raw = bytes.fromhex(hex_addr)
            if v6:
                words = [raw[i:i + 4][::-1] for i in range(0, 16, 4)]
                addr = socket.inet_ntop(socket.AF_INET6, b"".join(words))
            else:
                addr = socket.inet_ntoa(raw[::-1])
            out.append((addr, int(hex_port, 16)))
    return out


def test_static_html_is_self_contained(rig):
    sc = view_scenario()
    vis = new_visualizer()
    view = RigView(vis, rig)
    view.show(scene_frame(rig, sc.state, sc.p_i_w, sc.v_i_w))
    html = view.static_html()
    assert 500_000 < len(html) < 5_000_000
    assert "MeshCat.Viewer" in html and "handle_command_bytearray" in html
    assert "<script src" not in html and "http://" not in html.split("<script>")[0]


def test_html_export_through_the_cli(tmp_path, capsys):
    out = tmp_path / "view.html"
    assert main(["view", "--html", str(out)]) == 0
    assert out.is_file() and out.stat().st_size > 500_000
    assert "self-contained" in capsys.readouterr().out
    state = tmp_path / "s.json"
    state.write_text('{"body": {"position": [0, 0, 3], "rpy": [0.1, 0, 0.5]}, '
                     '"gimbal": {"yaw": 0, "pitch": 0.6}, "point": {"position": [2, 2, 0]}}')
    assert main(["view", str(state), "--html", str(tmp_path / "s.html")]) == 0


def test_missing_mesh_draws_a_placeholder_and_warns(tmp_path, rig):
    text = gp.default_urdf_path().read_text().replace(
        '<geometry><box size="0.20 0.12 0.07"/></geometry>',
        '<geometry><mesh filename="meshes/hull.stl"/></geometry>')
    urdf = tmp_path / "r.urdf"
    urdf.write_text(text)
    with pytest.warns(gp.MissingMeshWarning):
        other = gp.Rig.from_urdf(urdf)
    with warnings.catch_warnings():  # said once, at load: drawing it does not repeat it
        warnings.simplefilter("error", gp.MissingMeshWarning)
        view = RigView(new_visualizer(), other)
    from_text = gp.Rig.from_urdf_string(text)  # no file: the drawing is the first to say it
    with pytest.warns(gp.MissingMeshWarning, match="placeholder"):
        RigView(new_visualizer(), from_text)
    names = [g.name for g in view.visual_model.geometryObjects]
    assert len(names) == len([g for g in RigView(new_visualizer(), rig).visual_model
                              .geometryObjects])


def test_iris_meshes_are_drawn_when_found(tmp_path):
    iris = iris_urdf()
    if iris is None:
        pytest.skip("example-robot-data is not installed")
    from gimbalpin.model.build import attach_gimbal
    from gimbalpin.model.settings import RigSettings

    text, settings = attach_gimbal(iris, "iris__base_link")
    path = tmp_path / "iris.urdf"
    path.write_text(text)
    share = str(iris.parents[4])
    rig = gp.Rig.from_urdf(path, settings=RigSettings(names=settings.names,
                                                      package_dirs=(share,)))
    with warnings.catch_warnings():
        warnings.simplefilter("error", gp.MissingMeshWarning)
        view = RigView(new_visualizer(), rig)
    meshes = [g for g in view.visual_model.geometryObjects if g.meshPath]
    assert len(meshes) >= 5


def test_server_listens_on_loopback_only_and_stops_cleanly():
    with ViewerServer() as server:
        pid = server.process.pid
        addrs = _listening_addresses(pid)
        assert addrs, "the server listens somewhere"
        assert all(a == "127.0.0.1" for a, _ in addrs), addrs
        port = int(server.web_url.split(":")[2].split("/")[0])
        with urllib.request.urlopen(server.web_url, timeout=10) as resp:
            assert resp.status == 200 and b"meshcat" in resp.read().lower()
        with ViewerServer() as second:  # port taken: the next free one
            assert second.web_url != server.web_url
        with pytest.raises(ServerError, match="cannot listen"):
            ViewerServer(port=port).start()
    assert server.process.poll() is not None
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", port), timeout=2).close()


def test_cli_view_serves_until_ctrl_c_and_leaves_nothing_behind(tmp_path):
    env = dict(os.environ)
    proc = subprocess.Popen([sys.executable, "-m", "gimbalpin", "view", "--static"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline()
        assert "meshcat viewer at http://127.0.0.1:" in line, (line, proc.stderr.read())
        url = line.split(" at ")[1].split()[0]
        with urllib.request.urlopen(url, timeout=10) as resp:
            assert resp.status == 200
        children = subprocess.run(["pgrep", "-f", "gimbalpin.viz.server"], capture_output=True,
                                  text=True).stdout.split()
        assert children
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
        out, err = proc.communicate()
        assert "stopped" in out and "Traceback" not in err
        port = int(url.split(":")[2].split("/")[0])
        with pytest.raises(OSError):
            socket.create_connection(("127.0.0.1", port), timeout=2).close()
        for pid in children:  # each server child ends: wait on that, not on a fixed sleep
            assert wait_until(lambda pid=pid: process_gone(int(pid)), LOADED_DEADLINE), pid
    finally:
        if proc.poll() is None:
            proc.kill()


def test_bad_input_is_reported_before_any_server_starts(tmp_path, capsys, monkeypatch):
    from gimbalpin.viz import server as server_mod

    def no_server(self):
        raise AssertionError("a server was started for bad input")

    monkeypatch.setattr(server_mod.ViewerServer, "start", no_server)
    bad = tmp_path / "bad.json"
    bad.write_text('{"body": {"position": [0, 0], "rpy": [0, 0, 0]}}')
    assert main(["view", str(bad)]) == 2
    assert "body.position" in capsys.readouterr().err
    assert main(["view", "--config", str(tmp_path / "none.toml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_server_exits_when_its_parent_is_killed_outright():
    code = ("import sys, time; from gimbalpin.viz.server import ViewerServer; "
            "s = ViewerServer().start(); print(s.process.pid, flush=True); time.sleep(60)")
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        child = int(parent.stdout.readline())
        parent.kill()  # SIGKILL: no atexit, no cleanup
        parent.wait()
        # the child polls its parent once a second; on a loaded machine that can take a while
        if not wait_until(lambda: process_gone(child), LOADED_DEADLINE):
            os.kill(child, signal.SIGKILL)
            pytest.fail("the server outlived its killed parent")
    finally:
        if parent.poll() is None:
            parent.kill()


def _commands(html):
    """The meshcat commands a self-contained HTML file replays (base64 msgpack blobs)."""
    import base64
    import re

    import umsgpack

    return [umsgpack.unpackb(base64.b64decode(b)) for b in
            re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)', html)]


def test_the_saved_view_has_the_legend_and_frames_the_readme_state(tmp_path, capsys):
    """``view STATE.json --html``: a legend line per colour, with its words and colour, and a
    viewer camera placed where the library's framing puts it."""
    import json

    import numpy as np

    from gimbalpin.viz.geometry import viewer_camera_position
    from gimbalpin.viz.scene import LEGEND, LEGEND_LINES, frustum_depth

    state = tmp_path / "s.json"
    state.write_text(json.dumps({
        "body": {"position": [0, 0, 30], "rpy": [0.17, 0.09, 0.70],
                 "linear_velocity": [6.1, 5.1, 0.5], "angular_velocity": [0.05, -0.02, 0.15]},
        "gimbal": {"yaw": 0.35, "pitch": 0.61, "yaw_rate": 0.3, "pitch_rate": -0.1},
        "point": {"position": [20, 28, 0]}}))
    out = tmp_path / "v.html"
    assert main(["view", str(state), "--html", str(out)]) == 0
    cmds = _commands(out.read_text())
    legend = {}
    for c in cmds:
        if c["type"] == "set_object" and "/gimbalpin/legend/" in c["path"]:
            item, part = c["path"].split("/gimbalpin/legend/")[1].split("/")[:2]
            obj = c["object"]
            mats = obj.get("materials", [])
            if part == "label":
                legend.setdefault(item, {})["text"] = obj["textures"][0]["text"].strip()
            else:
                legend.setdefault(item, {}).setdefault("colours", set()).add(mats[0]["color"])
    assert set(legend) == {item for item, _, _ in LEGEND_LINES}
    for item, colour, text in LEGEND_LINES:
        assert legend[item]["text"] == text
        want = {0xFF0000, 0x00FF00, 0x0000FF} if colour is None else {LEGEND[item][0]}
        assert legend[item]["colours"] == want
    # the camera: where RigView.default_view puts it for this state
    sc = load_scenario(state, require_gimbal=True)
    rig = gp.Rig.default()
    f = scene_frame(rig, sc.state, sc.p_i_w, sc.v_i_w)
    view = RigView(new_visualizer(), rig, frustum_depth=frustum_depth(f))
    target, eye = view.default_view(f)
    pos = [c["value"] for c in cmds if c["type"] == "set_property"
           and c["path"].endswith("/Cameras/default/rotated/<object>")
           and c["property"] == "position"]
    assert np.allclose(pos[-1], viewer_camera_position(target, eye), rtol=1e-12)
    rig_uv = np.array(view.rig_points(f.q))
    assert rig_uv.shape[1] == 3 and len(rig_uv) == 8 * len(view.visual_model.geometryObjects)


def test_a_far_scene_moves_the_viewer_cameras_far_plane(rig):
    from gimbalpin.viz.scene import frustum_depth

    far_state = gp.State.from_rpy([0, 0, 120.0], [0, 0, 0.3], gimbal_pitch=0.8)
    f = scene_frame(rig, far_state, [150.0, 40.0, 0.0])
    vis = new_visualizer()
    view = RigView(vis, rig, frustum_depth=frustum_depth(f))
    view.default_view(f)
    cams = [c for c in _commands(view.static_html()) if c["type"] == "set_object"
            and c["path"] == "/Cameras/default/rotated"]
    assert cams and cams[-1]["object"]["object"]["far"] > 150
    near = RigView(new_visualizer(), rig)
    sc = view_scenario()
    near.default_view(scene_frame(rig, sc.state, sc.p_i_w, sc.v_i_w))
    assert not [c for c in _commands(near.static_html()) if c["type"] == "set_object"
                and c["path"] == "/Cameras/default/rotated"]  # meshcat's own camera kept
