"""slamnav.models.noise.odometry_cov: scales with the motion, sign-blind, positive definite."""

import doctest

import numpy as np
import pytest

import slamnav.models.noise as noise
from slamnav.models.noise import odometry_cov


def test_scales_with_distance_and_turn():
    c1 = odometry_cov(np.array([1.0, 0.0, 0.0]))
    c2 = odometry_cov(np.array([2.0, 0.0, 0.0]))
    assert c2[0, 0] > 3.5 * c1[0, 0]  # std ~ linear in distance
    ct = odometry_cov(np.array([0.0, 0.0, 1.0]))
    assert ct[2, 2] == pytest.approx((0.05 + 1e-4) ** 2)
    assert ct[0, 0] == pytest.approx(1e-8)  # only the floor for a turn on the spot


@pytest.mark.parametrize("delta", [[1.0, 0.2, 0.3], [0.5, -0.1, -0.2]])
def test_reversing_gets_the_same_uncertainty(delta):
    d = np.array(delta)
    assert np.allclose(odometry_cov(d), odometry_cov(-d))


def test_positive_definite_when_still():
    c = odometry_cov(np.zeros(3))
    assert np.all(np.linalg.eigvalsh(c) > 0)


def test_doctest():
    res = doctest.testmod(noise, extraglobs={"np": np})
    assert res.attempted >= 1 and res.failed == 0
