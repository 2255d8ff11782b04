"""Where the suite finds the real ArduPilot log: ``../shared/data/ardupilot/log171.bin`` beside the
checkout, or the folder named by ``GIMBALPIN_ARDUPILOT_DATA`` (as :mod:`px4_data` finds PX4's).

Tests that need it skip where it is absent, unless ``GIMBALPIN_REQUIRE_ARDUPILOT_DATA`` is set."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

DATA = Path(os.environ.get("GIMBALPIN_ARDUPILOT_DATA")
            or Path(__file__).resolve().parents[2] / "shared" / "data" / "ardupilot")
LOG171 = DATA / "log171.bin"
if os.environ.get("GIMBALPIN_REQUIRE_ARDUPILOT_DATA") and not LOG171.is_file():
    raise RuntimeError(f"GIMBALPIN_REQUIRE_ARDUPILOT_DATA is set but {LOG171} is missing")
needs_log171 = pytest.mark.skipif(
    not LOG171.is_file(), reason=f"no {LOG171} (set GIMBALPIN_ARDUPILOT_DATA to its folder)")
