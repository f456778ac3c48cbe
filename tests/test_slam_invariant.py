"""The right-invariant form (``invariant``): the update's correction against the
group exponential of SE_{1+n}(2), the covariance transport against dense algebra, the
filter's independence of the world frame, both kernel backends, every update form,
and consistency over many seeds against χ² bounds where the standard EKF fails."""

import math

import numpy as np
import pytest
from scipy import linalg, stats

from kernel_refs import NB
from slam_refs import correlated_filter, observe
from slamnav.config.slam import SlamSettings
from slamnav.geometry import wrap_angle
from slamnav.models.motion import odometry_step
from slamnav.slam import EkfSlam
from slamnav.types import Odom

needs_nb = pytest.mark.skipif(NB is None, reason="numba not installed")

_J = np.array([[0.0, -1.0], [1.0, 0.0]])


def _filter(rng, **kw):
    kw.setdefault("kernels", "numpy")
    return correlated_filter(rng, invariant=True, **kw)


def _group(x, n):
    """The SE_{1+n}(2) matrix of pose and map [[R, p, m_1..m_n], [0, I]]."""
    X = np.eye(3 + n)
    c, s = math.cos(x[2]), math.sin(x[2])
    X[:2, :2] = [[c, -s], [s, c]]
    X[:2, 2] = x[:2]
    for i in range(n):
        X[:2, 3 + i] = x[3 + 2 * i:5 + 2 * i]
    return X


def test_the_correction_is_the_group_exponential():
    """x0 + δ (a standard update's correction) becomes exp(ξ) x0 with ξ = T(x0)⁻¹ δ,
    computed here with scipy's matrix exponential of the Lie algebra element."""
    rng = np.random.default_rng(1)
    e = _filter(rng)
    n, N = e._n, e._N
    x0 = e._x[:N].copy()
    for scale in (1e-8, 0.05, 0.6):
        d = rng.normal(0, scale, N)
        e._x[:N] = x0 + d
        e._retract(x0)
        th = d[2]
        A = np.zeros((3 + n, 3 + n))
        A[:2, :2] = th * _J
        A[:2, 2] = d[:2] - th * _J @ x0[:2]
        for i in range(n):
            j = 3 + 2 * i
            A[:2, 3 + i] = d[j:j + 2] - th * _J @ x0[j:j + 2]
        X = linalg.expm(A) @ _group(x0, n)
        want = np.r_[X[:2, 2], x0[2] + th, X[:2, 3:].T.ravel()]
        assert np.allclose(e._x[:N], want, atol=1e-12, rtol=1e-12)
        e._x[:N] = x0


@pytest.mark.parametrize("kernels", ["numpy", pytest.param("numba", marks=needs_nb)])
def test_the_covariance_is_carried_to_the_new_estimate(kernels):
    """P ← M P Mᵀ, M = T(x) T(x0)⁻¹ = I + J(x − x0) e_θᵀ on the positions, from the
    upper triangle alone (the lower one is poisoned first)."""
    rng = np.random.default_rng(2)
    e = _filter(rng, kernels=kernels)
    N = e._N
    x0 = e._x[:N].copy()
    P0 = e._P[:N, :N].copy()
    il = np.tril_indices(N, -1)
    low = il[0] >= 3                                # the robot block stays full
    e._P[il[0][low], il[1][low]] = np.nan
    e._x[:N] = x0 + rng.normal(0, 0.2, N)
    e._retract(x0)
    M = np.eye(N)
    pos = [0] + list(range(3, N, 2))
    for j in pos:
        M[j:j + 2, 2] = _J @ (e._x[j:j + 2] - x0[j:j + 2])
    want = M @ P0 @ M.T
    e._mirror()
    assert np.allclose(e._P[:N, :N], want, atol=1e-12)
    assert np.linalg.eigvalsh(e._P[:N, :N]).min() > 0


def test_a_heading_correction_beyond_90_degrees_is_kept_standard():
    """|Δθ| > 90°: x and P stay as the standard update left them (counted); the
    kernels wrap θ, so such a correction's angle may be off by 2π, and the stress
    test's blind wander ran away on it."""
    e = _filter(np.random.default_rng(5))
    N = e._N
    x0 = e._x[:N].copy()
    for dth, kept in ((2.0, True), (-1.6, True), (1.5, False)):
        e._x[:N] = x0 + 0.3
        e._x[2] = wrap_angle(x0[2] + dth)
        x1, P1 = e._x[:N].copy(), e._P[:N, :N].copy()
        before = e.counts["invariant_standard"]
        e._retract(x0)
        same = np.array_equal(e._x[:N], x1) and np.array_equal(e._P[:N, :N], P1)
        assert same == kept and e.counts["invariant_standard"] == before + kept
        e._x[:N], e._P[:N, :N] = x0, P1


