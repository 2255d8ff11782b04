"""Outputs all or nothing (the transaction, with failures injected at every step), rig names
that are not plain file names, URDFs whose links are not one tree, attach's mesh folders, the
template that loads from anywhere, negative vector options for every vector option. Generated
(seeded) variants of each."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin import output_files
from gimbalpin.cli import main
from gimbalpin.cli.main import build_parser
from gimbalpin.model.build import GimbalParams, attach_gimbal, build_rig, rig_name, write_rig
from gimbalpin.output_files import OutputFiles, check_output_path
from rigs import iris_urdf

IRIS = iris_urdf()

# ------------------------------------------------------------------ the transaction


def _tree(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_a_failed_move_undoes_the_others_at_every_step(tmp_path, monkeypatch):
    rng = np.random.default_rng(6)
    real_replace = os.replace
    for case in range(30):
        folder = tmp_path / f"c{case}"
        folder.mkdir()
        n = int(rng.integers(1, 5))
        names = [f"f{i}.txt" for i in range(n)]
        for name in names:  # some exist already (--force), some do not
            if rng.random() < 0.6:
                (folder / name).write_text(f"old {name}")
        before = _tree(folder)
        fail_at = int(rng.integers(0, n))
        calls = {"n": 0}

        def flaky(src, dst, fail_at=fail_at, calls=calls):
            if str(src).find("~tmp-") >= 0:
                if calls["n"] == fail_at:
                    raise OSError(28, "No space left on device")
                calls["n"] += 1
            return real_replace(src, dst)

        monkeypatch.setattr(output_files.os, "replace", flaky)
        with pytest.raises(gp.InputFileError, match="No space left on device"):
            with OutputFiles() as out:
                for name in names:
                    out.write_text(folder / name, f"new {name}")
        monkeypatch.setattr(output_files.os, "replace", real_replace)
        assert _tree(folder) == before, case  # every target as it was, no temporary left
        with OutputFiles() as out:
            for name in names:
                out.write_text(folder / name, f"new {name}")
        assert _tree(folder) == {name: f"new {name}".encode() for name in names}


def test_an_error_before_the_commit_writes_nothing(tmp_path):
    (tmp_path / "a.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with OutputFiles() as out:
            out.write_text(tmp_path / "a.txt", "new")
            out.write_text(tmp_path / "b.txt", "new")
            raise RuntimeError("the computation failed")
    assert _tree(tmp_path) == {"a.txt": b"old"}
    made = tmp_path / "x" / "y"
    with pytest.raises(RuntimeError):
        with OutputFiles(make_dirs=True) as out:
            out.write_text(made / "c.txt", "new")
            raise RuntimeError("failed")
    assert not (tmp_path / "x").exists()  # the folders it made are gone again


@pytest.mark.parametrize("target, needle", [
    ("missing/o.csv", "its folder .*missing does not exist"),
    (".", "is a folder"),
    ("/dev/null", "is not a regular file"),
    ("a\0b", "NUL byte"),
    ("", "the path is empty"),
])
def test_a_bad_target_is_refused_before_any_work(tmp_path, target, needle):
    path = target if target.startswith("/") or not target else str(tmp_path / target)
    with pytest.raises(gp.InputFileError, match=needle):
        check_output_path(path, "the CSV")
    (tmp_path / "e.txt").write_text("x")
    with pytest.raises(gp.InputFileError, match="exists already"):
        check_output_path(tmp_path / "e.txt", overwrite=False)
    with pytest.raises(gp.InputFileError, match="named for both the CSV and the plot"):
        out = OutputFiles()
        out.check(tmp_path / "o.csv", "the CSV")
        out.check(tmp_path / "o.csv", "the plot")


def test_force_over_an_existing_pair_replaces_both_or_neither(tmp_path, monkeypatch):
    text, settings = build_rig()
    urdf, cfg = write_rig(text, settings, tmp_path, "rig")
    before = _tree(tmp_path)
    real_replace = os.replace

    def second_fails(src, dst):
        if str(dst).endswith(".toml") and "~tmp-" in str(src):
            raise OSError(5, "Input/output error")
        return real_replace(src, dst)

    monkeypatch.setattr(output_files.os, "replace", second_fails)
    other, _ = build_rig(GimbalParams(stabilizer_offset=(0.2, 0.0, -0.1)))
    with pytest.raises(gp.InputFileError, match="Input/output error"):
        write_rig(other, settings, tmp_path, "rig", overwrite=True)
    assert _tree(tmp_path) == before  # the URDF was replaced, then put back
    monkeypatch.setattr(output_files.os, "replace", real_replace)
    assert main(["urdf", "build", "--out", str(tmp_path)]) == 2  # exists: nothing replaced
    assert _tree(tmp_path) == before


# ------------------------------------------------------------------ rig names


def _bad_names(rng):
    names = ["", ".hidden", "-x", "a/b", "../up", "a\\b", "a b", "a\nb", "a\rb", "a\tb",
             "x" * 101, "rig\x00", "r\x7fg", "r\u200bg", "ok;rm", "a:b", "a*b"]
    for _ in range(20):
        c = chr(int(rng.choice([rng.integers(0, 32), rng.integers(127, 160), 0x2028,
                                ord(str(rng.choice(list(" /\\:*?\"<>|'`$;&"))))])))
        k = int(rng.integers(0, 5))
        names.append("rig"[:k] + c + "rig"[k:])
    return names


def test_a_rig_name_must_be_a_plain_file_name(tmp_path, capsys):
    rng = np.random.default_rng(9)
    for name in ("rig", "my_rig-2", "Rig.v2", "drone7"):
        assert rig_name(name) == name
    out = tmp_path / "out"
    for name in _bad_names(rng):
        with pytest.raises(gp.InvalidInputError, match="^name: expected a plain file name"):
            rig_name(name)
        if "\0" in name:
            continue  # argv cannot carry a NUL byte
        assert main(["urdf", "build", "--out", str(out), "--name", name]) == 2, repr(name)
        o, err = capsys.readouterr()
        assert o == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
        assert not out.exists(), repr(name)  # not even the folder


# ------------------------------------------------------------------ one tree of links


def _links_and_joints():
    import xml.etree.ElementTree as ET

    root = ET.fromstring(gp.default_urdf_path().read_text())
    return ([e.get("name") for e in root.findall("link")],
            [e.get("name") for e in root.findall("joint")])


def test_links_that_are_not_one_tree_are_named(tmp_path):
    rng = np.random.default_rng(13)
    links, _ = _links_and_joints()
    text = gp.default_urdf_path().read_text()
    path = tmp_path / "r.urdf"
    for case in range(20):
        child = str(rng.choice(links[1:]))
        parent = str(rng.choice([x for x in links if x != child]))
        kind = case % 4
        if kind == 0:  # a second parent joint
            extra = (f'<joint name="extra_{case}" type="fixed"><parent link="{parent}"/>'
                     f'<child link="{child}"/></joint>')
            want = rf"link '{child}' is the child of two joints \('.*' and 'extra_{case}'\)"
        elif kind == 1:  # a joint naming a link that is not there
            extra = (f'<joint name="extra_{case}" type="fixed"><parent link="{parent}"/>'
                     f'<child link="ghost_{case}"/></joint>')
            want = rf"joint 'extra_{case}' names the child link 'ghost_{case}'"
        elif kind == 2:  # a name given twice
            extra = f'<link name="{child}"/>'
            want = rf"the link name '{child}' is defined twice"
        else:  # a link joined to nothing
            extra = f'<link name="loose_{case}"/>'
            want = r"not one tree of links: 2 links are no joint's child"
        path.write_text(text.replace("</robot>", extra + "</robot>"))
        with pytest.raises(gp.RigError, match=want):
            gp.Rig.from_urdf(path)
        with pytest.raises(gp.RigError, match=want):
            attach_gimbal(path, "base_link", GimbalParams(prefix="g_"))


# ------------------------------------------------------------------ attach and its meshes


def test_attach_writes_where_the_meshes_are(tmp_path):
    uav = tmp_path / "uav"
    (uav / "meshes").mkdir(parents=True)
    stl = ("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
           "endloop\nendfacet\nendsolid t\n")
    (uav / "meshes" / "hull.stl").write_text(stl)
    (uav / "pkg" / "meshes").mkdir(parents=True)
    (uav / "pkg" / "meshes" / "arm.stl").write_text(stl)
    text = gp.default_urdf_path().read_text().replace(
        '<geometry><box size="0.20 0.12 0.07"/></geometry>',
        '<geometry><mesh filename="meshes/hull.stl"/></geometry></visual><visual><geometry>'
        '<mesh filename="package://pkg/meshes/arm.stl"/></geometry>', 1)
    urdf = uav / "uav.urdf"
    urdf.write_text(text)
    out = tmp_path / "elsewhere" / "rigs"
    text2, settings = attach_gimbal(urdf, "base_link", GimbalParams(prefix="g_"))
    assert set(settings.package_dirs) == {str(uav.resolve()), str((uav / "pkg").resolve())}
    _, cfg = write_rig(text2, settings, out, "rig")
    with warnings.catch_warnings():
        warnings.simplefilter("error", gp.MissingMeshWarning)
        gp.Rig.from_config(cfg)  # found from the rig's own folder, through package_dirs
    r = subprocess.run([sys.executable, "-m", "gimbalpin", "config", "--check", str(cfg)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_missing_meshes_are_one_line_and_yourdfpy_says_nothing(tmp_path):
    text = gp.default_urdf_path().read_text().replace(
        '<geometry><box size="0.20 0.12 0.07"/></geometry>',
        '<geometry><mesh filename="package://nowhere/a.stl"/></geometry></visual><visual>'
        '<geometry><mesh filename="meshes/b.dae"/></geometry>', 1)
    urdf = tmp_path / "uav.urdf"
    urdf.write_text(text)
    r = subprocess.run([sys.executable, "-m", "gimbalpin", "urdf", "attach", str(urdf), "--at",
                        "base_link", "--prefix", "g_", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr  # the load back says it once; no source line, no logging
    assert lines[0].startswith("gimbalpin urdf: warning: ") and "2 visual mesh file(s)" in lines[0]
    assert "Unable to resolve" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "gimbalpin", "view", "--config",
                        str(tmp_path / "o" / "rig.toml"), "--html", str(tmp_path / "v.html")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and len(r.stderr.strip().splitlines()) == 1, r.stderr


@pytest.mark.skipif(IRIS is None, reason="example-robot-data is not installed")
def test_the_iris_attached_finds_its_meshes(tmp_path):
    text, settings = attach_gimbal(IRIS, "iris__base_link")
    _, cfg = write_rig(text, settings, tmp_path, "iris_rig")
    with warnings.catch_warnings():
        warnings.simplefilter("error", gp.MissingMeshWarning)
        gp.Rig.from_config(cfg)


# ------------------------------------------------------------------ the template


def test_the_printed_template_loads_from_any_folder(tmp_path, capsys):
    assert main(["config", "--template"]) == 0
    cfg = tmp_path / "elsewhere" / "rig.toml"
    cfg.parent.mkdir()
    cfg.write_text(capsys.readouterr().out)
    assert main(["config", "--check", str(cfg)]) == 0
    assert str(gp.default_urdf_path().resolve()) in capsys.readouterr().out
    out = tmp_path / "new" / "dir"
    assert main(["config", "--template", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["uav_gimbal.toml", "uav_gimbal.urdf"]
    capsys.readouterr()
    assert main(["config", "--check", str(out / "uav_gimbal.toml")]) == 0
    assert str(out / "uav_gimbal.urdf") in capsys.readouterr().out
    before = _tree(out)
    assert main(["config", "--template", "--out", str(out)]) == 2  # exists: --force
    assert "exists already" in capsys.readouterr().err and _tree(out) == before
    assert main(["config", "--template", "--out", str(out), "--force"]) == 0


# ------------------------------------------------------------------ negative vectors


def _vector_options():
    """(command argv prefix, option, length) of every comma-separated vector option."""
    out = []
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        groups = [(name, p)]
        for a in p._actions:
            if a.dest == "urdf_command":
                groups = [(f"{name} {k}", q) for k, q in a.choices.items()]
        for cmd, q in groups:
            for a in q._actions:
                if a.type is not None and getattr(a.type, "__name__", "") == "parse":
                    out.append((cmd, a.option_strings[0], a.dest))
    return out


def test_every_vector_option_takes_negative_numbers():
    options = _vector_options()
    assert {o for _, o, _ in options} >= {"--stabilizer-offset", "--camera-offset",
                                          "--yaw-limits", "--pitch-limits", "--eye", "--target",
                                          "--gimbal"}
    rng = np.random.default_rng(10)
    required = {"urdf build": ["--out", "d"], "urdf attach": ["u.urdf", "--at", "b", "--out", "d"],
                "view": [], "replay": ["l.ulg", "--point", "0", "0", "0", "--out", "o.csv"]}
    parser = build_parser()
    for cmd, option, dest in options:
        probe = parser.parse_args([*cmd.split(), *required[cmd], option, "1,2,3"]
                                  if dest not in ("yaw_limits", "pitch_limits", "gimbal") else
                                  [*cmd.split(), *required[cmd], option, "1,2"])
        n = len(getattr(probe, dest))
        for _ in range(5):
            values = -rng.uniform(0.01, 5, n) * rng.choice([1, 1e-3, 1e3], n)
            values[1:] *= rng.choice([-1, 1], n - 1)
            text = ",".join(rng.choice([f"{v:g}", f"{v:.3e}", repr(float(v))]) for v in values)
            args = parser.parse_args([*cmd.split(), *required[cmd], option, text])
            assert np.allclose(getattr(args, dest), [float(x) for x in text.split(",")]), text
    args = parser.parse_args(["series", "s.csv", "--point", "-5e3", "-2", "-0.5", "--out", "o"])
    assert args.point == [-5000.0, -2.0, -0.5]
    with pytest.raises(SystemExit):
        parser.parse_args(["urdf", "build", "--out", "d", "--yaw-limits", "-inf,2"])


def test_the_oversized_urdf_path_is_said_once(tmp_path, capsys):
    big = tmp_path / "big.urdf"
    with open(big, "wb") as fh:
        fh.truncate(60 << 20)
    shutil.copy(gp.default_config_path(), tmp_path / "c.toml")
    (tmp_path / "c.toml").write_text(gp.config_template().replace("uav_gimbal.urdf", "big.urdf"))
    state = tmp_path / "s.json"
    state.write_text('{"body": {"position": [0, 0, 1], "rpy": [0, 0, 0]}, "gimbal": {"yaw": 0, '
                     '"pitch": 0}, "point": {"position": [5, 0, 0]}}')
    for rig in (["--urdf", str(big)], ["--config", str(tmp_path / "c.toml")]):
        for cmd in (["velocity", str(state)], ["demo"], ["check", "--samples", "2"]):
            assert main([*cmd, *rig]) == 2
            err = capsys.readouterr().err
            assert err.count("big.urdf") == 1 and "larger than the limit" in err, err
    assert main(["urdf", "attach", str(big), "--at", "base_link", "--out", str(tmp_path / "o")]) \
        == 2
    assert capsys.readouterr().err.count("big.urdf") == 1


# ------------------------------------------------------------------ missing packages, bench


@pytest.mark.parametrize("module, argv, extra", [
    ("meshcat", ["view", "--html", "OUT/v.html"], "viz"),
    ("matplotlib", ["series", "CSV", "--point", "1", "0", "0", "--out", "OUT/o.csv", "--plot",
                    "OUT/o.png"], "plot"),
    ("pyulog", ["replay", "LOG", "--point", "1", "0", "0", "--out", "OUT/o.csv"], "replay"),
    ("matplotlib", ["bench", "--quick", "--plot", "OUT/b.png"], "plot"),
])
def test_a_missing_package_names_its_extra_before_anything_runs(tmp_path, capsys, monkeypatch,
                                                                module, argv, extra):
    from gimbalpin.bench import runner
    from gimbalpin.flight.series import STATE_COLUMNS

    csv = tmp_path / "s.csv"
    csv.write_text(",".join(STATE_COLUMNS) + "\n0,0,0,30,0,0,0,1,1,0,0,0,0,0,0,0.5,0,0\n")
    log = tmp_path / "x.ulg"
    log.write_bytes(b"ULog\x01\x12\x35\x01" + bytes(8))
    out = tmp_path / "out"
    out.mkdir()
    argv = [str(csv) if a == "CSV" else str(log) if a == "LOG" else a.replace("OUT", str(out))
            for a in argv]
    monkeypatch.setitem(sys.modules, module, None)  # import fails, as if not installed
    monkeypatch.setattr(runner, "run_suite", lambda **k: pytest.fail("ran without the package"))
    assert main(argv) == 2
    o, err = capsys.readouterr()
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert f"needs the package '{module}', which is not installed: pip install " \
           f"\"gimbalpin[{extra}]\"" in err, err
    assert list(out.iterdir()) == []


def _fake_report(**kwargs):
    return {"machine": {"processor": "x", "cpus": 2, "python": "3", "numpy": "2",
                        "pinocchio": "3"}, "quick": True, "repeats": 1, "results": []}


def test_bench_outputs_are_checked_first_and_written_together(tmp_path, capsys, monkeypatch):
    from gimbalpin.bench import runner

    monkeypatch.setattr(runner, "run_suite", lambda **k: pytest.fail("ran before the check"))
    assert main(["bench", "--quick", "--json", str(tmp_path / "no" / "b.json")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["bench", "--quick", "--plot", str(tmp_path / "b.xyz")]) == 2
    assert "--plot: expected a file name ending in one of" in capsys.readouterr().err
    monkeypatch.setattr(runner, "run_suite", _fake_report)
    monkeypatch.setattr(runner, "plot", lambda report, path: (_ for _ in ()).throw(
        gp.InputFileError(path, "cannot be written (disk full)")))
    assert main(["bench", "--quick", "--json", str(tmp_path / "b.json"), "--plot",
                 str(tmp_path / "b.png")]) == 2
    assert "disk full" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []  # the JSON waits for the plot: neither is written
    monkeypatch.undo()
    monkeypatch.setattr(runner, "run_suite", _fake_report)
    assert main(["bench", "--quick", "--json", str(tmp_path / "b.json"), "--plot",
                 str(tmp_path / "b.png")]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.json", "b.png"]
