"""Range-bias state (``range_bias_std_m``): Jacobians, kernels against dense algebra,
the filter's bookkeeping (augment, grow, remove, copy, both kernel backends, Joseph,
sequential, JCBB, the bank), and consistency over many seeds against χ² bounds."""

import math

import numpy as np
import pytest
from scipy import stats

from kernel_refs import NB
from slam_refs import check_update_against_dense, observe
from slamnav.config.slam import SlamSettings
from slamnav.geometry import wrap_angle
from slamnav.geometry.numdiff import numerical_jacobian
from slamnav.slam import EkfSlam
from slamnav.slam.kernels import range_bias as rb
from slamnav.types import Odom

needs_nb = pytest.mark.skipif(NB is None, reason="numba not installed")


def test_measurement_jacobians_match_finite_differences():
    rng = np.random.default_rng(0)
    for off in [(0.0, 0.0, 0.0), (0.2, -0.1, 0.3)]:
        for _ in range(20):
            pose = rng.uniform([-3, -3, -math.pi], [3, 3, math.pi])
            m = pose[:2] + rng.uniform(1, 6) * np.array([math.cos(a := rng.uniform(-3, 3)),
                                                          math.sin(a)])
            b = rng.normal(0, 0.2)
            v = np.r_[pose, m, b]
            f = lambda u: rb.measurement_rb(u[:3], u[3:5], u[5], off)[0]  # noqa: E731
            J = numerical_jacobian(f, v, angle_out=[1])
            _, Hx, Hm, Hb = rb.measurement_rb(pose, m, b, off)
            assert np.allclose(np.c_[Hx, Hm, Hb], J, atol=1e-7)


def _filter(rng, sb=0.3, n=10, kernels="numpy"):
    """A filter with n landmarks and a range bias correlated with everything."""
    e = EkfSlam(SlamSettings(association="known", initial_pose_std=(0.1, 0.1, 0.05),
                             range_bias_std_m=sb, kernels=kernels, sigma_range_m=0.1,
                             sigma_bearing_rad=0.02))
    e.update(0.0, np.column_stack([rng.uniform(1, 6, n), rng.uniform(-2, 2, n)]),
             list(range(n)))
    for t in range(3):
        e.predict(Odom(t + 1.0, np.array([0.3, 0.05, 0.1]), np.diag([0.01, 0.02, 0.003])))
        e.update(t + 1.0, np.column_stack([rng.uniform(1, 6, 3), rng.uniform(-1, 1, 3)]),
                 [0, 4, 7])
    e._flush()
    e._mirror()
    return e


def _dense_h(e, slots):
    """Full H (2k, N) of observations of ``slots``, with the bias column, from
    :func:`measurement_rb` (explicit Jacobians)."""
    N, x = e._N, e._x
    H = np.zeros((2 * len(slots), N))
    zp = np.zeros((len(slots), 2))
    for q, j in enumerate(slots):
        c = 3 + 2 * j
        z, Hx, Hm, Hb = rb.measurement_rb(x[:3], x[c:c + 2], x[e._jb])
        H[2 * q:2 * q + 2, :3] = Hx
        H[2 * q:2 * q + 2, c:c + 2] = Hm
        H[2 * q:2 * q + 2, e._jb] = Hb
        zp[q] = z
    return zp, H


def test_predict_and_update_equal_dense_ekf_algebra():
    rng = np.random.default_rng(3)
    e = _filter(rng)
    slots = np.array([1, 4, 8])
    zp, H = _dense_h(e, slots)
    check_update_against_dense(e, slots, zp, H, rng)


@needs_nb
def test_numba_and_numpy_backends_agree_with_the_bias():
    out = []
    for kern in ("numpy", "numba"):
        e = _filter(np.random.default_rng(5), kernels=kern)
        e._flush()
        e._mirror()
        out.append((e._x[:e._N].copy(), e._P[:e._N, :e._N].copy()))
    assert np.allclose(out[0][0], out[1][0], atol=1e-12)
    assert np.allclose(out[0][1], out[1][1], atol=1e-12)


