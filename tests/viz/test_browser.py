"""The viewer in a real browser (headless Chromium): tolerant pixel statistics, no golden hashes.

These tests run in CI (``.ci/run`` installs Debian's chromium and sets
GIMBALPIN_REQUIRE_BROWSER=1, which turns a missing browser into a failure); on a machine without
Chromium they skip.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

pytest.importorskip("meshcat")
from PIL import Image  # noqa: E402  (a dependency of meshcat)

from gimbalpin.viz.browser import HeadlessBrowser, find_chromium, screenshot  # noqa: E402
from gimbalpin.viz.geometry import project_to_viewer  # noqa: E402
from gimbalpin.viz.meshcat_layer import RigView, new_visualizer  # noqa: E402
from gimbalpin.viz.scene import (  # noqa: E402
    ViewOptions,
    builtin_manoeuvre,
    scene_frame,
    view_scenario,
)
from gimbalpin.viz.server import ViewerServer  # noqa: E402

if find_chromium() is None:
    if os.environ.get("GIMBALPIN_REQUIRE_BROWSER"):
        raise RuntimeError("GIMBALPIN_REQUIRE_BROWSER is set but no Chromium is installed")
    pytest.skip("no Chromium on this machine", allow_module_level=True)

W, H = 800, 600
TARGET, EYE = np.array([0.9, 1.5, 1.2]), np.array([-1.6, -1.2, 3.2])


def pixels(path):
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def not_blank(img):
    """A rendered scene: varied colours, not one flat fill."""
    colours = len(np.unique(img.reshape(-1, 3), axis=0))
    return img.std() > 10 and colours > 200


def export(rig, tmp_path, name, show_point=True, animate=False):
    sc = view_scenario()
    view = RigView(new_visualizer(), rig, ViewOptions(show_point=show_point), frustum_depth=1.2)
    if animate:
        frames = [(t, scene_frame(rig, s, sc.p_i_w, None)) for t, s in builtin_manoeuvre(6, 25)]
        view.animate(frames, 25)
    else:
        opt = ViewOptions(show_point=show_point)
        view.show(scene_frame(rig, sc.state, sc.p_i_w, sc.v_i_w, opt))
    view.set_view(TARGET, EYE)
    return view.write_html(tmp_path / f"{name}.html"), sc


# two screenshots (~6 s); the quick set renders the live page in a browser and checks the
# exported HTML without one (test_meshcat_layer.py)
@pytest.mark.slow
def test_exported_html_renders_and_the_point_is_where_it_should_be(rig, tmp_path):
    with_point, sc = export(rig, tmp_path, "with")
    without, _ = export(rig, tmp_path, "without", show_point=False)
    a = pixels(screenshot(with_point, tmp_path / "with.png", (W, H)))
    b = pixels(screenshot(without, tmp_path / "without.png", (W, H)))
    assert not_blank(a) and not_blank(b)
    changed = np.abs(a - b).sum(axis=2) > 40
    share = changed.mean()
    assert 0 < share < 0.02, share  # the point and its arrow: a small, non-zero share
    # the expected region: around the point's and its velocity arrow's projections
    frame = scene_frame(rig, sc.state, sc.p_i_w, sc.v_i_w)
    ends = np.array([sc.p_i_w, frame.arrows["point_velocity"].tip])
    uv = project_to_viewer(ends, TARGET, EYE, W, H)
    lo, hi = uv.min(axis=0) - 15, uv.max(axis=0) + 15
    ys, xs = np.nonzero(changed)
    inside = (xs >= lo[0]) & (xs <= hi[0]) & (ys >= lo[1]) & (ys <= hi[1])
    assert inside.mean() > 0.9, (inside.mean(), lo, hi)
    px, py = np.round(uv[0]).astype(int)
    assert changed[py - 3:py + 4, px - 3:px + 4].any()  # the sphere itself is gone
    magenta = (a[..., 0] > 200) & (a[..., 1] < 80) & (a[..., 2] > 200)
    assert magenta[py - 8:py + 9, px - 8:px + 9].sum() > 10  # and was drawn magenta


# two screenshots (~7 s)
@pytest.mark.slow
def test_two_frames_of_the_animation_differ(rig, tmp_path):
    html, _ = export(rig, tmp_path, "anim", animate=True)
    early = pixels(screenshot(html, tmp_path / "early.png", (W, H), virtual_time_ms=400))
    late = pixels(screenshot(html, tmp_path / "late.png", (W, H), virtual_time_ms=2500))
    assert not_blank(early) and not_blank(late)
    moved = (np.abs(early - late).sum(axis=2) > 40).mean()
    assert moved > 0.002, moved


def test_live_server_page_renders_in_a_browser(rig):
    import contextlib
    import io

    import zmq

    with ViewerServer() as server:
        with contextlib.redirect_stdout(io.StringIO()):
            vis = new_visualizer(server.zmq_url)
        sc = view_scenario()
        view = RigView(vis, rig)
        view.show(scene_frame(rig, sc.state, sc.p_i_w, sc.v_i_w))
        view.set_view(TARGET, EYE)
        with HeadlessBrowser(server.web_url, (640, 480)):
            vis.window.zmq_socket.setsockopt(zmq.RCVTIMEO, 60_000)  # no hang if it fails
            img = np.asarray(vis.get_image().convert("RGB")).astype(int)
    assert img.shape[1] == 640
    assert not_blank(img)


# one screenshot (~3 s)
@pytest.mark.slow
def test_the_default_view_of_the_readme_state_shows_the_point_and_the_legend(rig, tmp_path):
    """The README's state, framed by default: the point (45 m away) is drawn magenta where the
    framing projects it, and each legend swatch shows its colour where its row is placed."""
    import gimbalpin as gp
    from gimbalpin.viz.geometry import legend_rows
    from gimbalpin.viz.scene import LEGEND_LINES, frustum_depth

    state = gp.State.from_dict({
        "body": {"position": [0, 0, 30], "rpy": [0.17, 0.09, 0.70],
                 "linear_velocity": [6.1, 5.1, 0.5], "angular_velocity": [0.05, -0.02, 0.15]},
        "gimbal": {"yaw": 0.35, "pitch": 0.61, "yaw_rate": 0.3, "pitch_rate": -0.1}})
    point = np.array([20.0, 28.0, 0.0])
    frame = scene_frame(rig, state, point)
    view = RigView(new_visualizer(), rig, frustum_depth=frustum_depth(frame))
    view.show(frame)
    target, eye = view.default_view(frame)
    img = pixels(screenshot(view.write_html(tmp_path / "readme.html"), tmp_path / "r.png",
                            (W, H), virtual_time_ms=1500))
    assert not_blank(img)
    px, py = np.round(project_to_viewer(point, target, eye, W, H)).astype(int)
    magenta = (img[..., 0] > 200) & (img[..., 1] < 80) & (img[..., 2] > 200)
    assert magenta[py - 6:py + 7, px - 6:px + 7].sum() >= 4, (px, py)
    poses, row = legend_rows(target, eye, len(LEGEND_LINES), 0.3, 24)
    for (item, colour, _), T in zip(LEGEND_LINES, poses, strict=True):
        if colour is None:
            continue
        u, v = np.round(project_to_viewer(T[:3, :3] @ [0.5 * row, 0, 0] + T[:3, 3],
                                          target, eye, W, H)).astype(int)
        want = np.array([(colour >> 16) & 255, (colour >> 8) & 255, colour & 255])
        patch = img[v - 2:v + 3, u - 2:u + 3].reshape(-1, 3)
        assert np.abs(patch - want).max(axis=1).min() < 40, (item, patch[0], want)
