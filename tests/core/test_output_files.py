"""Outputs all or nothing (``gimbalpin.io.writing``): the transaction with failures injected at
every step, an error before the commit, bad targets refused before any work, --force over an
existing pair. Generated (seeded) variants of each."""

from __future__ import annotations

import os

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.cli import main
from gimbalpin.io import writing as output_files
from gimbalpin.io.writing import OutputFiles, check_output_path
from gimbalpin.model.build import GimbalParams, build_rig, write_rig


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
