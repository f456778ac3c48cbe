"""Turn-scale state (``turn_scale_std``): the deferred prediction against dense EKF
algebra, the bookkeeping (augment, grow, remove, copy, both kernel backends, with and
without the range bias), and the estimate's consistency over many seeds against χ²
bounds."""

import math

import numpy as np
import pytest
from scipy import stats

from kernel_refs import NB
from slam_refs import circling_drive, correlated_filter, observe
from slamnav.config.slam import SlamSettings
from slamnav.geometry import wrap_angle
from slamnav.geometry.numdiff import numerical_jacobian
from slamnav.models.motion import odometry_step
from slamnav.slam import EkfSlam
from slamnav.types import Odom

needs_nb = pytest.mark.skipif(NB is None, reason="numba not installed")


def _g(x, d, e):
    """x_r ⊕ (dx, dy, (1 + e) dθ): the motion model with the turn scale."""
    c, s = math.cos(x[2]), math.sin(x[2])
    return np.array([x[0] + c * d[0] - s * d[1], x[1] + s * d[0] + c * d[1],
                     x[2] + (1 + e) * d[2]])


def test_motion_jacobian_in_e_matches_finite_differences():
    rng = np.random.default_rng(0)
    for _ in range(20):
        x, d, e = rng.normal(size=3), rng.normal(0, 0.3, 3), rng.normal(0, 0.1)
        J = numerical_jacobian(lambda u: _g(u[:3], d, u[3]), np.r_[x, e], angle_out=[2])
        x0, x1, x2, ua, ub, _, _ = odometry_step(*x, d[0], d[1], (1 + e) * d[2])
        G = np.eye(3)
        G[0, 2], G[1, 2] = ua, ub
        assert np.allclose(J, np.c_[G, [0.0, 0.0, d[2]]], atol=1e-7)
        assert np.allclose([x0, x1, x2], _g(x, d, e))


def _filter(rng, sb=0.0, n=6, kernels="numpy", fej=False, walk=0.02, split=False):
    """A filter with n landmarks, a turn-scale state (and a range bias with sb > 0)
    correlated with everything."""
    return correlated_filter(rng, n, turn_scale_std=0.1, turn_scale_walk=walk,
                             turn_scale_split=split, range_bias_std_m=sb, kernels=kernels,
                             fej=fej)


def _rot(th):
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize("sb,split", [(0.0, False), (0.3, False), (0.0, True),
                                      (0.3, True)])
def test_deferred_predictions_equal_dense_ekf_algebra(sb, split):
    """Several predictions (the cross block deferred), then a flush: x and the whole P
    equal F P Fᵀ + Q step by step over [pose, map, (b), e] (split: e_left, e_right,
    each taking the increments that turn its way)."""
    rng = np.random.default_rng(3)
    e = _filter(rng, sb=sb, split=split)
    N, je, ns = e._N, e._je, 1 + split
    assert je == N - ns
    if split:
        assert abs(e._P[je, je + 1]) > 1e-6     # the two scales correlated already
    x, P = e._x[:N].copy(), e._P[:N, :N].copy()
    t = e.t
    for k in range(7):
        d = rng.normal([0.2, 0.0, 0.0], [0.1, 0.05, 0.4])
        jk = je + (1 if split and d[2] < 0 else 0)
        Pd = np.diag(rng.uniform(1e-4, 1e-2, 3))
        t += 0.7
        F = np.eye(N)
        _, _, _, ua, ub, _, _ = odometry_step(*x[:3], d[0], d[1], (1 + x[jk]) * d[2])
        F[0, 2], F[1, 2], F[2, jk] = ua, ub, d[2]
        Gd = _rot(x[2])
        Q = np.zeros((N, N))
        Q[:3, :3] = Gd @ Pd @ Gd.T
        Q[je:, je:] = 0.02 ** 2 * 0.7 * np.eye(ns)
        x[:3] = _g(x[:3], d, x[jk])
        P = F @ P @ F.T + Q
        e.predict(Odom(t, d, Pd))
        # P_r and P_r,e are exact after every prediction, without a flush
        assert np.allclose(e.pose_cov, P[:3, :3], atol=1e-12)
        assert np.allclose(e._P[:3, je:N], P[:3, je:], atol=1e-12)
    e._flush()
    e._mirror()
    assert np.allclose(e._x[:N], x, atol=1e-12)
    assert np.allclose(e._P[:N, :N], P, atol=1e-12)


