"""The scale gauge (``scale_gauge``, :mod:`slamnav.slam.scale_gauge`): with both scale
states only (1 + s)(1 + v) is observable. The orbit is an exact symmetry of the
measurement and motion models, its direction and Jacobian match finite differences,
the split is the priors' optimum, the information along the orbit is the priors', and
over seeds the filter stays consistent where the plain EKF drifts along the orbit."""

import math

import numpy as np
import pytest
from scipy import optimize, stats

from slam_refs import observe
from test_slam_scales import _g
from slamnav.config.slam import SlamSettings
from slamnav.geometry import wrap_angle
from slamnav.geometry.numdiff import numerical_jacobian
from slamnav.slam import EkfSlam
from slamnav.slam import scale_gauge as sg
from slamnav.slam.kernels import range_bias as rb
from slamnav.types import Odom


def _state(rng, n=4):
    """[pose, n landmarks, b, s, e, v] and its index sets."""
    x = np.r_[rng.uniform(-3, 3, 2), rng.uniform(-math.pi, math.pi), rng.uniform(-6, 6, 2 * n),
              rng.normal(0, 0.1), rng.normal(0, 0.05), rng.normal(0, 0.1), rng.normal(0, 0.05)]
    pos = np.r_[0, 3 + 2 * np.arange(n)]
    jb = 3 + 2 * n
    return x, pos, jb, jb + 1, jb + 3


def _case(rng):
    """A random state, its indices, a start p0 and a step β along the orbit."""
    return (*_state(rng), rng.uniform(-2, 2, 2), rng.uniform(-0.1, 0.1))


def test_the_orbit_changes_no_prediction():
    """Every range and bearing, and the motion, are the same along the orbit."""
    rng = np.random.default_rng(0)
    for _ in range(20):
        x, pos, jb, js, jv, p0, beta = _case(rng)
        y, _ = sg.orbit(x, pos, js, jv, p0, beta)
        for p in pos[1:]:
            z0 = rb.measurement_cal(x[:3], x[p:p + 2], x[jb], x[js])[0]
            z1 = rb.measurement_cal(y[:3], y[p:p + 2], y[jb], y[js])[0]
            assert np.allclose(z0, z1, atol=1e-12)
        d = rng.normal(0, 0.3, 3)
        after = np.r_[_g(x[:3], d, x[jv - 1], x[jv]), x[3:]]
        moved, _ = sg.orbit(after, pos, js, jv, p0, beta)
        assert np.allclose(moved[:3], _g(y[:3], d, y[jv - 1], y[jv]), atol=1e-12)
        assert y[jb] == x[jb] and y[2] == x[2] and y[jv - 1] == x[jv - 1]
        assert math.isclose((1 + y[js]) * (1 + y[jv]), (1 + x[js]) * (1 + x[jv]), rel_tol=1e-13)


def test_direction_and_jacobian_match_finite_differences():
    rng = np.random.default_rng(1)
    for _ in range(10):
        x, pos, _, js, jv, p0, beta = _case(rng)
        n = numerical_jacobian(lambda b: sg.orbit(x, pos, js, jv, p0, b[0])[0], np.zeros(1))
        assert np.allclose(n[:, 0], sg.orbit_direction(x, pos, js, jv, p0), atol=1e-7)
        J = numerical_jacobian(lambda u: sg.orbit(u, pos, js, jv, p0, beta)[0], x)
        assert np.allclose(J, np.diag(sg.orbit(x, pos, js, jv, p0, beta)[1]), atol=1e-7)


@pytest.mark.parametrize("s, v, sd_s, sd_v", [(0.08, 0.0, 0.05, 0.05), (-0.03, 0.06, 0.02, 0.05),
                                              (0.2, -0.1, 0.1, 0.03), (0.0, 0.0, 0.05, 0.05)])
def test_the_split_is_the_priors_optimum(s, v, sd_s, sd_v):
    def f(u):       # −2 log of the two priors along the orbit, u = 1 + β
        return ((1 + s) / u - 1) ** 2 / sd_s ** 2 + ((1 + v) * u - 1) ** 2 / sd_v ** 2
    beta, c0 = sg.prior_split(s, v, sd_s, sd_v)
    ref = optimize.minimize_scalar(f, bounds=(0.5, 1.5), method="bounded",
                                   options={"xatol": 1e-12}).x
    assert abs(1 + beta - ref) < 1e-7
    s2, v2 = (1 + s) / (1 + beta) - 1, (1 + v) * (1 + beta) - 1
    # the priors' Gauss-Newton precision along the orbit direction at the optimum
    r = lambda e: np.array([((1 + s2) / (1 + e[0]) - 1) / sd_s,     # noqa: E731
                            ((1 + v2) * (1 + e[0]) - 1) / sd_v])
    Jr = numerical_jacobian(r, np.zeros(1))
    assert math.isclose(c0, float(Jr[:, 0] @ Jr[:, 0]), rel_tol=1e-6)


