"""The package (``gimbalpin/__init__.py``): a light import, its exports sorted and present, and
the names retired from them gone."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

import gimbalpin as gp


def test_import_is_light():
    code = ("import sys, gimbalpin; bad = [m for m in ('meshcat', 'matplotlib', 'yourdfpy', "
            "'pyulog', 'trimesh') if m in sys.modules]; print(bad)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_package_exports_are_sorted_and_exist():
    assert gp.__all__ == sorted(gp.__all__)
    for name in gp.__all__:
        assert hasattr(gp, name), name
    assert np.isfinite(gp.STABILIZER_SINGULARITY_TOL)


def test_retired_names_leave_the_exports():
    assert "BatchKinematics" not in gp.__all__ and "frame_twist" not in gp.__all__