def test_update_moves_the_scale_through_its_correlation():
    """After a turn, a sighting corrects e by the dense gain P Hᵀ S⁻¹ (H has no e
    column: e moves only through Cov(e, pose))."""
    from slamnav.models.range_bearing import h, h_jac
    rng = np.random.default_rng(4)
    e = _filter(rng)
    e.predict(Odom(e.t + 1.0, np.array([0.0, 0.0, 1.0]), np.diag([1e-4, 1e-4, 1e-4])))
    e._flush()
    e._mirror()
    N, je = e._N, e._je
    x, P = e._x[:N].copy(), e._P[:N, :N].copy()
    assert abs(P[2, je]) > 1e-4                 # the turn made heading and e correlated
    H = np.zeros((2, N))
    zp = h(x[:3], x[5:7])
    H[:, :3], H[:, 5:7] = h_jac(x[:3], x[5:7])
    z = zp + np.array([0.05, 0.03])
    S = H @ P @ H.T + e.R
    K = P @ H.T @ np.linalg.inv(S)
    nu = z - zp
    # poison the lower triangle: predict, flush and update read the upper one only
    e.predict(Odom(e.t, np.zeros(3), np.zeros((3, 3))))        # a no-op increment
    il = np.tril_indices(N, -1)
    keep = (il[0] < 3) & (il[1] < 3)
    e._P[il[0][~keep], il[1][~keep]] = 1e6
    e._lower_ok = False
    e.update(e.t, z[None], [1])
    e._mirror()
    assert np.allclose(e._x[:N], x + K @ nu, atol=1e-12)
    assert np.allclose(e._P[:N, :N], P - K @ S @ K.T, atol=1e-12)
    assert e.turn_scale[0] != 1.0 + x[je]


def test_augment_carries_the_scale_behind_the_new_landmark():
    rng = np.random.default_rng(7)
    for sb in (0.0, 0.3):
        e = _filter(rng, sb=sb)
        N0, x0, P0 = e._N, e._x[:e._N].copy(), e._P[:e._N, :e._N].copy()
        e.update(e.t, np.array([[3.0, 0.4]]), [99])
        assert e._N == N0 + 2 and e._je == N0 + 1
        e._mirror()
        P, je, slot = e._P, e._je, 3 + 2 * (e.n_landmarks - 1)
        # the old block, the trailing states included, is unchanged (moved behind)
        idx = np.r_[np.arange(slot), np.arange(slot + 2, N0 + 2)]
        assert np.allclose(P[np.ix_(idx, idx)], P0, atol=1e-15)
        assert np.array_equal(e._x[idx], x0)
        # Cov(m, e) = G_x P_re (+ G_b P_be): the Jacobian propagation of the rest
        rows = P[slot:slot + 2, :N0 + 2]
        Jrow = rows[:, idx] @ np.linalg.pinv(P0)            # = [G_x, 0.., (G_b), 0]
        assert np.allclose(Jrow @ P0[:, -1], P[slot:slot + 2, je], atol=1e-9)
        assert np.linalg.eigvalsh(P[:e._N, :e._N]).min() > 0


