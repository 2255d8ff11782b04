"""A camera whose image would cost more than it can hold is refused before any array (issue 22).

Through the command line in a child under a memory cap (tests/capped.py), and through
``Intrinsics``: numpy numbers are taken as plain ones, an image side is bounded
(:data:`gimbalpin.checks.costs.MAX_IMAGE_SIDE`).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import gimbalpin as gp
from capped import one_line_refusal, run
from gimbalpin.checks.costs import MAX_IMAGE_SIDE
from gimbalpin.model.camera import Intrinsics
from small_camera import small_camera_config

_config = small_camera_config


@pytest.mark.parametrize("w, h, needle", [(10**7, 10**7, "camera.width"),
                                          (64, MAX_IMAGE_SIDE + 1, "camera.height"),
                                          (60000, 60000, "camera.width/height")])
def test_a_camera_too_large_to_hold_is_refused_before_any_array(tmp_path, w, h, needle):
    cfg = _config(tmp_path, w, h)
    argv = ["flow", str(tmp_path / "s.json"), "--ground-height", "0", "--config", str(cfg),
            "--out", "f.npz"]
    r = run(argv, cwd=tmp_path, cap=2 << 30)
    assert one_line_refusal(r, needle) is None, r.stderr
    assert not (tmp_path / "f.npz").exists()
    if w > MAX_IMAGE_SIDE or h > MAX_IMAGE_SIDE:  # refused by any command that loads the rig
        r = run(["config", "--check", str(cfg)], cwd=tmp_path)
        assert one_line_refusal(r, needle) is None, r.stderr


def test_intrinsics_take_numpy_numbers_and_refuse_what_is_not_one():
    k = Intrinsics(np.float32(800), np.float64(800), np.int64(960), 540, np.int64(1920),
                   np.uint16(1080))
    assert (type(k.width), type(k.height), type(k.fx), type(k.cx)) == (int, int, float, float)
    assert json.dumps(k.as_dict())  # plain numbers
    assert Intrinsics.from_mapping({**k.as_dict(), "width": np.int32(640)}).width == 640
    for field, bad in (("width", np.bool_(True)), ("width", True), ("height", 1080.0),
                       ("height", np.float64(1080)), ("width", 0), ("width", np.int64(-5)),
                       ("fx", np.bool_(False)), ("fx", "800"), ("cx", np.nan),
                       ("width", MAX_IMAGE_SIDE + 1), ("fy", 10**400)):
        args = {**k.as_dict(), field: bad}
        with pytest.raises(gp.InvalidInputError, match=rf"^camera\.{field}"):
            Intrinsics(**args)
