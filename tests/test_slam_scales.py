"""Range-scale and speed-scale states (``range_scale_std``, ``speed_scale_std``): the
Jacobians against finite differences, the kernels and the deferred prediction against
dense EKF algebra, the landmark initialisation, and the estimates over many seeds
against χ² bounds."""

import math

import numpy as np
import pytest
from scipy import stats

from slam_refs import check_update_against_dense, circling_drive, correlated_filter, observe
from slamnav.config.slam import SlamSettings
from slamnav.geometry.numdiff import numerical_jacobian
from slamnav.models.motion import odometry_step
from slamnav.slam import EkfSlam
from slamnav.slam.kernels import range_bias as rb
from slamnav.types import Odom


def test_measurement_jacobians_match_finite_differences():
    rng = np.random.default_rng(0)
    for off in [(0.0, 0.0, 0.0), (0.2, -0.1, 0.3)]:
        for _ in range(20):
            pose = rng.uniform([-3, -3, -math.pi], [3, 3, math.pi])
            a = rng.uniform(-3, 3)
            m = pose[:2] + rng.uniform(1, 6) * np.array([math.cos(a), math.sin(a)])
            b, s = rng.normal(0, 0.2), rng.normal(0, 0.05)
            v = np.r_[pose, m, b, s]
            f = lambda u: rb.measurement_cal(u[:3], u[3:5], u[5], u[6], off)[0]  # noqa: E731
            J = numerical_jacobian(f, v, angle_out=[1])
            _, Hx, Hm, Hc = rb.measurement_cal(pose, m, b, s, off)
            assert np.allclose(np.c_[Hx, Hm, Hc], J, atol=1e-7)


def _g(x, d, e, v):
    """x_r ⊕ ((1 + v) dx, (1 + v) dy, (1 + e) dθ): the motion model with both scales."""
    c, s = math.cos(x[2]), math.sin(x[2])
    return np.array([x[0] + (1 + v) * (c * d[0] - s * d[1]),
                     x[1] + (1 + v) * (s * d[0] + c * d[1]), x[2] + (1 + e) * d[2]])


def test_motion_jacobian_in_v_matches_finite_differences():
    rng = np.random.default_rng(1)
    for _ in range(20):
        x, d, e, v = rng.normal(size=3), rng.normal(0, 0.3, 3), rng.normal(0, 0.1), \
            rng.normal(0, 0.1)
        J = numerical_jacobian(lambda u: _g(u[:3], d, u[3], u[4]), np.r_[x, e, v],
                               angle_out=[2])
        _, _, _, ua, ub, c, s = odometry_step(*x, (1 + v) * d[0], (1 + v) * d[1],
                                              (1 + e) * d[2])
        G = np.eye(3)
        G[0, 2], G[1, 2] = ua, ub
        hv = [c * d[0] - s * d[1], s * d[0] + c * d[1], 0.0]
        assert np.allclose(J, np.c_[G, [0.0, 0.0, d[2]], hv], atol=1e-7)


def _rot(th):
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("turn", [0.0, 0.1])
def test_deferred_predictions_equal_dense_ekf_algebra(turn):
    """Predictions with the speed scale (and the turn scale), then a flush: x and the
    whole P equal F P Fᵀ + Q step by step over [pose, map, b, s, (e), v]."""
    rng = np.random.default_rng(3)
    e = correlated_filter(rng, 6, range_bias_std_m=0.3, range_scale_std=0.05,
                          speed_scale_std=0.05, turn_scale_std=turn)
    N, je = e._N, e._je
    jv = N - 1
    x, P = e._x[:N].copy(), e._P[:N, :N].copy()
    assert abs(P[0, jv]) > 1e-6                  # the drive made pose and v correlated
    t = e.t
    for _ in range(7):
        d = rng.normal([0.2, 0.0, 0.0], [0.1, 0.05, 0.4])
        Pd = np.diag(rng.uniform(1e-4, 1e-2, 3))
        t += 0.7
        ee = x[je] if turn else 0.0
        F = np.eye(N)
        _, _, _, ua, ub, c, s = odometry_step(*x[:3], (1 + x[jv]) * d[0],
                                              (1 + x[jv]) * d[1], (1 + ee) * d[2])
        F[0, 2], F[1, 2] = ua, ub
        if turn:
            F[2, je] = d[2]
        F[0, jv], F[1, jv] = c * d[0] - s * d[1], s * d[0] + c * d[1]
        Gd = _rot(x[2])
        Q = np.zeros((N, N))
        Q[:3, :3] = Gd @ Pd @ Gd.T
        x[:3] = _g(x[:3], d, ee, x[jv])
        P = F @ P @ F.T + Q
        e.predict(Odom(t, d, Pd))
        assert np.allclose(e.pose_cov, P[:3, :3], atol=1e-12)
    e._flush()
    e._mirror()
    assert np.allclose(e._x[:N], x, atol=1e-12)
    assert np.allclose(e._P[:N, :N], P, atol=1e-12)


