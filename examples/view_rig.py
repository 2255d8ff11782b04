"""See the rig, the camera and the point's motion in a browser (meshcat).

Writes a self-contained HTML file (opens offline) of the built-in manoeuvre, and, with --png and
a headless Chromium on the machine, a screenshot of it (the README's picture is made this way).

Run:  python examples/view_rig.py [OUT.html] [--png OUT.png]
For a live viewer instead, run `gimbalpin view` and open the URL it prints.
"""

import argparse
import tempfile
from pathlib import Path

import gimbalpin as gp
from gimbalpin.viz.browser import find_chromium, screenshot
from gimbalpin.viz.meshcat_layer import RigView, new_visualizer
from gimbalpin.viz.scene import LEGEND, builtin_manoeuvre, scene_frame, view_scenario


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("html", nargs="?", default=str(Path(tempfile.mkdtemp()) / "view.html"))
    parser.add_argument("--png", help="also write a screenshot (needs Chromium)")
    args = parser.parse_args()

    rig = gp.Rig.default()
    sc = view_scenario()                                  # a hovering quad, a ground mark
    view = RigView(new_visualizer(), rig, frustum_depth=1.2)
    first = scene_frame(rig, sc.state, sc.p_i_w, sc.v_i_w)
    frames = [(t, scene_frame(rig, s, sc.p_i_w, None)) for t, s in builtin_manoeuvre(6.0, 25)]
    view.animate(frames, fps=25)                          # roll/pitch/yaw + gimbal sweep
    view.show(first)                                      # and start from the scenario's state
    view.set_view(target=[0.9, 1.5, 1.1], eye=[-1.5, -1.0, 2.9])
    path = view.write_html(args.html)
    print(f"wrote {path}: open it in a browser")
    print(f"point depth along the optical axis: {first.point_depth:.2f} m")
    if args.png:
        if find_chromium() is None:
            print("no Chromium here: no screenshot")
        else:
            print(f"wrote {screenshot(path, args.png, (960, 600), virtual_time_ms=300)}")
    print("legend:", ", ".join(f"{k} #{colour:06x}" for k, (colour, _) in LEGEND.items()))


if __name__ == "__main__":
    main()