def test_grow_remove_and_copy_keep_the_scale():
    rng = np.random.default_rng(11)
    e = EkfSlam(SlamSettings(association="known", turn_scale_std=0.1, range_bias_std_m=0.2,
                             initial_capacity=1))
    for t in range(6):          # buffers grow 1 → 2 → 4 → 8 landmarks
        e.predict(Odom(t + 0.5, np.array([0.2, 0.0, 0.3]), np.diag([1e-3, 1e-3, 1e-4])))
        e.update(t + 0.5, np.column_stack([rng.uniform(1, 5, 2), rng.uniform(-1, 1, 2)]),
                 [t, t + 1])
    ts, rbias = e.turn_scale, e.range_bias
    assert e.copy().turn_scale == ts
    e._flush()
    e._mirror()
    full = e._P[:e._N, :e._N].copy()
    assert np.allclose(full, full.T) and np.linalg.eigvalsh(full).min() > 0
    e.remove_landmarks([2, 5])
    assert e.turn_scale == ts and e.range_bias == rbias
    e._mirror()
    M = full.shape[0]
    keep = ([0, 1, 2] + [3 + 2 * s + i for s in (0, 1, 3, 4, 6) for i in (0, 1)]
            + [M - 2, M - 1])
    assert np.allclose(e._P[:e._N, :e._N], full[np.ix_(keep, keep)])
    assert e.cov.shape == (13, 13)              # public: pose and map


def test_a_copy_shares_no_deferred_state():
    """The bank copies filters between predictions: a copy's deferred turn-scale
    column must not move with the original (a shared accumulator made P indefinite
    on a simulated recording, then a math domain error)."""
    a, b = _filter(np.random.default_rng(8)), _filter(np.random.default_rng(8))
    for e in (a, b):
        e.predict(Odom(e.t + 0.5, np.array([0.2, 0.0, 0.3]), np.diag([1e-3, 1e-3, 1e-3])))
    c = a.copy()
    a.predict(Odom(a.t + 0.5, np.array([0.1, 0.1, -0.5]), np.diag([1e-3, 1e-3, 1e-3])))
    for e in (b, c):
        e.predict(Odom(e.t + 0.5, np.array([0.3, 0.0, 0.2]), np.diag([1e-3, 1e-3, 1e-3])))
        e._flush()
        e._mirror()
    assert np.array_equal(b._P[:b._N, :b._N], c._P[:c._N, :c._N])
    assert np.linalg.eigvalsh(c._P[:c._N, :c._N]).min() > 0


@needs_nb
def test_numba_and_numpy_backends_agree_with_the_scale():
    out = []
    for kern in ("numpy", "numba"):
        e = _filter(np.random.default_rng(5), sb=0.3, kernels=kern, fej=True)
        out.append((e._x[:e._N].copy(), e._P[:e._N, :e._N].copy()))
    assert np.allclose(out[0][0], out[1][0], atol=1e-12)
    assert np.allclose(out[0][1], out[1][1], atol=1e-12)


def _drive(seed, std, k_true=1.15, steps=400, fej=False, walk=0.0, **kw):
    """A robot circling among 20 landmarks whose odometry under-reports its turns:
    it turns k_true × the logged dθ."""
    rng = np.random.default_rng(seed)
    L = rng.uniform(-8, 8, (20, 2))
    s = SlamSettings(association=kw.pop("association", "known"), sigma_range_m=0.1,
                     sigma_bearing_rad=0.02, kernels="numpy", turn_scale_std=std,
                     turn_scale_walk=walk, fej=fej, **kw)
    # the filter's model exactly: x ⊕ (dx + w_x, dy + w_y, k_true dθ + w_θ)
    return circling_drive(rng, EkfSlam(s), L, steps, lambda x, d, w: _g(
        x, d + w + [0.0, 0.0, (k_true - 1.0) * d[2]], 0.0))


def test_scale_and_pose_are_consistent_over_seeds():
    """Over 40 seeds (prior σ 0.2 around the logged scale, the truth 1.15): the
    scale's normalised error sums inside its χ² 99 % band (measured 32.8 in
    [20.7, 66.8]) and the pose NEES inside the 99.9 % one (157.6; the plain EKF's own
    linearisation: 3.3 per pose on this drive with a right scale and no state); without
    the state the same data give a pose NEES far out (the test can fail)."""
    seeds = range(40)
    n = len(seeds)
    ns, npose = [], []
    for sd in seeds:
        e, err = _drive(sd, 0.2)
        k, sk = e.turn_scale
        ns.append((k - 1.15) ** 2 / sk ** 2)
        npose.append(err @ np.linalg.solve(e.pose_cov, err))
        assert sk < 0.05
    assert stats.chi2.ppf(0.005, n) < sum(ns) < stats.chi2.ppf(0.995, n)
    lo3, hi3 = stats.chi2.ppf([0.0005, 0.9995], 3 * n)
    assert lo3 < sum(npose) < hi3
    off = [err @ np.linalg.solve(e.pose_cov, err)
           for e, err in (_drive(sd, 0.0) for sd in seeds)]
    assert sum(off) > hi3


