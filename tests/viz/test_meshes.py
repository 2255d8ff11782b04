"""Meshes that are not meshes (``gimbalpin.viz.meshes``): the probe names what is not one, and
the viewer draws a placeholder for each (a text file named .stl, a folder, /dev/null, a FIFO),
in a CLI subprocess with a deadline and a memory limit."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest

import gimbalpin as gp

DEADLINE = 60.0  # [s] per subprocess; a refusal takes well under a second


posix_only = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs and /dev")


def _limit_memory() -> None:  # in the child: a regression reading without bound fails fast
    resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))


def _run_child(argv: list[str], cwd: Path) -> tuple[int | None, str, str, float]:
    t0 = time.monotonic()
    try:
        r = subprocess.run([sys.executable, "-m", "gimbalpin", *argv], cwd=cwd,
                           capture_output=True, text=True, timeout=DEADLINE,
                           preexec_fn=_limit_memory, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as exc:
        return None, str(exc.stdout or ""), str(exc.stderr or ""), time.monotonic() - t0
    return r.returncode, r.stdout, r.stderr, time.monotonic() - t0


# ------------------------------------------------------------------ meshes that are not meshes

STL = ("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0.1 0 0\nvertex 0 0.1 0\n"
       "endloop\nendfacet\nendsolid t\n")


def test_the_mesh_probe_loads_meshes_and_names_what_is_not_one(tmp_path):
    from gimbalpin.viz.meshes import MeshProbe

    good, text = tmp_path / "good.stl", tmp_path / "text.stl"
    good.write_text(STL)
    text.write_text("hello, not a mesh\n")
    probe = MeshProbe()
    assert probe(good) is None
    assert "STL" in probe(text)
    assert "larger than the viewer's limit" in MeshProbe(max_bytes=10)(good)


@posix_only
def test_view_draws_placeholders_for_files_that_are_not_meshes(tmp_path):
    """A text file named .stl (or .dae), a folder, /dev/null and a FIFO as meshes: the HTML is
    written, each is a placeholder with a MissingMeshWarning, and the good mesh is drawn."""
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    (meshes / "text.stl").write_text("hello, not a mesh\n")
    (meshes / "bad.dae").write_text("<not collada")
    (meshes / "folder.stl").mkdir()
    os.mkfifo(meshes / "fifo.stl")
    (meshes / "good.stl").write_text(STL)
    boxes = ['<geometry><box size="0.20 0.12 0.07"/></geometry>']
    text = gp.default_urdf_path().read_text()
    names = ["meshes/text.stl", "meshes/bad.dae", "meshes/folder.stl", "/dev/null",
             "meshes/fifo.stl", "meshes/good.stl"]
    visual = "".join(f'<visual><geometry><mesh filename="{n}"/></geometry></visual>'
                     for n in names)
    assert text.count(boxes[0]) == 1
    text = text.replace('<link name="camera_optical_frame"/>',
                        f'<link name="camera_optical_frame">{visual}</link>', 1)
    urdf = tmp_path / "meshy.urdf"
    urdf.write_text(text)
    html = tmp_path / "v.html"
    code, out, err, seconds = _run_child(["view", "--urdf", str(urdf), "--html", str(html),
                                          "--static"], tmp_path)
    assert code == 0, err
    assert html.is_file() and "internal error" not in err and "Traceback" not in err
    warned = [line for line in err.splitlines() if line.strip()]
    assert all(line.startswith("gimbalpin view: warning: ") for line in warned), err
    assert len(warned) == 2, err  # not found (said once, at load), not loadable: a line each
    assert "not loadable meshes" in err
    assert "text.stl" in err and "bad.dae" in err and "good.stl" not in err
    for n in ("folder.stl", "/dev/null", "fifo.stl"):
        assert n in err  # missing: not regular files
