"""Every bound gimbalpin puts on what an input may cost, in one place (README, "Limits").

An input's cost is not always bounded by its size: a 190 KB URDF with 1,000 revolute joints
makes Pinocchio's workspace grow past 20 GB (it grows as the cube of the joints), 6,000 nested
links crash its parser, a 200-byte ``.npy`` header can declare 10^16 elements, a rig config can
declare a camera of 10^14 pixels. So each input is bounded by what it will cost, and refused in
one line before the cost is paid:

* files by their size (:data:`MAX_URDF_BYTES`, ... ; read by :mod:`gimbalpin.io.reading`);
* a URDF's tree by its links, moving joints, depth and placements
  (:func:`gimbalpin.model.urdf_tree.check_tree`, before Pinocchio or yourdfpy sees it);
* arrays by the memory they need (:func:`check_memory`, before they are allocated), and a
  camera by its image's sides (:data:`MAX_IMAGE_SIDE`);
* counts and numbers given on the command line by the bounds below (checked where they are
  parsed, :mod:`gimbalpin.cli.common`).

The module imports nothing of gimbalpin but its errors (the bottom layer).
"""

from __future__ import annotations

import contextlib
import os
import resource

from ..errors import InvalidInputError

__all__ = [
    "FLOW_BYTES_PER_PIXEL",
    "MAX_AIM_SAMPLES",
    "MAX_ELLIPSES",
    "MAX_MONTE_CARLO_SAMPLES",
    "MAX_UNCERTAIN_COMMANDS",
    "MAX_UNCERTAINTY_STD",
    "MAX_CHECK_SAMPLES",
    "MAX_CONFIG_BYTES",
    "MAX_CSV_BYTES",
    "MAX_DEM_BYTES",
    "MAX_DEM_NODES",
    "MAX_DEPTH_BYTES",
    "MAX_EXPOSURE",
    "MAX_CAMERA_PX",
    "MAX_IMAGE_SIDE",
    "MAX_LENS_COEFFICIENT",
    "MAX_JSON_BYTES",
    "MAX_LOG_QUATERNION_REPAIR",
    "MAX_OPTION_VALUE",
    "MAX_REPLAY_SAMPLES",
    "MAX_SERVER_LOG_LINES",
    "MAX_TARGET_DISTANCE",
    "MAX_ULOG_BYTES",
    "MAX_URDF_ANGLE",
    "MAX_URDF_BYTES",
    "MAX_URDF_DEPTH",
    "MAX_URDF_DOF",
    "MAX_URDF_LINKS",
    "MAX_URDF_OFFSET",
    "MIN_EXPOSURE",
    "available_memory",
    "check_memory",
    "format_bytes",
]

# ------------------------------------------------------------------ files [bytes]
#: Largest URDF accepted [bytes]; real robot descriptions are far smaller.
MAX_URDF_BYTES = 50 * 1024 * 1024
#: Largest rig config (TOML) accepted [bytes].
MAX_CONFIG_BYTES = 1 << 20
#: Largest state file or JSON report accepted [bytes].
MAX_JSON_BYTES = 1 << 20
#: Largest states CSV accepted [bytes] (about a million rows).
MAX_CSV_BYTES = 200 << 20
#: Largest PX4 ULog accepted [bytes] (pyulog streams it; hours of flight are far smaller).
MAX_ULOG_BYTES = 2 << 30
#: Largest depth file accepted [bytes] (a 4K float64 image is 66 MB).
MAX_DEPTH_BYTES = 512 << 20
#: Largest elevation model file accepted [bytes] (an SRTM 1 arc-second tile is 25.9 MB; a
#: float32 GeoTIFF of a 1-degree tile at 1 arc-second is 52 MB).
MAX_DEM_BYTES = 1 << 30
#: Most nodes of one elevation model, all its tiles stitched (four 1 arc-second SRTM tiles are
#: 7201 x 7201 = 52 million nodes: 207 MB of float32 heights, plus 24 bytes a node of W
#: positions for the part a ray reaches).
MAX_DEM_NODES = 64_000_000

# ------------------------------------------------------------------ a target
#: Farthest a target may be from the body to be aimed at [m] (a million km: no camera on a UAV
#: holds anything farther; beyond it a typo, and near the float range's end the range squared
#: of the aim's conditioning overflows, which made a 1e300 m target a "singular" aim).
MAX_TARGET_DISTANCE = 1e9 * 1e3

# ------------------------------------------------------------------ a URDF's tree
#: Most links a URDF may have (Pinocchio's parser takes time quadratic in them: 20,000 take 5 s).
MAX_URDF_LINKS = 2000
#: Most degrees of freedom its moving joints may have (revolute, continuous, prismatic: 1;
#: planar: 3; floating: 6). Pinocchio's workspace grows as their cube: 64 take about 25 MB,
#: 200 take 1 GB, 1,000 more than 20 GB.
MAX_URDF_DOF = 64
#: Deepest chain of links from the root. Pinocchio's parser recurses along it, about 2 KiB of
#: stack per link, and crashes with a segmentation fault where the stack ends: past 3,000
#: links on a main thread's 8 MiB, past 250 on a 512 KiB thread stack (macOS's default).
MAX_URDF_DEPTH = 100
#: Largest |coordinate| of any ``<origin xyz>`` [m]: a placement farther than this is a typo
#: (or a crafted file), and would make every result huge or not finite.
MAX_URDF_OFFSET = 1e6
#: Largest |angle| of any ``<origin rpy>`` [rad].
MAX_URDF_ANGLE = 1e6

