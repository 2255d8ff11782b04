"""Depth images from files: a float ``.npy`` in metres, or a 16-bit PNG in millimetres.

Both are the formats depth cameras and their tools write: NumPy's ``.npy`` of a float32 or
float64 (H, W) array of z-depths [m] (read with ``allow_pickle=False``: a file holding Python
objects is refused, never unpickled), and the 16-bit single-channel PNG of z-depths in
millimetres (0 = no depth) that RealSense, Azure Kinect and ROS's ``16UC1`` images use, read with
Pillow (which the default install has, through meshcat). The file is read through
:mod:`gimbalpin.files` (a regular file, at most :data:`MAX_DEPTH_BYTES`); the kind is decided
by its first bytes, not its name; a PNG's size and pixel format are checked from its header
before a pixel is decoded (no decompression bomb). Depths that are 0, negative or not finite
stay as they are: the flow is NaN there (:func:`gimbalpin.sensor.flow.flow_field`).
"""

from __future__ import annotations

import io
import os
import struct

import numpy as np

from ..budgets import MAX_DEPTH_BYTES  # stated in gimbalpin.budgets; importable here
from ..errors import InputFileError, MissingDependencyError
from ..files import read_input_bytes, shown_path
from ..model.camera import Intrinsics

__all__ = ["MAX_DEPTH_BYTES", "load_depth"]

_WHAT = "a depth image (.npy of float metres, or a 16-bit PNG of millimetres)"
_NPY_MAGIC = b"\x93NUMPY"
_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _npy_header(raw: bytes, shown: str,
                expected: tuple[int, int] | None) -> tuple[tuple[int, ...], np.dtype]:
    """(shape, dtype) from a .npy header, checked before any array is allocated.

    The header declares the array's shape; a 200-byte file can declare (10^8, 10^8). The data
    that follows the header must be exactly as long as the shape and dtype say (so the
    allocation is bounded by the file's size), the dtype a float, the shape 2-D (and the
    camera's, when known).
    """
    from numpy.lib import format as npy_format

    fh = io.BytesIO(raw)
    try:
        version = npy_format.read_magic(fh)
        if version == (1, 0):
            shape, fortran, dtype = npy_format.read_array_header_1_0(fh)
        elif version == (2, 0):
            shape, fortran, dtype = npy_format.read_array_header_2_0(fh)
        else:
            raise ValueError(f"format version {version[0]}.{version[1]} (gimbalpin reads 1.0 and "
                             "2.0, what numpy writes for float arrays)")
    except (ValueError, OSError, EOFError, SyntaxError) as exc:
        raise InputFileError(shown, f"is not a readable .npy file ({exc})") from None
    if dtype.hasobject:
        raise InputFileError(shown, "holds Python objects (a pickle), which gimbalpin never "
                             "loads; save the depth as a float32 or float64 array")
    if dtype.kind != "f" or dtype.itemsize not in (4, 8):
        hint = (" (a 16-bit depth in millimetres goes in a PNG, or divide it by 1000.0)"
                if dtype.kind in "iu" else "")
        raise InputFileError(shown, f"holds {dtype} values; a .npy depth image is float32 "
                             f"or float64 z-depth in metres{hint}")
    if len(shape) != 2:
        raise InputFileError(shown, f"is an array of shape {shape}; a depth image is 2-D "
                             "(height, width)")
    if expected is not None and tuple(shape) != expected:
        raise InputFileError(shown, f"is a {shape[1]}x{shape[0]} depth image; the camera's is "
                             f"{expected[1]}x{expected[0]} (the rig's [camera] intrinsics)")
    declared = int(np.prod(shape, dtype=object)) * dtype.itemsize
    held = len(raw) - fh.tell()
    if declared != held:
        raise InputFileError(shown, f"is not a readable .npy file (its header declares shape "
                             f"{tuple(shape)} of {dtype}, {declared} bytes of data; the file "
                             f"holds {held}): nothing was allocated")
    return tuple(shape), dtype


def _npy(raw: bytes, shown: str, expected: tuple[int, int] | None = None) -> np.ndarray:
    _npy_header(raw, shown, expected)  # before np.load allocates what the header says
    try:
        arr = np.load(io.BytesIO(raw), allow_pickle=False)
    except ValueError as exc:
        if "allow_pickle" in str(exc) or "Object arrays" in str(exc):
            raise InputFileError(shown, "holds Python objects (a pickle), which gimbalpin never "
                                 "loads; save the depth as a float32 or float64 array") from None
        raise InputFileError(shown, f"is not a readable .npy file ({exc})") from None
    except (OSError, EOFError) as exc:
        raise InputFileError(shown, f"is not a readable .npy file ({exc})") from None
    if not isinstance(arr, np.ndarray):  # pragma: no cover - np.load of .npy gives an array
        raise InputFileError(shown, "is not a .npy array")
    if arr.dtype.kind != "f" or arr.dtype.itemsize not in (4, 8):
        hint = (" (a 16-bit depth in millimetres goes in a PNG, or divide it by 1000.0)"
                if arr.dtype.kind in "iu" else "")
        raise InputFileError(shown, f"holds {arr.dtype} values; a .npy depth image is float32 "
                             f"or float64 z-depth in metres{hint}")
    if arr.ndim != 2:
        raise InputFileError(shown, f"is an array of shape {arr.shape}; a depth image is 2-D "
                             "(height, width)")
    return np.ascontiguousarray(arr, dtype=arr.dtype.newbyteorder("="))


def _png_header(raw: bytes, shown: str) -> tuple[int, int, int, int]:
    """(width, height, bit depth, colour type) from the PNG's IHDR chunk."""
    if len(raw) < 33 or raw[12:16] != b"IHDR":
        raise InputFileError(shown, "is not a readable PNG (no IHDR header)")
    width, height, depth, colour = struct.unpack(">IIBB", raw[16:26])
    return width, height, depth, colour


