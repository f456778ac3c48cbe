"""Data association: gates, nearest neighbour, JCBB, known ids, bearings near ±π."""

import math

import numpy as np
from kernel_refs import fused_update_full_numpy
import pytest

from slamnav.config.slam import SlamSettings, chi2_2_quantile
from slamnav.models import range_bearing as rb
from slamnav.slam import EkfSlam
from slamnav.slam import kernels
from slamnav.slam.kernels import numpy_backend as npb

B = kernels.get("numba")      # the compiled backend, or numpy without numba
from slamnav.slam.association import chi2_quantile, jcbb, nearest_neighbour
from slamnav.types import Odom


def test_chi2_quantiles_match_scipy():
    from scipy.stats import chi2
    for p in (0.9, 0.95, 0.99, 0.9999):
        assert chi2_2_quantile(p) == pytest.approx(chi2.ppf(p, 2), rel=1e-12)
        for dof in (2, 4, 8, 24):
            assert chi2_quantile(p, dof) == pytest.approx(chi2.ppf(p, dof), rel=1e-9)
    assert chi2_quantile(0.95, 3) == pytest.approx(chi2.ppf(0.95, 3))


def test_nearest_neighbour_is_one_to_one_and_gated():
    d2 = np.array([[1.0, 0.5, 20.0],
                   [0.2, 3.0, 20.0],
                   [30.0, 40.0, 50.0]])
    a = nearest_neighbour(d2, gate=9.21)
    # (1,0) is the smallest pair, then (0,1); row 2 is outside the gate everywhere
    assert a.tolist() == [1, 0, -1]
    assert nearest_neighbour(np.zeros((0, 3)), 9.0).size == 0


def _filter_with(landmarks, pose_std, sr=0.05, sb=0.005, assoc="nn"):
    ekf = EkfSlam(SlamSettings(association="known", sigma_range_m=sr, sigma_bearing_rad=sb,
                               initial_pose_std=(0.0, 0.0, 0.0)))
    Z = rb.h_batch(np.zeros(3), landmarks)
    ekf.update(0.0, Z, list(range(len(landmarks))))
    # now inflate the pose uncertainty, the map stays as it is
    Q = np.diag(np.square(pose_std))
    ekf.predict_pose(np.zeros(3), np.eye(3), Q)
    ekf.settings = ekf.settings.model_copy(update={"association": assoc})
    return ekf


def test_second_gate_drops_ambiguous_observations():
    L = np.array([[5.0, 0.0]])
    ekf = _filter_with(L, (0.05, 0.05, 0.01))
    zp, S, _, _ = ekf._predict_obs(None)
    sr = math.sqrt(S[0, 0, 0] - S[0, 0, 1] ** 2 / S[0, 1, 1])  # range std given bearing
    kinds = []
    for d2 in (4.0, 14.0, 40.0):
        z = zp.copy()
        z[0, 0] += math.sqrt(d2) * sr
        e2 = EkfSlam(ekf.settings)
        e2.__dict__.update({k: (v.copy() if isinstance(v, np.ndarray) else v)
                            for k, v in ekf.__dict__.items() if k != "counts"})
        e2.counts = dict(ekf.counts)
        d = e2.update(1.0, z)[0]
        assert d.d2 == pytest.approx(d2, rel=1e-6) or d.kind == "new"
        kinds.append(d.kind)
    assert kinds == ["matched", "ambiguous", "new"]


def test_jcbb_resolves_a_common_shift_that_fools_nearest_neighbour():
    # five landmarks 10 m ahead, 0.1 rad apart; the robot's heading is really off by
    # +0.1 rad (its σ is 0.2 rad), so every bearing lands on the next landmark's.
    b = np.arange(-2, 3) * 0.1
    L = np.column_stack([10 * np.cos(b), 10 * np.sin(b)])
    true_pose = np.array([0.0, 0.0, 0.1])
    Z = rb.h_batch(true_pose, L)
    results = {}
    for assoc in ("nn", "jcbb"):
        ekf = _filter_with(L, (0.01, 0.01, 0.2), assoc=assoc)
        dec = ekf.update(1.0, Z)
        results[assoc] = [(d.kind, d.landmark_id) for d in dec]
    assert results["jcbb"] == [("matched", i) for i in range(5)]
    nn_ids = [lid for kind, lid in results["nn"] if kind == "matched"]
    assert nn_ids != list(range(5))          # NN pairs by the individual distance