@pytest.mark.parametrize("kw", [{"fej": True}, {"joseph": True}, {"update": "sequential"},
                                {"association": "jcbb"}, {"walk": 0.01},
                                {"association": "jcbb", "confirm_after": 2,
                                 "provisional_update": "consider", "tentative_after": 2}])
def test_every_update_form_estimates_the_scale(kw):
    e, _ = _drive(4, 0.2, **kw)
    k, sk = e.turn_scale
    assert e.counts["updates_skipped"] == 0
    # a walk of 0.01/√s keeps σ near 0.06 over this 40-s drive
    assert abs(k - 1.15) < 4 * sk and sk < (0.08 if "walk" in kw else 0.05)


def test_the_bank_estimates_the_scale():
    from slamnav.slam.hypotheses import HypothesisBank
    rng = np.random.default_rng(2)
    L = rng.uniform(-8, 8, (20, 2))
    bank = HypothesisBank(EkfSlam(SlamSettings(association="jcbb", sigma_range_m=0.1,
                                               sigma_bearing_rad=0.02, turn_scale_std=0.2,
                                               hypotheses=4)))
    x = np.zeros(3)
    for k in range(300):
        d = np.array([0.1, 0.0, 0.03])
        x = _g(x, d, 0.15)
        bank.predict(Odom(k * 0.1, d, np.diag([1e-4, 2.5e-5, 1e-4])))
        dx = L - x[:2]
        r = np.hypot(dx[:, 0], dx[:, 1])
        vis = r < 6
        bank.update(k * 0.1, np.c_[r[vis], wrap_angle(
            np.arctan2(dx[vis, 1], dx[vis, 0]) - x[2])])
    k, sk = bank.best.turn_scale
    assert abs(k - 1.15) < 4 * sk and sk < 0.05


def _circle(seed, steps, dtheta, k_of, **kw):
    """Known ids among 20 landmarks; the increment k's dθ is ``dtheta(k)``, the robot
    turns ``k_of(k, dθ)`` × it. Returns the filter."""
    rng = np.random.default_rng(seed)
    L = rng.uniform(-8, 8, (20, 2))
    e = EkfSlam(SlamSettings(association="known", sigma_range_m=0.1,
                             sigma_bearing_rad=0.02, turn_scale_std=0.2, **kw))
    x = np.zeros(3)
    for k in range(steps):
        d = np.array([0.1, 0.0, dtheta(k)])
        x = _g(x, d, k_of(k, d[2]) - 1.0)
        e.predict(Odom(k * 0.1, d, np.diag([1e-4, 2.5e-5, 1e-5])))
        vis = np.flatnonzero(np.hypot(*(L - x[:2]).T) < 6)
        e.update(k * 0.1, observe(rng, L, x, vis), ids=vis.tolist())
    return e


def test_the_walk_lets_a_changed_scale_be_followed():
    """The scale jumps from 1.15 to 0.9 halfway: with a walk the filter follows it,
    without one its σ has shrunk and it lags (the test can fail)."""
    def run(walk):
        return _circle(9, 1200, lambda k: 0.03, lambda k, dth: 1.15 if k < 600 else 0.9,
                       turn_scale_walk=walk).turn_scale
    k_walk, s_walk = run(0.01)
    k_const, _ = run(0.0)
    assert abs(k_walk - 0.9) < 3 * s_walk
    assert abs(k_const - 0.9) > abs(k_walk - 0.9) + 0.02