def test_fix_sets_the_information_along_the_orbit_and_nothing_else_it_sees():
    rng = np.random.default_rng(2)
    x, pos, jb, js, jv = _state(rng)
    N = len(x)
    A = rng.normal(size=(N, N))
    P = A @ A.T * 1e-3 + np.eye(N) * 1e-4
    p0 = np.array([0.5, -0.5])
    z0 = [rb.measurement_cal(x[:3], x[p:p + 2], x[jb], x[js])[0] for p in pos[1:]]
    prod = (1 + x[js]) * (1 + x[jv])
    beta, alpha = sg.fix_scale_gauge(x, P, pos, js, jv, p0, 0.05, 0.05)
    assert alpha > 0
    assert np.allclose(P, P.T) and np.linalg.eigvalsh(P).min() > 0
    n = sg.orbit_direction(x, pos, js, jv, p0)
    _, c0 = sg.prior_split(x[js], x[jv], 0.05, 0.05)
    assert math.isclose(float(n @ np.linalg.solve(P, n)), c0, rel_tol=1e-8)
    assert abs(sg.prior_split(x[js], x[jv], 0.05, 0.05)[0]) < 1e-12   # at the optimum
    assert math.isclose((1 + x[js]) * (1 + x[jv]), prod, rel_tol=1e-13)
    for p, z in zip(pos[1:], z0):
        assert np.allclose(rb.measurement_cal(x[:3], x[p:p + 2], x[jb], x[js])[0], z)
    # a second call finds nothing to give back; a diverged split is left alone
    assert sg.fix_scale_gauge(x, P, pos, js, jv, p0, 0.05, 0.05)[1] == 0.0
    x[js] = -1.5
    assert sg.fix_scale_gauge(x, P.copy(), pos, js, jv, p0, 0.05, 0.05) == (0.0, None)


def _loop(seed, steps, gauge, range_k=1.08):
    """A robot circling (radius 4 m) among 25 landmarks for ``steps`` steps, ranges
    ``range_k`` × the distance, the odometry right, both scale priors 0.05."""
    rng = np.random.default_rng(seed)
    L = rng.uniform([-7, -3], [7, 11], (25, 2))
    e = EkfSlam(SlamSettings(association="known", sigma_range_m=0.1, sigma_bearing_rad=0.02,
                             kernels="numpy", range_scale_std=0.05, speed_scale_std=0.05,
                             scale_gauge=gauge))
    x = np.zeros(3)
    Q = np.diag([1e-4, 2.5e-5, 1e-4])
    d = np.array([0.1, 0.0, 0.025])
    for k in range(steps):
        x = _g(x, d + rng.multivariate_normal(np.zeros(3), Q), 0.0, 0.0)
        e.predict(Odom(k * 0.1, d, Q))
        if k % 3:
            continue
        dx = L - x[:2]
        vis = np.flatnonzero((np.hypot(dx[:, 0], dx[:, 1]) < 6) & (np.abs(wrap_angle(
            np.arctan2(dx[:, 1], dx[:, 0]) - x[2])) < 0.6))
        zz = observe(rng, L, x, vis)
        zz[:, 0] += (range_k - 1.0) * np.hypot(*(L[vis] - x[:2]).T)
        e.update(k * 0.1, zz, ids=vis.tolist())
    err = e.pose - x
    err[2] = wrap_angle(err[2])
    return e, err


def test_over_seeds_the_split_keeps_the_priors_share_of_uncertainty():
    """Six laps (1,500 steps), 6 seeds. Only the product is observable, so no filter
    may know either scale better than the priors' share, σ 0.05/√2 (for equal
    priors). The plain EKF ends below it (it gains information it cannot have:
    measured σ 0.029); with the gauge each σ stays above it, the split is even, the
    product is right and the pose NEES over the seeds is inside its 99.9 % band."""
    seeds = range(6)
    n = len(seeds)
    floor = 0.05 / math.sqrt(2)
    nees = []
    for sd in seeds:
        e, err = _loop(sd, 1500, True)
        (k, sk), (kv, sv) = e.range_scale, e.speed_scale
        assert sk > floor and sv > floor
        assert abs(k - kv) < 1e-9                       # equal priors: an even split
        assert abs(k * kv - 1.08) < 0.01
        nees.append(err @ np.linalg.solve(e.pose_cov, err))
        if sd == 0:
            e0, _ = _loop(sd, 1500, False)
            assert e0.range_scale[1] < floor and e0.speed_scale[1] < floor
    lo3, hi3 = stats.chi2.ppf([0.0005, 0.9995], 3 * n)
    assert lo3 < sum(nees) < hi3
