"""The Monte Carlo's sampled attitudes: the compiled pass equals the numpy code, and both equal
exp([phi]x) R_WB (world) or R_WB exp([phi]x) (body) by Pinocchio's exp3."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from gimbalpin.motion.kernels import accelerator
from gimbalpin.uncertainty import sampling


@pytest.mark.parametrize("frame", ["world", "body"])
def test_perturbed_attitudes(frame, monkeypatch):
    rng = np.random.default_rng(4)
    R = pin.exp3(rng.normal(size=3))
    phi = rng.normal(size=(20_000, 3)) * np.repeat([1e-7, 1e-3, 0.3], [50, 50, 19_900])[:, None]
    compiled = sampling._perturbed_attitudes(R, phi, frame)
    monkeypatch.setattr(sampling, "kernels", lambda size: None)
    plain = sampling._perturbed_attitudes(R, phi, frame)
    if accelerator() == "numba":
        np.testing.assert_allclose(compiled, plain, rtol=0, atol=4e-16)
    for i in range(0, len(phi), 997):
        E = pin.exp3(phi[i])
        np.testing.assert_allclose(plain[i], E @ R if frame == "world" else R @ E, rtol=0,
                                   atol=1e-15)
