"""The one file reader (``gimbalpin.io.reading``): a regular file read whole up to its limit, an
oversized one refused before it is read, missing folders and NUL bytes in paths, text that is not
UTF-8 (a BOM dropped), an unreadable file, and inputs that crashed the parsers."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import gimbalpin as gp
from gimbalpin.flight.replay import STATE_COLUMNS, read_px4_log, read_states_csv
from gimbalpin.io import reading as files
from gimbalpin.io.reading import decode_text, read_input_bytes, read_input_text
from gimbalpin.model.rig_file import load_config
from gimbalpin.model.urdf_io import MAX_URDF_BYTES, read_urdf_text
from gimbalpin.scenario import load_scenario

STATE = ('{"body": {"position": [0, 0, 0], "rpy": [0, 0, 0]}, "gimbal": {"yaw": 0, "pitch": 0}, '
         '"point": {"position": [1, 0, 0]}}')


HEADER = ",".join(STATE_COLUMNS)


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


def test_a_bom_toml_and_a_bom_csv_parse(tmp_path, rig):
    toml = tmp_path / "rig.toml"
    toml.write_bytes(b"\xef\xbb\xbf" + gp.config_template(gp.default_urdf_path()).encode())
    assert gp.Rig.from_config(toml).names == rig.names
    from gimbalpin.flight.series import STATE_COLUMNS, read_states_csv

    row = "0,0,0,30,0,0,0,1,1,0,0,0,0,0,0,0.5,0,0"
    csv = tmp_path / "s.csv"
    csv.write_bytes(b"\xef\xbb\xbf" + f"{','.join(STATE_COLUMNS)}\n{row}\n".encode())
    assert read_states_csv(csv).t.tolist() == [0.0]