def test_jcbb_function_prefers_more_pairings_then_lower_nis():
    zp = np.array([[5.0, 0.0], [5.0, 0.3]])
    C = np.eye(4) * 1e-4
    R = np.diag([0.01, 1e-4])
    z = zp.copy()
    d2 = np.array([[0.0, 50.0], [50.0, 0.0]])
    out = jcbb(z, zp, C, R, d2, gate=9.21, prob=0.99, cand=np.array([7, 9]))
    assert out.tolist() == [7, 9]
    # one observation compatible with both: the better one wins
    z1 = np.array([[5.0, 0.01]])
    d2 = np.array([[1.0, 4.0]])
    out = jcbb(z1, zp, C, R, d2, gate=9.21, prob=0.99, cand=np.array([7, 9]))
    assert out.tolist() == [7]


@pytest.mark.parametrize("side", [1, -1])
def test_landmark_behind_the_robot_is_not_duplicated(side):
    rng = np.random.default_rng(3)
    L = np.array([[-6.0, side * 0.01]])         # bearing ≈ ±π
    ekf = EkfSlam(SlamSettings(association="nn", sigma_range_m=0.05, sigma_bearing_rad=0.02))
    for k in range(40):
        ekf.predict(Odom(k * 0.1, np.zeros(3), np.diag([1e-6, 1e-6, 1e-6])))
        z = rb.h(np.zeros(3), L[0]) + rng.normal(0, [0.05, 0.02])
        z[1] = (z[1] + math.pi) % (2 * math.pi) - math.pi
        ekf.update(k * 0.1, z[None])
    assert ekf.n_landmarks == 1
    assert ekf.counts["new"] == 1 and ekf.counts["matched"] >= 36


def test_known_ids_match_by_id_even_when_far():
    ekf = EkfSlam(SlamSettings(association="known"))
    ekf.update(0.0, np.array([[2.0, 0.0]]), [3])
    d = ekf.update(0.1, np.array([[9.0, 1.0]]), [3])
    assert d[0].kind == "matched" and d[0].landmark_id == 3 and d[0].d2 > 100


def test_predicted_S_equals_dense_HPHt_plus_R():
    rng = np.random.default_rng(2)
    ekf = EkfSlam(SlamSettings(association="known", sensor_offset=(0.3, 0.1, 0.2),
                               initial_pose_std=(0.1, 0.2, 0.05)))
    ekf.update(0.0, np.column_stack([rng.uniform(1, 5, 6), rng.uniform(-2, 2, 6)]),
               list(range(6)))
    for t in range(3):
        ekf.predict(Odom(t + 1.0, np.array([0.5, 0.1, 0.2]), np.diag([0.01, 0.02, 0.003])))
    P = ekf.cov
    x = ekf.state
    idx = np.arange(6)
    for impl in (B.predict_obs, npb.predict_obs_numpy):
        ekf._flush()
        zp, S, Hx, Hm = impl(ekf._x, ekf._P, idx, ekf.R, ekf._sensor_params())
        for i in idx:
            m = x[3 + 2 * i:5 + 2 * i]
            hx, hm = rb.h_jac(x[:3], m, np.array([0.3, 0.1, 0.2]))
            H = np.zeros((2, ekf.dim))
            H[:, :3], H[:, 3 + 2 * i:5 + 2 * i] = hx, hm
            assert np.allclose(S[i], H @ P @ H.T + ekf.R, atol=1e-12)
            assert np.allclose(zp[i], rb.h(x[:3], m, np.array([0.3, 0.1, 0.2])), atol=1e-12)
            assert np.allclose(Hx[i], hx) and np.allclose(Hm[i], hm)


