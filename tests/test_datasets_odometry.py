"""Odometry from sampled controls: Jacobians, merged arcs vs sequential composition."""

import numpy as np
import pytest

from slamnav.datasets.gps import fit_heading, reject_jumps
from slamnav.datasets.odometry import (arc_increment, arc_increment_jac, car_arc, car_arc_jac,
                                       conjugate, conjugate_jac, dead_reckoning, fill_cuts,
                                       hold_grid, merge_steps)
from slamnav.geometry import compose, compose_jac, inverse, numerical_jacobian


@pytest.mark.parametrize("s,dth", [(1.2, 0.3), (0.5, 1e-7), (-0.7, -0.2), (0.0, 0.4)])
def test_arc_jacobian_matches_finite_differences(s, dth):
    f = lambda x: arc_increment(x[0], x[1])
    J = arc_increment_jac(s, dth)
    assert np.allclose(J, numerical_jacobian(f, np.array([s, dth]), angle_out=[2]), atol=1e-7)


def test_arc_is_exact_circle():
    # a quarter circle of radius 2
    d = arc_increment(np.pi, np.pi / 2)
    assert np.allclose(d, [2.0, 2.0, np.pi / 2])
    # straight line and reversing keep the sign
    assert np.allclose(arc_increment(-1.0, 0.0), [-1.0, 0.0, 0.0])


@pytest.mark.parametrize("ve,steer", [(5.0, 0.2), (-2.0, -0.4), (3.0, 0.0)])
def test_car_arc_jacobian(ve, steer):
    f = lambda u: np.array(car_arc(u[0], u[1], 0.025, 2.83, 0.76))
    J = car_arc_jac(np.array(ve), np.array(steer), 0.025, 2.83, 0.76)
    assert np.allclose(J, numerical_jacobian(f, np.array([ve, steer])), atol=1e-7)


def test_car_arc_encoder_correction():
    # turning left, the left encoder wheel is slower than the axle centre
    s, dth = car_arc(np.array([1.0]), np.array([0.3]), np.array([1.0]), 2.83, 0.76)
    assert s[0] > 1.0
    assert np.isclose(dth[0], s[0] * np.tan(0.3) / 2.83)


def test_conjugate_is_rigid_offset_and_jacobian():
    rng = np.random.default_rng(0)
    off = np.array([3.78, 0.5, 0.1])
    for _ in range(5):
        d = rng.normal(size=3)
        want = compose(compose(inverse(off), d), off)
        assert np.allclose(conjugate(d, off), want)
        J = numerical_jacobian(lambda x: conjugate(x, off), d, angle_out=[2])
        assert np.allclose(conjugate_jac(d, off), J, atol=1e-6)


def test_merge_steps_equals_sequential_composition():
    rng = np.random.default_rng(1)
    n = 30
    d = np.c_[rng.normal(1, 0.3, n), rng.normal(0, 0.1, n), rng.normal(0, 0.3, n)]
    A = rng.normal(size=(n, 3, 3))
    Q = A @ A.transpose(0, 2, 1) * 0.01
    grid = np.arange(n + 1.0)
    cuts = np.array([4.0, 11.0, 30.0])
    off = np.array([3.78, 0.5, 0.0])
    out = merge_steps(grid, d, Q, cuts, offset=off)
    start = 0
    for k, end in enumerate([4, 11, 30]):
        X, P = np.zeros(3), np.zeros((3, 3))
        for j in range(start, end):
            Ja, Jb = compose_jac(X, d[j])
            X = compose(X, d[j])
            P = Ja @ P @ Ja.T + Jb @ Q[j] @ Jb.T
        Jc = conjugate_jac(X, off)
        assert np.allclose(out[k].delta, conjugate(X, off), atol=1e-12)
        assert np.allclose(out[k].cov, Jc @ P @ Jc.T, atol=1e-12)
        assert out[k].t == float(end)
        start = end


def test_hold_grid_and_fill_cuts():
    ts = np.array([0.0, 1.0, 2.0, 3.0])
    grid, idx = hold_grid(ts, np.array([1.5, 2.0]), 0.5, 3.0)
    assert np.allclose(grid, [0.5, 1.0, 1.5, 2.0, 3.0])
    assert list(idx) == [0, 1, 1, 2]
    cuts = fill_cuts(np.array([0.2]), 0.0, 3.0, 1.0)
    assert cuts[-1] == 3.0 and np.all(np.diff(np.r_[0.0, cuts]) <= 1.0 + 1e-12)


def test_dead_reckoning_reversing_keeps_sign():
    from slamnav.types import Odom
    t, p = dead_reckoning(np.zeros(3), [Odom(1.0, np.array([-1.0, 0.0, 0.0]))])
    assert np.allclose(p[-1], [-1.0, 0.0, 0.0])


def test_reject_jumps_drops_a_jump_and_keeps_track():
    t = np.arange(20.0)
    xy = np.c_[t * 2.0, np.zeros(20)]
    xy[7] += [100.0, 40.0]           # one jump
    keep = reject_jumps(t, xy, t, t * 2.0)
    assert not keep[7] and keep.sum() == 19


def test_fit_heading_recovers_rotation():
    th = 0.7
    s = np.linspace(0, 40, 81)
    dr = np.c_[s, 0.02 * s ** 2 / 10]                   # a gentle curve at heading 0
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    g0 = np.array([5.0, -3.0])
    gps = g0 + dr @ R.T
    assert abs(fit_heading(gps, s, g0, s, dr) - th) < 1e-9