def test_augment_is_the_jacobian_propagation_of_r_minus_b():
    rng = np.random.default_rng(7)
    e = _filter(rng)
    N0, x0, P0 = e._N, e._x[:e._N].copy(), e._P[:e._N, :e._N].copy()
    z = np.array([3.0, 0.4])
    e.update(5.0, z[None], [99])
    jb = e._jb
    assert jb == N0 + 1 and e._N == N0 + 2

    def g(u):       # [pose, old landmarks, b, z] -> landmark
        pose, b, zz = u[:3], u[N0 - 1], u[N0:]
        a = zz[1] + pose[2]
        return pose[:2] + (zz[0] - b) * np.array([math.cos(a), math.sin(a)])

    u0 = np.r_[x0, z]
    J = numerical_jacobian(g, u0)
    Pu = np.zeros((N0 + 2, N0 + 2))
    Pu[:N0, :N0] = P0
    Pu[N0:, N0:] = e.R
    Pll = J @ Pu @ J.T
    cross = J @ Pu[:, :N0]                               # with every old state
    slot = 3 + 2 * (e.n_landmarks - 1)
    e._mirror()
    P = e._P
    assert np.allclose(e._x[slot:slot + 2], g(u0), atol=1e-12)
    assert np.allclose(P[slot:slot + 2, slot:slot + 2], Pll, atol=1e-9)
    assert np.allclose(P[slot:slot + 2, :slot], cross[:, :slot], atol=1e-9)
    assert np.allclose(P[slot:slot + 2, jb], cross[:, N0 - 1], atol=1e-9)
    # the old block, the bias included, is unchanged (moved behind the landmark)
    idx = np.r_[np.arange(slot), jb]
    assert np.allclose(P[np.ix_(idx, idx)], P0, atol=1e-15)
    assert np.array_equal(e._x[idx], x0)


def test_grow_remove_and_copy_keep_the_bias():
    rng = np.random.default_rng(11)
    e = EkfSlam(SlamSettings(association="known", range_bias_std_m=0.2, initial_capacity=1))
    for t in range(6):          # buffers grow 1 → 2 → 4 → 8 landmarks
        e.predict(Odom(t + 0.5, np.array([0.2, 0.0, 0.05]), np.diag([1e-3, 1e-3, 1e-4])))
        e.update(t + 0.5, np.column_stack([rng.uniform(1, 5, 2), rng.uniform(-1, 1, 2)]),
                 [t, t + 1])
    assert e.n_landmarks == 7
    b, sb = e.range_bias
    c = e.copy()
    assert c.range_bias == (b, sb)
    e._flush()
    e._mirror()
    full = e._P[:e._N, :e._N].copy()
    assert np.allclose(full, full.T) and np.linalg.eigvalsh(full).min() > 0
    e.remove_landmarks([2, 5])
    assert e.n_landmarks == 5 and e.range_bias == (b, sb)
    e._mirror()
    keep = [0, 1, 2] + [3 + 2 * s + i for s in (0, 1, 3, 4, 6) for i in (0, 1)] + [full.shape[0] - 1]
    assert np.allclose(e._P[:e._N, :e._N], full[np.ix_(keep, keep)])
    assert e.cov.shape == (13, 13) and e.state.shape == (13,)     # public: pose and map


def _drive(seed, sb, b_true=0.2, kernels="numpy", steps=300, fej=True, **kw):
    """A robot circling among 20 landmarks whose ranges read b_true too long."""
    rng = np.random.default_rng(seed)
    L = rng.uniform(-8, 8, (20, 2))
    s = SlamSettings(association=kw.pop("association", "known"), sigma_range_m=0.1,
                     sigma_bearing_rad=0.02, kernels=kernels, range_bias_std_m=sb,
                     fej=fej, **kw)
    e = EkfSlam(s)
    x = np.zeros(3)
    Q = np.diag([1e-4, 2.5e-5, 1e-4])
    for k in range(steps):
        d = np.array([0.1, 0.0, 0.03])
        c, sn = math.cos(x[2]), math.sin(x[2])
        x = np.array([x[0] + d[0] * c, x[1] + d[0] * sn, x[2] + d[2]])
        e.predict(Odom(k * 0.1, d + rng.multivariate_normal(np.zeros(3), Q), Q))
        vis = np.flatnonzero(np.hypot(*(L - x[:2]).T) < 6)
        e.update(k * 0.1, observe(rng, L, x, vis, range_bias=b_true), ids=vis.tolist())
    err = e.pose - x
    err[2] = wrap_angle(err[2])
    return e, err


def _nees_over_seeds(seeds, sb, fej, steps=300):
    nb, npose = [], []
    for sd in seeds:
        e, err = _drive(sd, sb, fej=fej, steps=steps)
        if sb:
            b, sbias = e.range_bias
            nb.append((b - 0.2) ** 2 / sbias ** 2)
        npose.append(err @ np.linalg.solve(e.pose_cov, err))
    return np.array(nb), np.array(npose)


def test_bias_and_pose_are_consistent_over_seeds():
    """Over 40 seeds (FEJ off: the plain EKF's linearisation): the bias's normalised
    error and the pose NEES sum inside their χ² 99 % bands; without the state the
    same data give a pose NEES far out (the test can fail)."""
    seeds = range(40)
    n = len(seeds)
    nb, npose = _nees_over_seeds(seeds, 0.3, fej=False)
    assert stats.chi2.ppf(0.005, n) < nb.sum() < stats.chi2.ppf(0.995, n)
    lo3, hi3 = stats.chi2.ppf([0.005, 0.995], 3 * n)
    assert lo3 < npose.sum() < hi3
    _, npose_off = _nees_over_seeds(seeds, 0.0, fej=False)
    assert npose_off.sum() > hi3