def test_compiled_and_numpy_kernels_agree():
    rng = np.random.default_rng(5)
    ekf = EkfSlam(SlamSettings(association="known", initial_pose_std=(0.1, 0.1, 0.05)))
    ekf.update(0.0, np.column_stack([rng.uniform(1, 5, 8), rng.uniform(-2, 2, 8)]),
               list(range(8)))
    idx = np.array([1, 4, 6])
    a = B.predict_obs(ekf._x, ekf._P, idx, ekf.R, ekf._sensor_params())
    b = npb.predict_obs_numpy(ekf._x, ekf._P, idx, ekf.R, ekf._sensor_params())
    for u, v in zip(a, b):
        assert np.allclose(u, v, atol=1e-13)
    z = a[0] + rng.normal(0, 0.1, a[0].shape)
    z[0, 1] = math.pi - 1e-3
    assert np.allclose(B.mahal_matrix(z, a[0], a[1]),
                       npb.mahal_matrix_numpy(z, a[0], a[1]), rtol=1e-10)
    pa = B.correct_prep(ekf._P, ekf.dim, idx, a[2], a[3], ekf.R)
    pb = npb.correct_prep_numpy(ekf._P, ekf.dim, idx, a[2], a[3], ekf.R)
    assert np.allclose(pa[0], pb[0], atol=1e-13) and np.allclose(pa[1], pb[1], atol=1e-13)
    nu = rng.normal(size=6)
    ga = B.gain_factor(pa[0], pa[1], nu)
    gb = npb.gain_factor_numpy(pb[0], pb[1], nu)
    assert np.allclose(ga[0], gb[0], atol=1e-12) and np.allclose(ga[1], gb[1], atol=1e-12)


def test_fused_update_compiled_equals_numpy():
    rng = np.random.default_rng(8)
    ekf = EkfSlam(SlamSettings(association="known", initial_pose_std=(0.1, 0.1, 0.05),
                               sensor_offset=(0.2, -0.1, 0.05)))
    ekf.update(0.0, np.column_stack([rng.uniform(1, 5, 8), rng.uniform(-2, 2, 8)]),
               list(range(8)))
    slots = np.array([0, 3, 7])
    z = npb.predict_obs_numpy(ekf._x, ekf._P, slots, ekf.R, ekf._sensor_params())[0]
    z = z + rng.normal(0, [0.1, 0.02], z.shape)
    xa, Pa = ekf._x.copy(), ekf._P.copy()
    xb, Pb = ekf._x.copy(), ekf._P.copy()
    da = B.fused_update_upper(xa, Pa, ekf.dim, slots, z, ekf.R, ekf._offset_arr)
    B.mirror_upper(Pa, ekf.dim)
    db = fused_update_full_numpy(xb, Pb, ekf.dim, slots, z, ekf.R, ekf._offset_arr)
    assert np.allclose(da, db, rtol=1e-10)
    assert np.allclose(xa, xb, atol=1e-12) and np.allclose(Pa, Pb, atol=1e-12)
    assert np.array_equal(Pa, Pa.T)


@pytest.mark.parametrize("assoc", ["nn", "jcbb"])
def test_ambiguity_margin_drops_a_close_call_and_keeps_a_clear_one(assoc):
    # two landmarks 0.3 m apart across the line of sight; the pose is uncertain enough
    # that both are inside the gate of a sighting between them
    L = np.array([[4.0, -0.15], [4.0, 0.15]])
    ekf = _filter_with(L, (0.02, 0.02, 0.02), assoc=assoc)

    def decide(z, margin):
        e2 = EkfSlam(ekf.settings.model_copy(update={"ambiguity_margin": margin}))
        e2.__dict__.update({k: (v.copy() if isinstance(v, np.ndarray) else v)
                            for k, v in ekf.__dict__.items() if k not in ("counts", "settings")})
        e2.counts = dict(ekf.counts)
        d = e2.update(1.0, z[None, :])[0]
        return d.kind, d.landmark_id, e2.counts["ambiguous"]

    near_middle = rb.h_batch(np.zeros(3), np.array([[4.0, 0.02]]))[0]
    near_one = rb.h_batch(np.zeros(3), np.array([[4.0, 0.15]]))[0]
    assert decide(near_middle, 0.0)[0] == "matched"          # off: the nearer one, 1
    assert decide(near_middle, 4.0) == ("ambiguous", None, ekf.counts["ambiguous"] + 1)
    kind, lid, _ = decide(near_one, 4.0)                      # a clear call stays
    assert kind == "matched" and lid == 1