# ------------------------------------------------------------------ arrays and counts
#: Largest width or height of a camera's image [px] (a config's ``[camera]``).
MAX_IMAGE_SIDE = 65536
#: Largest focal length, |principal point| and |skew| of a camera [px] (a 4000 mm telephoto on
#: 1.5 um pixels is 2.7e6 px): beyond, the numbers are a typo and the optics' results huge.
MAX_CAMERA_PX = 1e7
#: Largest |distortion coefficient| of a lens model (calibrated rational models reach tens).
MAX_LENS_COEFFICIENT = 1e6
#: Bytes per pixel that ``gimbalpin flow`` needs at most (measured: about 240 with
#: ``--exposure`` on a 1920x1080 image), checked against the memory available before it starts.
FLOW_BYTES_PER_PIXEL = 256
#: Most samples a replay makes (about 5.5 hours at 50 Hz).
MAX_REPLAY_SAMPLES = 1_000_000
#: Most random states ``gimbalpin check`` draws per mode (about 1 GB and 5 minutes).
MAX_CHECK_SAMPLES = 100_000

# ------------------------------------------------------------------ numbers on the command line
#: Largest |value| of a number given on the command line: a coordinate [m], a velocity [m/s], a
#: pixel or pixel rate [px, px/s], a rate [Hz] (whose smallest positive value is its inverse).
#: Beyond it, results overflow or mean nothing.
MAX_OPTION_VALUE = 1e9
#: Shortest and longest exposure time accepted [s] (``flow --exposure``).
MIN_EXPOSURE = 1e-9
MAX_EXPOSURE = 3600.0

# ------------------------------------------------------------------ logs, the viewer
#: A PX4 log's attitude quaternion whose norm is off 1 by more than
#: :data:`gimbalpin.conventions.QUATERNION_NORM_TOLERANCE` is normalised (said once per log)
#: up to this deviation; beyond it (a zero quaternion, corrupt data) the log is refused.
MAX_LOG_QUATERNION_REPAIR = 0.01
#: Most error lines the viewer's server writes (one per error); then one line saying how many
#: more it left out.
MAX_SERVER_LOG_LINES = 100

# ------------------------------------------------------------------ uncertainty
#: Largest standard deviation of each kind of input error (README "How sure"): beyond, first
#: order means nothing and a sampled attitude wraps (angles pi/2 rad; rates [rad/s], lengths
#: [m], speeds [m/s], pixels [px], pixel rates [px/s], lens coefficients).
MAX_UNCERTAINTY_STD = {"angle": 1.5707963267948966, "rate": 100.0, "length": 1e5,
                       "speed": 1e3, "px": 1e5, "px/s": 1e6, "1": 1e3}
#: Most samples of one Monte Carlo (their memory is checked too).
MAX_MONTE_CARLO_SAMPLES = 10_000_000
#: Most samples of an aim's Monte Carlo (one aim each: about 0.1 ms on a 2-axis rig, 0.6 ms
#: on a 3-axis head).
MAX_AIM_SAMPLES = 100_000
#: Most footprint corner ellipses one run writes (4 a footprint; 0.9 ms each).
MAX_ELLIPSES = 40_000
#: Most track commands one run gives an uncertainty (2 ms each).
MAX_UNCERTAIN_COMMANDS = 30_000


def format_bytes(n: float) -> str:
    """A size for a message: ``"1.5 GiB"``."""
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PiB"  # pragma: no cover


def _meminfo_available() -> int | None:
    with contextlib.suppress(OSError, ValueError):
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    pages = getattr(os, "sysconf_names", {}).get("SC_AVPHYS_PAGES")
    if pages is not None:
        with contextlib.suppress(OSError, ValueError):
            return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    return None


def _address_space_left() -> int | None:
    """What the address-space limit (``ulimit -v``, RLIMIT_AS) leaves this process [bytes]."""
    try:
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (OSError, ValueError, AttributeError):  # pragma: no cover - not POSIX
        return None
    if soft == resource.RLIM_INFINITY:
        return None
    with contextlib.suppress(OSError, ValueError, IndexError):
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmSize:"):
                    return max(0, soft - int(line.split()[1]) * 1024)
    return soft


def _cgroup_left() -> int | None:
    """What a cgroup v2 memory limit (a container's) leaves [bytes], if there is one."""
    with contextlib.suppress(OSError, ValueError):
        with open("/sys/fs/cgroup/memory.max", encoding="ascii") as fh:
            top = fh.read().strip()
        if top == "max":
            return None
        with open("/sys/fs/cgroup/memory.current", encoding="ascii") as fh:
            return max(0, int(top) - int(fh.read().strip()))
    return None


def available_memory() -> int | None:
    """The memory this process can still allocate [bytes], or None where it cannot be told.

    The least of the system's available memory (``MemAvailable``), what the address-space
    limit leaves (RLIMIT_AS) and what a cgroup memory limit leaves.
    """
    known = [m for m in (_meminfo_available(), _address_space_left(), _cgroup_left())
             if m is not None]
    return min(known) if known else None


def check_memory(nbytes: float, field: str, what: str, fix: str = "") -> None:
    """Refuse, before allocating, arrays that need more memory than is available.

    Args:
        nbytes: the bytes the arrays will take (an estimate that errs high).
        field: the input that sets their size, as the user named it (``"camera.width"``).
        what: what they are, for the message (``"the flow field of a 60000x60000 image"``).
        fix: how to make them smaller (appended to the message).

    Raises:
        InvalidInputError: ``nbytes`` is more than :func:`available_memory` (nothing is
            allocated).
    """
    avail = available_memory()
    if avail is None or nbytes <= avail:
        return
    hint = f"; {fix}" if fix else ""
    raise InvalidInputError(field, f"a size whose arrays fit in the memory available "
                            f"({format_bytes(avail)}){hint}",
                            f"{what}, which needs {format_bytes(nbytes)}")