def test_with_fej_the_pose_stays_consistent_and_the_bias_sigma_is_optimistic():
    """With FEJ (the MRCLAM default) the pose NEES holds; the bias σ is optimistic:
    its mean NEES is 3.0 over these 40 seeds (measured 2026-12-18; FEJ's Jacobians at
    the landmarks' first estimates overstate the weak geometric information on b).
    Bounded here so that it cannot get worse unnoticed."""
    seeds = range(40)
    n = len(seeds)
    nb, npose = _nees_over_seeds(seeds, 0.3, fej=True)
    lo3, hi3 = stats.chi2.ppf([0.005, 0.995], 3 * n)
    assert lo3 < npose.sum() < hi3
    assert 1.0 < nb.mean() < 4.0


@pytest.mark.parametrize("kw", [{"joseph": True}, {"update": "sequential"},
                                {"association": "jcbb"}, {"association": "nn"},
                                {"association": "jcbb", "hypotheses": 4},
                                {"association": "jcbb", "confirm_after": 2,
                                 "provisional_update": "consider", "tentative_after": 2}])
def test_every_update_form_estimates_the_bias(kw):
    from slamnav.slam.hypotheses import HypothesisBank
    if kw.get("hypotheses"):
        rng = np.random.default_rng(2)
        L = rng.uniform(-8, 8, (20, 2))
        bank = HypothesisBank(EkfSlam(SlamSettings(association="jcbb", sigma_range_m=0.1,
                                                   sigma_bearing_rad=0.02,
                                                   range_bias_std_m=0.3, hypotheses=4)))
        x = np.zeros(3)
        for k in range(150):
            d = np.array([0.1, 0.0, 0.03])
            x = np.array([x[0] + d[0] * math.cos(x[2]), x[1] + d[0] * math.sin(x[2]),
                          x[2] + d[2]])
            bank.predict(Odom(k * 0.1, d, np.diag([1e-4, 2.5e-5, 1e-4])))
            dx = L - x[:2]
            r = np.hypot(dx[:, 0], dx[:, 1])
            vis = r < 6
            bank.update(k * 0.1, np.c_[r[vis] + 0.2, wrap_angle(
                np.arctan2(dx[vis, 1], dx[vis, 0]) - x[2])])
        b, sbias = bank.best.range_bias
    else:
        e, _ = _drive(4, 0.3, **kw)
        b, sbias = e.range_bias
        assert e.counts["updates_skipped"] == 0
    assert abs(b - 0.2) < 4 * sbias and sbias < 0.05


@needs_nb
def test_compiled_kernels_give_the_same_run():
    ea, _ = _drive(6, 0.3, kernels="numpy", association="jcbb")
    eb, _ = _drive(6, 0.3, kernels="numba", association="jcbb")
    assert np.allclose(ea.state, eb.state, atol=1e-9)
    assert np.allclose(ea.range_bias, eb.range_bias, atol=1e-9)


def test_off_has_no_bias_state_and_bad_values_are_refused():
    e, _ = _drive(1, 0.0, steps=20)
    assert e.range_bias is None and e._N == e.dim
    for bad in (-0.1, math.inf, math.nan, 11.0):
        with pytest.raises(ValueError, match="range_bias_std_m"):
            SlamSettings(range_bias_std_m=bad)


def test_summary_records_the_estimate(tmp_path):
    from slamnav.slam.run import run_slam
    from slamnav.types import Obs
    rng = np.random.default_rng(0)
    recs, x = [], np.zeros(3)
    L = rng.uniform(-8, 8, (15, 2))
    for k in range(100):
        d = np.array([0.1, 0.0, 0.03])
        x = np.array([x[0] + d[0] * math.cos(x[2]), x[1] + d[0] * math.sin(x[2]), x[2] + d[2]])
        recs.append(Odom(k * 0.1 + 0.05, d, np.diag([1e-4, 2.5e-5, 1e-4])))
        dx = L - x[:2]
        r = np.hypot(dx[:, 0], dx[:, 1])
        for j in np.flatnonzero(r < 6):
            recs.append(Obs(k * 0.1 + 0.05, float(r[j] + 0.2),
                            float(wrap_angle(math.atan2(dx[j, 1], dx[j, 0]) - x[2])), int(j)))
    run = run_slam(recs, SlamSettings(association="known", range_bias_std_m=0.3,
                                      sigma_range_m=0.05, sigma_bearing_rad=0.01))
    est = run.summary["range_bias"]
    assert abs(est["estimate_m"] - 0.2) < 0.02 and 0 < est["std_m"] < 0.05
    assert run.summary["settings"]["range_bias_std_m"] == 0.3