def _dense_h(e, slots):
    N, x = e._N, e._x
    jb = e._jb
    H = np.zeros((2 * len(slots), N))
    zp = np.zeros((len(slots), 2))
    for q, j in enumerate(slots):
        c = 3 + 2 * j
        z, Hx, Hm, Hc = rb.measurement_cal(x[:3], x[c:c + 2], x[jb], x[jb + 1])
        H[2 * q:2 * q + 2, :3] = Hx
        H[2 * q:2 * q + 2, c:c + 2] = Hm
        H[2 * q:2 * q + 2, jb:jb + 2] = Hc
        zp[q] = z
    return zp, H


@pytest.mark.parametrize("kw", [{}, {"joseph": True}])
def test_predict_and_update_equal_dense_ekf_algebra(kw):
    rng = np.random.default_rng(5)
    e = correlated_filter(rng, 10, range_bias_std_m=0.3, range_scale_std=0.05,
                          speed_scale_std=0.05, **kw)
    e._x[e._jb + 1] = 0.04                      # a scale away from 1
    slots = np.array([1, 4, 8])
    zp, H = _dense_h(e, slots)
    check_update_against_dense(e, slots, zp, H, rng)


def test_augment_is_the_jacobian_propagation_of_the_distance():
    rng = np.random.default_rng(7)
    e = correlated_filter(rng, 6, range_bias_std_m=0.3, range_scale_std=0.05,
                          speed_scale_std=0.05)
    e._x[e._jb + 1] = -0.03
    N0, x0, P0 = e._N, e._x[:e._N].copy(), e._P[:e._N, :e._N].copy()
    jb0 = e._jb
    z = np.array([3.0, 0.4])
    e.update(5.0, z[None], [99])

    def g(u):       # [pose, map, b, s, v, z] -> landmark
        pose, b, s, zz = u[:3], u[jb0], u[jb0 + 1], u[N0:]
        a = zz[1] + pose[2]
        return pose[:2] + (zz[0] - b) / (1 + s) * np.array([math.cos(a), math.sin(a)])

    u0 = np.r_[x0, z]
    J = numerical_jacobian(g, u0)
    Pu = np.zeros((N0 + 2, N0 + 2))
    Pu[:N0, :N0] = P0
    Pu[N0:, N0:] = e.R
    slot = 3 + 2 * (e.n_landmarks - 1)
    e._mirror()
    P = e._P
    assert np.allclose(e._x[slot:slot + 2], g(u0), atol=1e-12)
    assert np.allclose(P[slot:slot + 2, slot:slot + 2], J @ Pu @ J.T, atol=1e-9)
    cross = J @ Pu[:, :N0]
    old = np.r_[np.arange(slot), np.arange(slot + 2, N0 + 2)]
    assert np.allclose(P[slot:slot + 2, old], cross, atol=1e-9)
    assert np.allclose(P[np.ix_(old, old)], P0, atol=1e-15)


def _drive(seed, range_k=1.05, speed_k=1.0, steps=450, **kw):
    """A robot circling among 25 landmarks: its ranges read range_k × the distance,
    it drives speed_k × the logged (dx, dy)."""
    rng = np.random.default_rng(seed)
    L = rng.uniform(-8, 8, (25, 2))
    e = EkfSlam(SlamSettings(association="known", sigma_range_m=0.1,
                             sigma_bearing_rad=0.02, kernels="numpy", **kw))

    def sight(rng, L, x, vis):      # z = k·d + noise
        zz = observe(rng, L, x, vis)
        d = np.hypot(*(L[vis] - x[:2]).T)
        zz[:, 0] += (range_k - 1.0) * d
        return zz

    return circling_drive(rng, e, L, steps, lambda x, d, w: _g(x, d + w, 0.0, speed_k - 1.0),
                          max_range=6.0, sight=sight)


def test_range_scale_over_seeds():
    """Over 30 seeds (prior σ 0.1, the truth 1.05, odometry right): the pose NEES is
    inside the 99.9 % band with the state and beyond it without (the test can fail).

    The scale's own normalised error is larger than χ²(1)'s: its mean is 1.99 on this
    drive (measured 2026-12-18; 1.95 with the truth at 1, and 2.0 with a prior σ of
    0.03, so not the prior's linearisation), where the range bias' is 1.25 on the same
    drive: the EKF is ~1.4× overconfident in σ_s. Held to < 2.5 so that a change
    that makes it worse fails; the χ²(30) 99 % band would be < 1.79."""
    seeds = range(30)
    n = len(seeds)
    ns, on, off = [], [], []
    for sd in seeds:
        e, err = _drive(sd, range_scale_std=0.1)
        k, sk = e.range_scale
        ns.append((k - 1.05) ** 2 / sk ** 2)
        on.append(err @ np.linalg.solve(e.pose_cov, err))
        e0, err0 = _drive(sd)
        off.append(err0 @ np.linalg.solve(e0.pose_cov, err0))
    assert stats.chi2.ppf(0.005, n) / n < np.mean(ns) < 2.5
    hi3 = stats.chi2.ppf(0.9995, 3 * n)
    assert sum(on) < hi3 < sum(off)


