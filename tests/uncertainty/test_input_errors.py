"""The inputs' errors: units, std and covariance forms, the attitude's frame, refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gimbalpin.errors import InvalidInputError
from gimbalpin.uncertainty import InputErrors, ellipse_of, errors_from_mapping
from gimbalpin.uncertainty.ellipse import chi2_2


def test_units_scale_std_and_covariance():
    e = errors_from_mapping({"attitude": {"std": [0.2, 0.2, 2], "units": "deg",
                                          "frame": "body"},
                             "position": {"std": 150, "units": "cm"},
                             "body_rate": {"covariance": [[4, 1], [1, 9]], "units": "mrad/s"},
                             "target_velocity": {"std": 36, "units": "km/h"}})
    assert e.attitude_frame == "body"
    np.testing.assert_allclose(np.diag(e.covariances["attitude"]),
                               np.radians([0.2, 0.2, 2.0]) ** 2, rtol=1e-15)
    assert e.sized("position", 3) == pytest.approx(np.eye(3) * 1.5**2, rel=1e-15)
    np.testing.assert_allclose(e.covariances["body_rate"], np.array([[4, 1], [1, 9]]) * 1e-6)
    assert e.sized("target_velocity", 3)[2, 2] == pytest.approx(100.0, rel=1e-15)
    assert e.blocks == ("attitude", "position", "body_rate", "target_velocity")
    back = errors_from_mapping(e.to_dict())
    for b in e.blocks:
        np.testing.assert_array_equal(back.covariances[b], e.covariances[b])
    assert back.attitude_frame == "body"


def test_sizes_are_checked_where_used():
    e = InputErrors.from_std(gimbal=[0.1, 0.2, 0.3])
    assert e.sized("gimbal", 3).shape == (3, 3)
    with pytest.raises(InvalidInputError, match="uncertainty.gimbal"):
        e.sized("gimbal", 2)


@pytest.mark.parametrize("cov, match", [
    ([[1, 0], [0.5, 1]], "symmetric"), ([[1, 2], [2, 1]], "positive semi-definite"),
    ([[float("nan")]], "finite"), ([[1, 2, 3]], "square")])
def test_bad_covariances(cov, match):
    with pytest.raises(InvalidInputError, match=match):
        InputErrors({"position": np.array(cov, dtype=float)})


def test_unknown_frame_and_block():
    with pytest.raises(InvalidInputError, match="uncertainty.attitude.frame"):
        InputErrors(attitude_frame="north")
    with pytest.raises(InvalidInputError, match="uncertainty.wind"):
        InputErrors({"wind": np.eye(1)})


def test_ellipse_axes_azimuth_and_coverage():
    a, b, az = 3.0, 1.0, math.radians(30.0)  # major axis 30 deg east of north
    major = np.array([math.sin(az), math.cos(az)])
    minor = np.array([-major[1], major[0]])
    C = a * a * np.outer(major, major) + b * b * np.outer(minor, minor)
    e = ellipse_of([10.0, -5.0], C)
    assert (e.semi_major, e.semi_minor) == (pytest.approx(a, rel=1e-12),
                                            pytest.approx(b, rel=1e-12))
    assert e.azimuth_deg == pytest.approx(30.0, abs=1e-10)
    ring = e.polygon(0.95, 72)
    assert np.all(ring[0] == ring[-1])
    x, y = ring[:, 0], ring[:, 1]
    assert 0.5 * np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]) > 0  # counter-clockwise
    assert chi2_2(0.95) == pytest.approx(5.991464547107979, rel=1e-15)
    rng = np.random.default_rng(0)
    pts = rng.multivariate_normal([10.0, -5.0], C, size=200_000)
    assert abs(np.mean(e.contains(pts)) - 0.95) < 0.003
    on = e.polygon(0.95, 8)[:-1]
    d = on - e.center
    m2 = np.einsum("ni,ij,nj->n", d, np.linalg.inv(C), d)
    np.testing.assert_allclose(m2, chi2_2(0.95), rtol=1e-12)


@pytest.mark.parametrize("block, match", [
    ({"position": {"covariance": [[1e308, 0, 0], [0, 1e308, 0], [0, 0, 1e308]]}},
     "standard deviations up to"),
    ({"position": {"std": 1e300}}, "standard deviations up to"),
    ({"attitude": {"std": 200, "units": "deg"}}, "standard deviations up to"),
])
def test_huge_errors_are_refused_before_any_arithmetic(block, match):
    with pytest.raises(InvalidInputError, match=match):
        errors_from_mapping(block)
    with pytest.raises(InvalidInputError, match="uncertainty.position"):
        InputErrors({"position": np.eye(3) * 1e308})


def test_the_library_takes_a_block_and_refuses_other_things():
    from gimbalpin.uncertainty.inputs import as_errors

    e = as_errors({"pixel": {"std": 2.0}})
    assert e.covariances["pixel"][0, 0] == 4.0
    assert as_errors(None).blocks == ()
    with pytest.raises(InvalidInputError, match="errors"):
        as_errors([1, 2])
    with pytest.raises(InvalidInputError, match="uncertainty.position"):
        InputErrors({"position": "abc"})


def test_chi_square_quantiles():
    from gimbalpin.uncertainty.agreement import chi2_quantile

    # the tables' values (e.g. NIST/SEMATECH e-Handbook, 1.3.6.7.4) to their printed digits
    for dof, q in ((1, 3.841), (2, 5.991), (3, 7.815), (4, 9.488), (6, 12.592)):
        assert chi2_quantile(dof, 0.95) == pytest.approx(q, abs=6e-4)
    assert chi2_quantile(1, 0.95) == pytest.approx(1.959963984540054 ** 2, rel=1e-12)