def test_split_scales_follow_each_direction():
    """Left turns at 1.15 × the logged dθ, right turns at 0.9 ×: the split state
    finds both (within 3σ), one scale cannot (it lands in between)."""
    def run(split):
        return _circle(12, 800, lambda k: 0.06 * math.sin(k / 30.0),
                       lambda k, dth: 1.15 if dth > 0 else 0.9, turn_scale_split=split)
    e = run(True)
    (kl, sl), (kr, sr) = e.turn_scales
    assert abs(kl - 1.15) < 3 * sl and abs(kr - 0.9) < 3 * sr and max(sl, sr) < 0.02
    assert e.turn_scale == (kl, sl)
    k1, s1 = run(False).turn_scale
    assert 0.95 < k1 < 1.1 and s1 < 0.02


def test_the_walk_starts_at_the_first_prediction():
    """A log whose clock starts at a Unix time: the walk adds q²·dt from the first
    prediction on, not q²·t."""
    e = EkfSlam(SlamSettings(association="known", turn_scale_std=0.1, turn_scale_walk=0.01))
    for k in range(3):
        e.predict(Odom(1.7e9 + k, np.array([0.1, 0.0, 0.1]), np.diag([1e-4] * 3)))
    assert e.turn_scale[1] ** 2 == pytest.approx(0.1 ** 2 + 2 * 0.01 ** 2)


def test_off_has_no_scale_state_and_bad_values_are_refused():
    e, _ = _drive(1, 0.0, steps=20)
    assert e.turn_scale is None and e._N == e.dim
    for key in ("turn_scale_std", "turn_scale_walk"):
        for bad in (-0.1, math.inf, math.nan, 1.5):
            with pytest.raises(ValueError, match=key):
                SlamSettings(**{key: bad})


def _turn_log(k_true=1.1, steps=300):
    from slamnav.types import Obs
    rng = np.random.default_rng(0)
    recs, x = [], np.zeros(3)
    L = rng.uniform(-8, 8, (15, 2))
    for k in range(steps):
        d = np.array([0.1, 0.0, 0.03])
        x = _g(x, d, k_true - 1.0)
        recs.append(Odom(k * 0.1 + 0.05, d, np.diag([1e-4, 2.5e-5, 1e-4])))
        dx = L - x[:2]
        r = np.hypot(dx[:, 0], dx[:, 1])
        for j in np.flatnonzero(r < 6):
            recs.append(Obs(k * 0.1 + 0.05, float(r[j] + rng.normal(0, 0.05)),
                            float(wrap_angle(math.atan2(dx[j, 1], dx[j, 0]) - x[2])), int(j)))
    return recs


def test_summary_records_the_estimate():
    from slamnav.slam.run import run_slam
    run = run_slam(_turn_log(), SlamSettings(association="known", turn_scale_std=0.2,
                                             turn_scale_walk=0.001, sigma_range_m=0.05,
                                             sigma_bearing_rad=0.01))
    est = run.summary["turn_scale"]
    assert abs(est["estimate"] - 1.1) < 0.01 and 0 < est["std"] < 0.03
    assert est["prior_std"] == 0.2 and est["walk_per_sqrt_s"] == 0.001


@pytest.mark.parametrize("line,key", [("turn_scale_std = -0.1", "turn_scale_std"),
                                      ("turn_scale_walk = nan", "turn_scale_walk"),
                                      ("turn_scale_split = 3", "turn_scale_split")])
def test_cli_refuses_bad_values_with_one_line(tmp_path, capsys, line, key):
    from slam_refs import slam_with_config
    rc, err, summ = slam_with_config(tmp_path, _turn_log(steps=5), line + "\n", capsys)
    assert rc == 2 and len(err) == 1 and key in err[0]
    assert summ is None


def test_cli_writes_the_estimate(tmp_path):
    from slam_refs import slam_with_config
    rc, _, summ = slam_with_config(tmp_path, _turn_log(),
                                   "turn_scale_std = 0.2\nturn_scale_split = true\n")
    assert rc == 0
    est = summ["turn_scale"]
    assert abs(est["estimate"] - 1.1) < 4 * est["std"] and est["std"] < 0.03
    assert set(est["per_direction"]) == {"left", "right"}
    assert est["per_direction"]["left"]["estimate"] == est["estimate"]
