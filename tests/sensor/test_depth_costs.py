"""Depth images whose cost is not their size: refused before anything is allocated (issue 22).

Generated (seeded) variants of each class, through the command line in a child under a memory
cap (tests/capped.py: a regression is a MemoryError or a kill of that child, never of the
machine) and through the library:

* ``.npy`` headers that declare more (or less) than the file holds: shapes up to (1e8, 1e8) in
  200 bytes, every float dtype and byte order, format versions 1.0 and 2.0;
* 16-bit PNGs whose compressed image data holds only some of the rows the header declares (or
  more), interlaced or not: Pillow reads missing rows as zeros, "no depth";
* the flow's arrays that do not fit in the memory available (``flow_field``, ``flow_parts``,
  ``ground_depth``).
"""

from __future__ import annotations

import io
import struct
import zlib

import numpy as np
import pytest

import gimbalpin as gp
from capped import one_line_refusal, run, snapshot
from gimbalpin.checks import costs as budgets
from gimbalpin.model.camera import Intrinsics
from gimbalpin.sensor.depth_files import _ADAM7, load_depth
from gimbalpin.sensor.flow import flow_field, flow_parts
from gimbalpin.sensor.ground import ground_depth
from small_camera import K, small_camera_config

_config = small_camera_config


def _npy(shape, descr, version, data_bytes):
    from numpy.lib import format as npy_format

    buf = io.BytesIO()
    header = {"descr": descr, "fortran_order": False, "shape": tuple(shape)}
    if version == (1, 0):
        npy_format.write_array_header_1_0(buf, header)
    else:
        npy_format.write_array_header_2_0(buf, header)
    return buf.getvalue() + data_bytes


def _lying_headers(rng):
    out = []
    for _ in range(10):
        shape = [int(x) for x in rng.choice([10**8, 2**31, 10**12, 48, 64, 3, 1], size=2)]
        if shape == [48, 64]:
            shape = [10**8, 10**8]
        descr = str(rng.choice(["<f4", "<f8", ">f8", ">f4"]))
        version = [(1, 0), (2, 0)][int(rng.integers(0, 2))]
        held = int(rng.choice([0, 16, 4096]))
        out.append((shape, descr, version, bytes(held)))
    # the camera's shape, with too few or too many bytes
    out.append(([48, 64], "<f4", (1, 0), bytes(48 * 64 * 4 - 4)))
    out.append(([48, 64], "<f8", (2, 0), bytes(48 * 64 * 8 + 8)))
    return out


def test_a_npy_header_that_lies_is_refused_before_anything_is_allocated(tmp_path):
    rng = np.random.default_rng(22)
    cases = _lying_headers(rng)
    for k, (shape, descr, version, data) in enumerate(cases):
        path = tmp_path / f"h{k}.npy"
        path.write_bytes(_npy(shape, descr, version, data))
        with pytest.raises(gp.InputFileError, match=rf"h{k}\.npy: is (not a readable \.npy "
                                                    r"file|a \d+x\d+ depth image)"):
            load_depth(path, K)
        if list(shape) != [48, 64]:  # without a camera to compare with: the bytes held say it
            with pytest.raises(gp.InputFileError, match="not a readable .npy file"):
                load_depth(path)
    # on the command line, in a child with a small memory cap: one line, at once
    cfg = _config(tmp_path)
    for k in (0, 1, len(cases) - 2):
        before = snapshot(tmp_path)
        r = run(["flow", str(tmp_path / "s.json"), "--depth", str(tmp_path / f"h{k}.npy"),
                 "--config", str(cfg), "--out", "f.npz"], cwd=tmp_path, cap=2 << 30)
        assert one_line_refusal(r, f"h{k}.npy") is None, r.stderr
        assert snapshot(tmp_path) == before