#: Adam7's passes: (first column, first row, column step, row step).
_ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2),
          (0, 1, 1, 2))


def _png_data_bytes(width: int, height: int, interlaced: bool) -> int:
    """Bytes of filtered image data a 16-bit grayscale PNG of this size decompresses to."""
    if not interlaced:
        return height * (1 + 2 * width)
    total = 0
    for x0, y0, dx, dy in _ADAM7:
        cols = -(-(width - x0) // dx) if width > x0 else 0
        rows = -(-(height - y0) // dy) if height > y0 else 0
        if cols and rows:
            total += rows * (1 + 2 * cols)
    return total


def _png_rows_complete(raw: bytes, shown: str, width: int, height: int) -> None:
    """Refuse a PNG whose compressed image data holds fewer (or more) rows than its header says.

    Pillow reads the rows a short zlib stream lacks as zeros, which a depth PNG means "no
    depth": a third of the image would silently vanish. So the IDAT chunks are decompressed
    here first, at most one byte more than the header's size needs (no decompression bomb),
    and must hold exactly that.
    """
    import zlib

    interlaced = len(raw) > 28 and raw[28] == 1
    need = _png_data_bytes(width, height, interlaced)
    pos, parts = 8, []
    while pos + 8 <= len(raw):
        (length,) = struct.unpack(">I", raw[pos:pos + 4])
        kind = raw[pos + 4:pos + 8]
        if kind == b"IDAT":
            parts.append(raw[pos + 8:pos + 8 + length])
        if kind == b"IEND":
            break
        pos += 12 + length
    stream = zlib.decompressobj()
    try:
        data = stream.decompress(b"".join(parts), need + 1)
    except zlib.error as exc:
        raise InputFileError(shown, f"is not a readable PNG (its image data: {exc})") from None
    if len(data) != need or not stream.eof:
        rows = len(data) * height // need if need else 0
        if len(data) > need:
            raise InputFileError(shown, f"is not a readable PNG: its image data holds more "
                                 f"than the {height} rows its header declares")
        raise InputFileError(shown, f"is not a readable PNG: its image data holds about {rows} "
                             f"of the {height} rows its header declares ({len(data)} of {need} "
                             "bytes; the missing rows would read as 'no depth')")


def _png(raw: bytes, shown: str, expected: tuple[int, int] | None) -> np.ndarray:
    width, height, bits, colour = _png_header(raw, shown)
    if bits != 16 or colour != 0:
        kind = {0: "grayscale", 2: "RGB", 3: "palette", 4: "grayscale+alpha", 6: "RGBA"}.get(
            colour, f"colour type {colour}")
        article = "an" if bits == 8 else "a"
        raise InputFileError(shown, f"is {article} {bits}-bit {kind} PNG; a depth PNG is 16-bit "
                             "grayscale (one channel) in millimetres")
    if expected is not None and (height, width) != expected:
        raise InputFileError(shown, f"is a {width}x{height} image; the camera's is "
                             f"{expected[1]}x{expected[0]} (the rig's [camera] intrinsics)")
    _png_rows_complete(raw, shown, width, height)  # before Pillow fills what is missing
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - Pillow comes with the default install
        raise MissingDependencyError("reading a PNG depth image", "pillow", "all") from None
    try:
        with Image.open(io.BytesIO(raw), formats=["PNG"]) as img:
            img.load()
            arr = np.asarray(img)
    except (OSError, SyntaxError, ValueError, Image.DecompressionBombError) as exc:
        raise InputFileError(shown, f"is not a readable PNG ({exc})") from None
    if arr.shape != (height, width) or arr.dtype.kind not in "iu" or arr.size and (
            int(arr.min()) < 0 or int(arr.max()) > 65535):
        raise InputFileError(shown, "did not decode to 16-bit depths (a grayscale PNG in "
                             "millimetres)")
    out = arr.astype(np.float32)
    out /= np.float32(1000.0)  # millimetres to metres; 0 (no depth) stays 0: NaN flow
    return out


def load_depth(path: str | os.PathLike[str], intrinsics: Intrinsics | None = None
               ) -> np.ndarray:
    """A depth image from a file (module docstring).

    Args:
        path: a ``.npy`` (float z-depth [m]) or a 16-bit grayscale PNG (z-depth [mm]).
        intrinsics: the camera; when given, the image must be its (height, width).

    Returns:
        (H, W) z-depth in the optical frame [m]: the ``.npy``'s dtype (native byte order), or
        float32 for a PNG.

    Raises:
        InputFileError: not a regular file or too large (:mod:`gimbalpin.files`), neither a
            .npy nor a PNG, a pickle, not float (.npy) or not 16-bit grayscale (PNG), not 2-D,
            or not the camera's size; each message names the file and the fix.
    """
    shown = shown_path(path)
    raw = read_input_bytes(path, _WHAT, MAX_DEPTH_BYTES)
    expected = None if intrinsics is None else (intrinsics.height, intrinsics.width)
    if raw.startswith(_NPY_MAGIC):
        arr = _npy(raw, shown, expected)
    elif raw.startswith(_PNG_MAGIC):
        arr = _png(raw, shown, expected)
    else:
        raise InputFileError(shown, f"is neither a NumPy .npy file nor a PNG image; give {_WHAT}")
    if expected is not None and arr.shape != expected:
        raise InputFileError(shown, f"is a {arr.shape[1]}x{arr.shape[0]} depth image; the "
                             f"camera's is {expected[1]}x{expected[0]} (the rig's [camera] "
                             "intrinsics)")
    return arr