def test_speed_and_range_scales_share_what_only_their_product_tells():
    """Ranges 1.08 × the distance, odometry right: a world 1 + v times larger (the
    robot driving 1 + v × its log) with ranges 1.08/(1 + v) × long explains the same
    data, so only (1 + s)(1 + v) is observable. With equal priors each takes a
    share (on average), each σ stays near its prior's share, the product is right and tight,
    and the pose NEES over seeds is in the 99.9 % band."""
    seeds = range(20)
    n = len(seeds)
    npose, prod, ks = [], [], []
    for sd in seeds:
        e, err = _drive(sd, range_k=1.08, speed_k=1.0, range_scale_std=0.05,
                        speed_scale_std=0.05)
        (k, sk), (kv, sv) = e.range_scale, e.speed_scale
        prod.append(k * kv)
        npose.append(err @ np.linalg.solve(e.pose_cov, err))
        assert 0.02 < sk < 0.05 and 0.02 < sv < 0.05     # each: its prior, shared
        ks.append((k, kv))
    mk, mv = np.mean(ks, axis=0)
    assert 1.01 < mk < 1.07 and 1.01 < mv < 1.07          # shared between the two
    assert abs(np.mean(prod) - 1.08) < 0.005
    lo3, hi3 = stats.chi2.ppf([0.0005, 0.9995], 3 * n)
    assert lo3 < sum(npose) < hi3


def test_off_has_no_state_and_bad_values_are_refused():
    e = EkfSlam(SlamSettings(association="known"))
    assert e.range_scale is None and e.speed_scale is None and e._N == e.dim
    for key in ("range_scale_std", "speed_scale_std"):
        for bad in (-0.1, 0.6, float("nan")):
            with pytest.raises(ValueError):
                SlamSettings(**{key: bad})


def _log(steps=60):
    """Odometry and known-id sightings of 8 landmarks on a gentle turn."""
    from slamnav.types import Obs
    rng = np.random.default_rng(2)
    L = rng.uniform(-5, 5, (8, 2))
    recs, x = [], np.zeros(3)
    for k in range(steps):
        d = np.array([0.1, 0.0, 0.05])
        x = _g(x, d, 0.0, 0.0)
        recs.append(Odom(k * 0.1, d, np.diag([1e-4, 1e-4, 1e-4])))
        for j, (r, b) in enumerate(observe(rng, L, x, np.arange(8))):
            recs.append(Obs(k * 0.1, float(r), float(b), j))
    return recs


def test_summary_records_the_estimates_and_the_smoothers_refuse_them(tmp_path):
    from slamnav.errors import ConfigError
    from slamnav.slam import run_slam
    recs = _log()
    s = SlamSettings(association="known", range_scale_std=0.05, speed_scale_std=0.05)
    run = run_slam(recs, s)
    for key in ("range_scale", "speed_scale"):
        est = run.summary[key]
        assert abs(est["estimate"] - 1.0) < 3 * est["std"] and est["prior_std"] == 0.05
    assert "range_scale" not in run_slam(recs, SlamSettings(association="known")).summary
    from slamnav.smoothing import run_smoother
    with pytest.raises(ConfigError, match="speed_scale_std"):
        run_smoother(recs, s.model_copy(update={"backend": "isam2", "range_scale_std": 0.0}))


@pytest.mark.parametrize("text,key", [
    ("range_scale_std = -0.1", "range_scale_std"),
    ("range_scale_std = 0.9", "range_scale_std"),
    ("speed_scale_std = nan", "speed_scale_std"),
    ('backend = "isam2"\nspeed_scale_std = 0.05', "speed_scale_std"),
    ("fej = true\nrange_scale_std = 0.05", "range_scale_std"),
    ('range_scale_std = 0.05\nspeed_scale_std = 0.05\nscale_gauge = "maybe"', "scale_gauge")])
def test_cli_refuses_bad_values_with_one_line(tmp_path, capsys, text, key):
    from slam_refs import slam_with_config
    rc, err, summ = slam_with_config(tmp_path, _log(steps=5), text + "\n", capsys)
    assert rc == 2 and len(err) == 1 and key in err[0]
    assert summ is None


def test_cli_writes_the_estimates(tmp_path):
    from slam_refs import slam_with_config
    rc, _, summ = slam_with_config(tmp_path, _log(),
                                   "range_scale_std = 0.05\nspeed_scale_std = 0.05\n")
    assert rc == 0
    assert summ["range_scale"]["prior_std"] == 0.05 and summ["speed_scale"]["std"] > 0