def _bias_log(seed=0, b_true=0.2, steps=120):
    from slamnav.types import Obs
    rng = np.random.default_rng(seed)
    recs, x = [], np.zeros(3)
    L = rng.uniform(-8, 8, (15, 2))
    Q = np.diag([1e-4, 2.5e-5, 1e-4])
    for k in range(steps):
        d = np.array([0.1, 0.0, 0.03])
        x = np.array([x[0] + d[0] * math.cos(x[2]), x[1] + d[0] * math.sin(x[2]), x[2] + d[2]])
        recs.append(Odom(k * 0.1 + 0.05, d + rng.multivariate_normal(np.zeros(3), Q), Q))
        dx = L - x[:2]
        r = np.hypot(dx[:, 0], dx[:, 1])
        for j in np.flatnonzero(r < 6):
            recs.append(Obs(k * 0.1 + 0.05, float(r[j] + b_true + rng.normal(0, 0.05)),
                            float(wrap_angle(math.atan2(dx[j, 1], dx[j, 0]) - x[2]
                                             + rng.normal(0, 0.01))), int(j)))
    return recs


def test_smoother_factors_read_the_same_model():
    """GTSAM's bearing and range-with-bias factors (the smoother's, with a range bias)
    have the errors of :func:`measurement_rb`: h(x, m, b) − z."""
    gtsam = pytest.importorskip("gtsam")
    from slamnav.smoothing.backend import _Model
    m = _Model(gtsam, SlamSettings(range_bias_std_m=0.3, sigma_range_m=0.1,
                                   sigma_bearing_rad=0.01, smoother={"kernel": "none"}))
    rng = np.random.default_rng(4)
    for _ in range(10):
        pose = rng.uniform([-3, -3, -3], [3, 3, 3])
        lm = rng.uniform(-6, 6, 2)
        b = rng.normal(0, 0.2)
        z = np.array([5.0, 0.3])
        v = gtsam.Values()
        v.insert(m.X(0), gtsam.Pose2(*pose))
        v.insert(m.L(0), lm)
        v.insert(m.B, b)
        fb, fr = m.br(0, 0, z)
        h = rb.measurement_rb(pose, lm, b)[0]
        assert fr.unwhitenedError(v)[0] == pytest.approx(h[0] - z[0], abs=1e-12)
        assert wrap_angle(fb.unwhitenedError(v)[0]) == pytest.approx(
            wrap_angle(h[1] - z[1]), abs=1e-12)
        assert m.bias_of(v) == b


@pytest.mark.parametrize("backend,reject", [("batch", 1.0), ("isam2", 1.0),
                                            ("batch", 0.999), ("isam2", 0.999)])
def test_smoothers_estimate_the_bias(backend, reject):
    pytest.importorskip("gtsam")
    from slamnav.smoothing import run_smoother
    from slamnav.types import Obs
    recs = _bias_log()
    k = next(i for i, r in enumerate(recs) if isinstance(r, Obs) and r.t > 5)
    recs[k] = Obs(recs[k].t, recs[k].range + 2.0, recs[k].bearing, recs[k].id)   # gross
    s = SlamSettings(association="known", range_bias_std_m=0.3, sigma_range_m=0.05,
                     sigma_bearing_rad=0.01, backend=backend,
                     smoother={"reject_prob": reject})
    run = run_smoother(recs, s)
    est = run.summary["range_bias"]
    assert abs(est["estimate_m"] - 0.2) < 4 * est["std_m"] and est["std_m"] < 0.03
    assert (run.summary["counts"].get("rejected", 0) >= 1) == (reject < 1)   # the gross one
    off = run_smoother(recs, s.model_copy(update={"range_bias_std_m": 0.0}))
    assert "range_bias" not in off.summary


@pytest.mark.parametrize("value,msg", [("-0.1", "greater than or equal to 0"),
                                       ("nan", "finite"), ("inf", "finite"),
                                       ("11", "less than or equal to 10"),
                                       ('"abc"', "number")])
def test_cli_refuses_bad_values_with_one_line(tmp_path, capsys, value, msg):
    from slam_refs import slam_with_config
    rc, err, summ = slam_with_config(tmp_path, _bias_log(steps=5),
                                     f"range_bias_std_m = {value}\n", capsys)
    assert rc == 2 and len(err) == 1 and "range_bias_std_m" in err[0] and msg in err[0]
    assert summ is None


def test_cli_writes_the_estimate(tmp_path):
    from slam_refs import slam_with_config
    rc, _, summ = slam_with_config(tmp_path, _bias_log(), "range_bias_std_m = 0.3\n")
    assert rc == 0
    est = summ["range_bias"]
    assert abs(est["estimate_m"] - 0.2) < 4 * est["std_m"]
