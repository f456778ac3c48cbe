"""Range-bearing model (C4): values, inverse, Jacobians against finite differences."""

import math

import numpy as np
import pytest

from slamnav.geometry import numerical_jacobian
from slamnav.models.range_bearing import g, g_jac, h, h_batch, h_jac, sensor_pose

OFFSETS = [None, np.array([0.3, -0.2, 0.4]), np.array([-0.5, 0.1, -math.pi / 2])]


def test_hand_computed_values():
    z = h(np.array([1.0, 1.0, math.pi / 2]), np.array([1.0, 3.0]))
    assert z == pytest.approx([2.0, 0.0], abs=1e-12)
    z = h(np.array([0.0, 0.0, 0.0]), np.array([-1.0, 0.0]))
    assert z[0] == pytest.approx(1.0) and abs(abs(z[1]) - math.pi) < 1e-12
    # sensor 1 m ahead, looking left: a landmark at (1, 2) is 2 m straight ahead of it
    z = h(np.zeros(3), np.array([1.0, 2.0]), offset=np.array([1.0, 0.0, math.pi / 2]))
    assert z == pytest.approx([2.0, 0.0], abs=1e-12)


@pytest.mark.parametrize("k", range(6))
@pytest.mark.parametrize("oi", range(len(OFFSETS)))
def test_jacobians_match_finite_differences(k, oi):
    rng = np.random.default_rng(k)
    off = OFFSETS[oi]
    x = np.array([*rng.normal(size=2) * 3, rng.uniform(-math.pi, math.pi)])
    m = x[:2] + rng.uniform(1, 8) * np.array([math.cos(k), math.sin(k)])
    hx, hm = h_jac(x, m, off)
    assert np.allclose(hx, numerical_jacobian(lambda v: h(v, m, off), x, angle_out=[1]), atol=1e-7)
    assert np.allclose(hm, numerical_jacobian(lambda v: h(x, v, off), m, angle_out=[1]), atol=1e-7)
    z = h(x, m, off)
    gx, gz = g_jac(x, z, off)
    assert np.allclose(gx, numerical_jacobian(lambda v: g(v, z, off), x), atol=1e-7)
    assert np.allclose(gz, numerical_jacobian(lambda v: g(x, v, off), z), atol=1e-7)


@pytest.mark.parametrize("oi", range(len(OFFSETS)))
def test_g_inverts_h_and_batch_matches(oi):
    rng = np.random.default_rng(5)
    off = OFFSETS[oi]
    x = np.array([0.5, -1.0, 3.0])
    M = rng.uniform(-10, 10, size=(50, 2))
    Z = h_batch(x, M, off)
    for m, z in zip(M, Z):
        assert np.allclose(h(x, m, off), z, atol=1e-12)
        assert np.allclose(g(x, z, off), m, atol=1e-9)
    assert np.all(Z[:, 1] >= -math.pi) and np.all(Z[:, 1] < math.pi)


def test_bearing_near_pi_wraps():
    # landmark just behind: bearings either side of +-pi must differ by a small amount
    x = np.zeros(3)
    a = h(x, np.array([-5.0, 1e-3]))[1]
    b = h(x, np.array([-5.0, -1e-3]))[1]
    assert a > 3.14 and b < -3.14
    hx, _ = h_jac(x, np.array([-5.0, 1e-3]))
    assert np.allclose(hx, numerical_jacobian(lambda v: h(v, np.array([-5.0, 1e-3])), x,
                                              angle_out=[1]), atol=1e-7)


def test_sensor_pose():
    s = sensor_pose(np.array([1.0, 2.0, math.pi / 2]), np.array([1.0, 0.0, 0.1]))
    assert s == pytest.approx([1.0, 3.0, math.pi / 2 + 0.1])
    assert sensor_pose(np.array([1.0, 2.0, 0.3])) == pytest.approx([1.0, 2.0, 0.3])
