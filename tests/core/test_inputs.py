"""Messages (``gimbalpin.checks.values``): plain numbers, and the role a joint plays."""

from __future__ import annotations

import numpy as np
import pytest

import gimbalpin as gp
from gimbalpin.checks.values import describe


def test_messages_show_plain_numbers_and_the_role():
    assert describe(np.float64("nan")) == "nan" and describe(np.int64(3)) == "3"
    text = gp.default_urdf_path().read_text()
    names = dict(gp.RigSettings().names, gimbal_pitch="tilt_joint")
    with pytest.raises(gp.MissingNameError, match=r"roles.gimbal_pitch"):
        gp.Rig.from_urdf_string(text, settings=gp.RigSettings(names=names))
