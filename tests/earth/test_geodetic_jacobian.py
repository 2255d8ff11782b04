"""The exact d(lat, lon, h)/d(p_W) against central differences of pymap3d's conversion."""

from __future__ import annotations

import numpy as np
import pytest

from gimbalpin.earth.geodetic import geodetic_from_enu, geodetic_jacobian


@pytest.mark.parametrize("origin", [(47.4, 8.5, 400.0), (-33.9, 151.2, 20.0),
                                    (64.1, -21.9, 0.0), (0.5, 179.5, 100.0)])
def test_geodetic_jacobian(origin):
    rng = np.random.default_rng(int(origin[0] * 10) % 97)
    for _ in range(5):
        p = rng.uniform(-20_000, 20_000, 3) * np.array([1, 1, 0.01])
        J = geodetic_jacobian(p, origin)
        h = 0.5  # m: the rounding of degrees (1e-15 of 50 deg) over 1 m is 1e-14 deg/m
        F = np.array([(geodetic_from_enu(p + h * e, origin) - geodetic_from_enu(p - h * e,
                                                                                 origin))
                      / (2 * h) for e in np.eye(3)]).T
        # degrees per metre ~1e-5: compare each row at its own scale (relative 1e-6)
        for row in range(2):
            np.testing.assert_allclose(J[row], F[row], rtol=0, atol=1e-6 * np.abs(F[row]).max())
        np.testing.assert_allclose(J[2], F[2], rtol=0, atol=1e-6)