def _run(seed, pose0=(0.0, 0.0, 0.0), steps=60, **kw):
    """A drive past 12 landmarks with known ids, the same relative data whatever the
    world frame ``pose0`` (the robot starts there, the landmarks move with it)."""
    rng = np.random.default_rng(seed)
    L = rng.uniform(-6, 6, (12, 2))
    c, s = math.cos(pose0[2]), math.sin(pose0[2])
    Rw = np.array([[c, -s], [s, c]])
    kw.setdefault("kernels", "numpy")
    e = EkfSlam(SlamSettings(association="known", sigma_range_m=0.1,
                             sigma_bearing_rad=0.02, initial_pose=pose0,
                             initial_pose_std=(0.0, 0.0, 0.3), **kw))
    x = np.zeros(3)
    Q = np.diag([0.02 ** 2, 0.01 ** 2, 0.02 ** 2])
    for k in range(steps):
        d = np.array([0.3, 0.0, 0.08])
        dn = d + rng.multivariate_normal(np.zeros(3), Q)
        x = np.array(odometry_step(*x, *dn)[:3])
        e.predict(Odom(k + 1.0, d, Q))
        rel = L - x[:2]
        vis = np.flatnonzero(np.hypot(rel[:, 0], rel[:, 1]) < 5)
        if vis.size:
            e.update(k + 1.0, observe(rng, L, x, vis), vis.tolist())
    e.truth = x
    return e, Rw


def test_the_estimate_does_not_depend_on_the_world_frame():
    """The same drive told from another start pose gives the same estimate moved
    rigidly, and its covariance rotated: the correction turns the map about the
    origin, and this shows the result does not depend on where that is."""
    pose0 = (4.0, -3.0, 1.1)
    a, _ = _run(0, invariant=True)
    b, Rw = _run(0, pose0=pose0, invariant=True)
    n = a._n
    assert n == b._n and n >= 8
    xa, xb = a.state, b.state
    pa = xa[[0, 1] + list(range(3, 3 + 2 * n))].reshape(-1, 2)
    pb = xb[[0, 1] + list(range(3, 3 + 2 * n))].reshape(-1, 2)
    assert np.allclose(pb, pa @ Rw.T + pose0[:2], atol=1e-8)
    assert abs(wrap_angle(xb[2] - xa[2] - pose0[2])) < 1e-9
    A = np.eye(3 + 2 * n)
    A[:2, :2] = Rw
    for i in range(n):
        A[3 + 2 * i:5 + 2 * i, 3 + 2 * i:5 + 2 * i] = Rw
    assert np.allclose(b.cov, A @ a.cov @ A.T, atol=1e-9)


def test_it_differs_from_the_standard_form():
    """The same data through the standard EKF give another estimate (the test above
    would pass for a form that did nothing)."""
    a, _ = _run(0, invariant=True)
    s, _ = _run(0)
    assert np.abs(a.state - s.state).max() > 1e-4


def test_consistent_over_seeds_where_the_standard_ekf_is_not():
    """Over 40 seeds with the start heading unknown to σ 0.5 rad (150 steps of
    ``heading_unknown_drive``): the invariant filter's final pose NEES, in its own
    error's coordinates, sums inside χ²(120)'s 99.9 % band; the standard EKF's (same
    data) far above it (measured 2026-12-18: 137 and 1432 against the band [75, 178];
    see docs/ekf-internals.md)."""
    from slamnav.experiments.consistency import heading_unknown_drive
    seeds = range(40)
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], 3 * len(seeds))
    inv = sum(heading_unknown_drive(s, 0.5, 150, invariant=True)[1][-1] for s in seeds)
    std = sum(heading_unknown_drive(s, 0.5, 150)[1][-1] for s in seeds)
    assert lo < inv < hi
    assert std > hi


def test_the_invariant_nees_is_the_error_of_the_group():
    """true = exp(ξ) · estimate with P_ξ given: the metric returns ξᵀ P_ξ⁻¹ ξ from the
    x, y, θ covariance T P_ξ Tᵀ, for a heading error of 1 rad too; for a small one it
    is the x, y, θ NEES."""
    from slamnav.metrics import invariant_pose_nees, pose_nees
    rng = np.random.default_rng(0)
    for th in (1e-12, 0.3, 1.0, -2.5):
        est = np.array([3.0, -2.0, 0.4])
        A = rng.normal(size=(3, 3))
        Pxi = A @ A.T + 0.1 * np.eye(3)                 # (ρx, ρy, θ) order
        xi = np.array([0.2, -0.1, th])
        X = linalg.expm(np.array([[0, -th, xi[0]], [th, 0, xi[1]], [0, 0, 0]])) \
            @ _group(est, 0)
        true = np.array([X[0, 2], X[1, 2], wrap_angle(est[2] + th)])
        T = np.eye(3)
        T[:2, 2] = _J @ est[:2]
        v = invariant_pose_nees(est[None], (T @ Pxi @ T.T)[None], true[None])
        assert v[0] == pytest.approx(xi @ np.linalg.solve(Pxi, xi), rel=1e-9)
        if abs(th) < 1e-6:
            _, w = pose_nees([0.0], est[None], (T @ Pxi @ T.T)[None], [0.0], true[None])
            assert w[0] == pytest.approx(v[0], rel=1e-6)


