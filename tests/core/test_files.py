"""Special and oversized files as inputs: every command that reads a file refuses a device, a
FIFO, a folder, a NUL byte in the path or a file over its limit, at once, in one line (exit 2),
and writes nothing; a mesh that exists but is not a mesh is drawn as a placeholder.

Devices and FIFOs are only ever given to a CLI subprocess with a deadline and a memory limit: a
regression then fails the test (timeout, MemoryError) instead of hanging or exhausting the
machine running the suite."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

import gimbalpin as gp
from gimbalpin import files
from gimbalpin.cli import main
from gimbalpin.files import decode_text, read_input_bytes, read_input_text
from gimbalpin.flight.replay import STATE_COLUMNS, read_px4_log, read_states_csv
from gimbalpin.model.config import load_config
from gimbalpin.model.urdf_io import MAX_URDF_BYTES, read_urdf_text
from gimbalpin.scenario import load_scenario

STATE = ('{"body": {"position": [0, 0, 0], "rpy": [0, 0, 0]}, "gimbal": {"yaw": 0, "pitch": 0}, '
         '"point": {"position": [1, 0, 0]}}')
HEADER = ",".join(STATE_COLUMNS)
DEADLINE = 60.0  # [s] per subprocess; a refusal takes well under a second
posix_only = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs and /dev")

# ------------------------------------------------------------------ files.py itself


def test_a_regular_file_is_read_whole_up_to_its_limit(tmp_path):
    f = tmp_path / "a.txt"
    f.write_bytes(b"x" * 1000)
    assert read_input_bytes(f, "a thing", 1000) == b"x" * 1000
    with pytest.raises(gp.InputFileError, match=r"is 1000 bytes, larger than the limit for a "
                                                r"thing \(999 bytes\)"):
        read_input_bytes(f, "a thing", 999)
    assert read_input_text(f, "a thing", 1000) == "x" * 1000


def test_an_oversized_file_is_refused_before_it_is_read(tmp_path, monkeypatch):
    big = tmp_path / "big.urdf"
    with open(big, "wb") as fh:  # sparse: no disk, and reading it would take a while
        fh.truncate(MAX_URDF_BYTES + 1)

    def no_open(*args, **kwargs):
        raise AssertionError("an oversized file was opened")

    monkeypatch.setattr(files.os, "open", no_open)
    with pytest.raises(gp.InputFileError, match="larger than the limit for a URDF file"):
        read_urdf_text(big)


@pytest.mark.skipif(not Path("/proc/self/maps").is_file(), reason="needs Linux /proc")
def test_a_file_longer_than_its_size_says_is_cut_at_the_limit():
    assert os.stat("/proc/self/maps").st_size == 0  # it says 0, and has far more than 64 bytes
    with pytest.raises(gp.InputFileError, match="larger than the limit"):
        read_input_bytes("/proc/self/maps", "a thing", 64)


@pytest.mark.parametrize("reader, needle", [
    (load_scenario, "state JSON"), (load_config, "rig config"), (read_urdf_text, "URDF"),
    (gp.Rig.from_urdf, "URDF"), (read_states_csv, "states CSV"), (read_px4_log, "PX4 log"),
])
def test_missing_folder_and_nul_paths(tmp_path, reader, needle):
    with pytest.raises(gp.InputFileError, match=f"no such file .*{needle}"):
        reader(tmp_path / "missing")
    with pytest.raises(gp.InputFileError, match=f"is a folder, not .*{needle}"):
        reader(tmp_path)
    nul = str(tmp_path / "a\0b")
    with pytest.raises(gp.InputFileError, match=r"a\\0b: the path contains a NUL byte") as info:
        reader(nul)
    assert "\0" not in str(info.value)


@pytest.mark.parametrize("raw, needle", [
    (b"\xff\xfe{\x00}\x00", "UTF-16 or UTF-32"),
    (b"\xfe\xff\x00{\x00}", "UTF-16 or UTF-32"),
    (b"{\x00}\x00", "NUL byte at character 1"),
    (b'{"a": "\xe9"}', r"not UTF-8 text \(byte 7\)"),
])
def test_text_that_is_not_utf8(raw, needle):
    with pytest.raises(gp.InputFileError, match=needle):
        decode_text(raw, "f.json", "a state JSON file")
    assert decode_text(b"\xef\xbb\xbf{}", "f.json", "x") == "{}"


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root reads anything")
def test_an_unreadable_file(tmp_path):
    f = tmp_path / "s.json"
    f.write_text(STATE)
    f.chmod(0)
    with pytest.raises(gp.InputFileError, match="permission denied"):
        load_scenario(f)


@pytest.mark.parametrize("text, reader, needle", [
    ("[" * 100_000, load_scenario, "nested too deeply"),
    ("a = " + "[" * 100_000, load_config, "nested too deeply"),
    (HEADER + "\n" + "x" * 200_000 + "\n", read_states_csv, "line 2: not valid CSV"),
    (HEADER + "\n1,2\r3\n", read_states_csv, "line 2: not valid CSV"),
    ("t,x\r1,2\n", read_states_csv, "line 1: not valid CSV"),
])
def test_inputs_that_crashed_the_parsers(tmp_path, text, reader, needle):
    f = tmp_path / "f"
    f.write_text(text, newline="")
    with pytest.raises(gp.InputFileError, match=needle):
        reader(f)


# ------------------------------------------------------------------ every command, in a child

#: command -> (argv with F for the file, the limit of that kind of file)
COMMANDS = {
    "velocity STATE": (["velocity", "F"], files.MAX_JSON_BYTES),
    "view STATE --html": (["view", "F", "--html", "OUT/v.html"], files.MAX_JSON_BYTES),
    "--config": (["velocity", "STATE", "--config", "F"], files.MAX_CONFIG_BYTES),
    "--urdf": (["velocity", "STATE", "--urdf", "F"], MAX_URDF_BYTES),
    "series STATES.csv": (["series", "F", "--point", "0", "0", "0", "--out", "OUT/r.csv"],
                          files.MAX_CSV_BYTES),
    "replay LOG.ulg": (["replay", "F", "--point", "0", "0", "0", "--out", "OUT/r.csv"],
                       files.MAX_ULOG_BYTES),
    "urdf attach": (["urdf", "attach", "F", "--at", "base_link", "--out", "OUT/rig"],
                    MAX_URDF_BYTES),
    "config --check": (["config", "--check", "F"], files.MAX_CONFIG_BYTES),
    "bench --compare": (["bench", "--quick", "--compare", "F", "--json", "OUT/b.json"],
                        files.MAX_JSON_BYTES),
}
KINDS = ["/dev/zero", "/dev/urandom", "fifo", "folder", "over-limit", "symlink-to-/dev/zero"]


def _limit_memory() -> None:  # in the child: a regression reading without bound fails fast
    resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))


def _special(kind: str, where: Path, limit: int) -> Path:
    if kind.startswith("/dev/"):
        return Path(kind)
    path = where / "input"
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "folder":
        path.mkdir()
    elif kind == "over-limit":
        with open(path, "wb") as fh:  # sparse
            fh.truncate(limit + 1)
    else:
        path.symlink_to("/dev/zero")
    return path


def _run_child(argv: list[str], cwd: Path) -> tuple[int | None, str, str, float]:
    t0 = time.monotonic()
    try:
        r = subprocess.run([sys.executable, "-m", "gimbalpin", *argv], cwd=cwd,
                           capture_output=True, text=True, timeout=DEADLINE,
                           preexec_fn=_limit_memory, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as exc:
        return None, str(exc.stdout or ""), str(exc.stderr or ""), time.monotonic() - t0
    return r.returncode, r.stdout, r.stderr, time.monotonic() - t0


@pytest.fixture(scope="module")
def child_runs(tmp_path_factory):
    """Every (command, kind) run at once, a few children in parallel: case -> result."""
    if not hasattr(os, "mkfifo"):
        pytest.skip("needs FIFOs and /dev")
    jobs = {}
    for name, (argv, limit) in COMMANDS.items():
        for kind in KINDS:
            where = tmp_path_factory.mktemp("case")
            (where / "state.json").write_text(STATE)
            path = _special(kind, where, limit)
            args = [str(path) if a == "F" else str(where / "state.json") if a == "STATE"
                    else a.replace("OUT", str(where / "out")) for a in argv]
            jobs[(name, kind)] = (args, where, path)
    with ThreadPoolExecutor(max_workers=4) as pool:
        futures = {case: pool.submit(_run_child, args, where)
                   for case, (args, where, _) in jobs.items()}
        return {case: (*futures[case].result(), jobs[case][1], jobs[case][2])
                for case in jobs}


@posix_only
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_command_refuses_special_and_oversized_files(child_runs, command, kind):
    code, out, err, seconds, where, path = child_runs[(command, kind)]
    assert code is not None, f"{command} on {kind}: no answer within {DEADLINE} s (it hangs)"
    lines = err.strip().splitlines()
    assert code == 2, (code, err[-2000:])
    assert len(lines) == 1, err
    assert str(path) in lines[0] and "Traceback" not in err and "internal error" not in err
    reason = {"fifo": "named pipe", "folder": "folder", "over-limit": "larger than the limit"}
    assert reason.get(kind, "is a device") in lines[0], lines[0]
    assert not (where / "out").exists(), "an output was written"


def test_a_nul_byte_in_any_path_is_one_line(tmp_path, capsys):
    state = tmp_path / "s.json"
    state.write_text(STATE)
    nul = str(tmp_path / "x\0y")
    out = tmp_path / "out"
    for argv in (["velocity", nul], ["velocity", str(state), "--config", nul],
                 ["velocity", str(state), "--urdf", nul], ["config", "--check", nul],
                 ["series", nul, "--point", "0", "0", "0", "--out", str(out / "r.csv")],
                 ["replay", nul, "--point", "0", "0", "0", "--out", str(out / "r.csv")],
                 ["urdf", "attach", nul, "--at", "base_link", "--out", str(out)],
                 ["view", nul, "--html", str(out / "v.html")]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "NUL byte" in err, err
        assert "x\\0y" in err and "\0" not in err
    assert not out.exists()


def test_a_config_naming_a_urdf_with_a_nul_byte(tmp_path, capsys):
    cfg = tmp_path / "rig.toml"
    cfg.write_text(gp.default_config_path().read_text().replace(
        'urdf = "uav_gimbal.urdf"', 'urdf = "uav\\u0000gimbal.urdf"'))
    assert "\\u0000" in cfg.read_text()
    assert main(["config", "--check", str(cfg)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "NUL byte" in err and "uav\\0gimbal" in err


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