def test_a_200_byte_header_declaring_1e8_by_1e8_is_one_line(tmp_path):
    path = tmp_path / "bomb.npy"
    path.write_bytes(_npy((10**8, 10**8), "<f8", (1, 0), b""))
    assert path.stat().st_size < 200
    _config(tmp_path)
    r = run(["flow", str(tmp_path / "s.json"), "--depth", str(path)], cwd=tmp_path, cap=1 << 30)
    assert one_line_refusal(r, "bomb.npy") is None, r.stderr  # the default camera's flow fits
    from gimbalpin.sensor.depth_files import _npy as read_npy

    with pytest.raises(gp.InputFileError, match=r"declares shape \(100000000, 100000000\) of "
                                                r"float64, 80000000000000000 bytes of data; the "
                                                "file holds 0"):
        read_npy(path.read_bytes(), "bomb.npy")


def _png(width, height, rows_data: bytes, interlace=0):
    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    ihdr = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, interlace)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(rows_data))
            + chunk(b"IEND", b""))


def _rows(a: np.ndarray, interlace: int) -> bytes:
    if not interlace:
        return b"".join(b"\x00" + r.astype(">u2").tobytes() for r in a)
    out = b""
    for x0, y0, dx, dy in _ADAM7:
        sub = a[y0::dy, x0::dx]
        if sub.size:
            out += b"".join(b"\x00" + r.astype(">u2").tobytes() for r in sub)
    return out


def test_a_png_whose_image_data_lacks_rows_is_refused(tmp_path):
    rng = np.random.default_rng(7)
    a = rng.integers(1, 60000, size=(48, 64)).astype(np.uint16)
    for interlace in (0, 1):
        full = _rows(a, interlace)
        good = tmp_path / f"good{interlace}.png"
        good.write_bytes(_png(64, 48, full, interlace))
        assert np.array_equal(load_depth(good, K), a.astype(np.float32) / np.float32(1000))
        for k in range(6):
            keep = int(rng.integers(1, len(full)))  # a third, a half, all but one byte, ...
            path = tmp_path / f"cut{interlace}-{k}.png"
            path.write_bytes(_png(64, 48, full[:keep], interlace))
            with pytest.raises(gp.InputFileError, match=r"image data holds about \d+ of the 48 "
                                                        "rows its header declares"):
                load_depth(path, K)
        more = tmp_path / f"more{interlace}.png"
        more.write_bytes(_png(64, 48, full + bytes(int(rng.integers(1, 500))), interlace))
        with pytest.raises(gp.InputFileError, match="holds more than the 48 rows"):
            load_depth(more, K)
    third = tmp_path / "third.png"
    third.write_bytes(_png(64, 48, _rows(a, 0)[: len(_rows(a, 0)) // 3]))
    cfg = _config(tmp_path)
    r = run(["flow", str(tmp_path / "s.json"), "--depth", str(third), "--config", str(cfg)],
            cwd=tmp_path)
    assert one_line_refusal(r, "about 16 of the 48 rows") is None, r.stderr


def test_the_flow_library_refuses_arrays_that_do_not_fit(monkeypatch):
    from gimbalpin.sensor import flow as flow_mod

    monkeypatch.setattr(budgets, "available_memory", lambda: 1 << 20)
    monkeypatch.setattr(flow_mod, "check_memory", budgets.check_memory)
    rig = gp.Rig.default()
    m = gp.camera_motion(rig, gp.State.from_rpy(position=[0, 0, 30], rpy=[0, 0, 0],
                                                gimbal_pitch=0.9))
    depth = np.full((K.height, K.width), 10.0)
    flow_field(m, depth, K)  # 48 kB: fits
    big = Intrinsics(40.0, 40.0, 320.0, 240.0, 640, 480)
    with pytest.raises(gp.InvalidInputError, match="camera.width/height.*640x480"):
        flow_field(m, np.full((480, 640), 10.0), big)
    with pytest.raises(gp.InvalidInputError, match="camera.width/height.*640x480"):
        flow_parts(m, np.full((480, 640), 10.0), big)
    with pytest.raises(gp.InvalidInputError, match="camera.width/height.*640x480"):
        ground_depth(m, 0.0, big)