@needs_nb
def test_numba_and_numpy_agree():
    a, _ = _run(3, invariant=True, kernels="numpy")
    b, _ = _run(3, invariant=True, kernels="numba")
    assert np.allclose(a.state, b.state, atol=1e-9)
    assert np.allclose(a.cov, b.cov, atol=1e-9)


@pytest.mark.parametrize("kw", [{"joseph": True}, {"update": "sequential"},
                                {"range_bias_std_m": 0.2},
                                {"turn_scale_std": 0.1, "turn_scale_walk": 0.01}])
def test_every_update_form_runs_and_keeps_p_psd(kw):
    e, _ = _run(5, invariant=True, **kw)
    assert e.counts["updates_skipped"] == 0
    P = e.cov
    assert np.allclose(P, P.T)
    assert np.linalg.eigvalsh(P).min() > -1e-12
    err = e.pose - e.truth
    err[2] = wrap_angle(err[2])
    assert err @ np.linalg.solve(e.pose_cov, err) < stats.chi2.ppf(0.999, 3)


def test_unknown_association_and_the_bank():
    """JCBB with provisional landmarks (the consider update) and a bank of 4."""
    from slamnav.slam.hypotheses import HypothesisBank
    kw = dict(association="jcbb", confirm_after=2, provisional_update="consider",
              tentative_after=2, hypotheses=4)
    rng = np.random.default_rng(4)
    L = rng.uniform(-6, 6, (12, 2))
    bank = HypothesisBank(EkfSlam(SlamSettings(sigma_range_m=0.1, sigma_bearing_rad=0.02,
                                               invariant=True, **kw)))
    x = np.zeros(3)
    Q = np.diag([0.02 ** 2, 0.01 ** 2, 0.02 ** 2])
    for k in range(80):
        d = np.array([0.3, 0.0, 0.08])
        x = np.array(odometry_step(*x, *(d + rng.multivariate_normal(np.zeros(3), Q)))[:3])
        bank.predict(Odom(k + 1.0, d, Q))
        rel = L - x[:2]
        vis = np.flatnonzero(np.hypot(rel[:, 0], rel[:, 1]) < 5)
        if vis.size:
            bank.update(k + 1.0, observe(rng, L, x, vis))
    best = bank.best
    assert best.counts["updates_skipped"] == 0
    assert 10 <= best.n_landmarks <= 13
    assert np.linalg.norm(best.pose[:2] - x[:2]) < 0.3
    assert np.linalg.eigvalsh(best.cov).min() > -1e-12


def _log(steps=30):
    from slamnav.types import Obs
    rng = np.random.default_rng(0)
    recs, x = [], np.zeros(3)
    L = rng.uniform(-6, 6, (10, 2))
    Q = np.diag([1e-4, 2.5e-5, 1e-4])
    for k in range(steps):
        d = np.array([0.2, 0.0, 0.1])
        x = np.array(odometry_step(*x, *d)[:3])
        recs.append(Odom(k * 0.1 + 0.05, d + rng.multivariate_normal(np.zeros(3), Q), Q))
        for j, z in zip(range(len(L)), observe(rng, L, x, np.arange(len(L)))):
            if z[0] < 5:
                recs.append(Obs(k * 0.1 + 0.05, float(z[0]), float(z[1]), int(j)))
    return recs


def test_the_cli_runs_it_and_refuses_it_with_fej(tmp_path, capsys):
    from slam_refs import slam_with_config
    with pytest.raises(ValueError, match="fej"):
        SlamSettings(invariant=True, fej=True)
    rc, _, summ = slam_with_config(tmp_path / "a", _log(), "invariant = true\n")
    assert rc == 0 and summ["settings"]["invariant"] is True
    rc, err, summ = slam_with_config(tmp_path / "b", _log(),
                                     "invariant = true\nfej = true\n", capsys)
    assert rc == 2 and len(err) == 1 and "fej" in err[0] and summ is None
