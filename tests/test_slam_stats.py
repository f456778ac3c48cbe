"""Statistical checks over many seeds on simple simulated runs (made here, seeded).

True poses follow noise-free odometry increments; the filter gets them with Gaussian
noise of the covariance it is told; observations are the range-bearing model h plus
Gaussian noise. So the filter's models are exact and its NEES must sit in the χ² band.
"""

import math

import numpy as np
import pytest

from slamnav.config.slam import SlamSettings
from slamnav.metrics import chi2_band, match_landmarks, pose_nees
from slamnav.models.noise import odometry_cov
from slamnav.models.range_bearing import h_batch
from slamnav.slam import run_slam
from slamnav.types import Obs, Odom, Param

N_SEEDS = 50


def toy_world(rng, n=25, size=24.0, sep=2.5):
    pts = []
    while len(pts) < n:
        p = rng.uniform(-size / 2, size / 2, 2)
        if all(math.hypot(*(p - q)) >= sep for q in pts):
            pts.append(p)
    return np.array(pts)


def toy_run(seed, steps=120, n_lm=25, dt=0.1, v=1.0, omega=0.15, sr=0.1, sb=0.02,
            max_range=7.0, with_ids=True, false_alarms=0.0):
    """Records, true poses (steps+1, 3) with times, true landmarks (n, 2)."""
    rng = np.random.default_rng(seed)
    L = toy_world(rng, n_lm)
    x = np.zeros(3)
    recs = [Param("sigma_range", sr), Param("sigma_bearing", sb)]
    tt, tp = [0.0], [x.copy()]
    for k in range(1, steps + 1):
        t = k * dt
        d = np.array([v * dt, 0.0, omega * dt])
        C = odometry_cov(d)
        c, s = math.cos(x[2]), math.sin(x[2])
        x = np.array([x[0] + c * d[0] - s * d[1], x[1] + s * d[0] + c * d[1],
                      (x[2] + d[2] + math.pi) % (2 * math.pi) - math.pi])
        recs.append(Odom(t, d + rng.multivariate_normal(np.zeros(3), C), C))
        tt.append(t)
        tp.append(x.copy())
        Z = h_batch(x, L)
        vis = np.flatnonzero((Z[:, 0] < max_range) & (np.abs(Z[:, 1]) <= math.pi / 2))
        for i in rng.permutation(vis):
            b = (Z[i, 1] + rng.normal(0, sb) + math.pi) % (2 * math.pi) - math.pi
            recs.append(Obs(t, Z[i, 0] + rng.normal(0, sr), b, int(i) if with_ids else None))
        for _ in range(rng.poisson(false_alarms)):
            recs.append(Obs(t, rng.uniform(0.5, max_range), rng.uniform(-1.5, 1.5),
                            -1 if with_ids else None))
    return recs, np.array(tt), np.array(tp), L


def test_toy_run_is_seeded():
    a = toy_run(3, steps=10)
    b = toy_run(3, steps=10)
    assert [repr(r) for r in a[0]] == [repr(r) for r in b[0]]


@pytest.mark.slow
def test_known_association_pose_nees_in_95_band():
    nees = []
    for seed in range(N_SEEDS):
        recs, tt, tp, _ = toy_run(seed)
        run = run_slam(recs, SlamSettings(association="known"))
        _, ne = pose_nees(run.times, run.poses, run.pose_covs, tt, tp)
        nees.append(ne)
    A = np.array(nees)                       # (runs, times)
    lo, hi = chi2_band(3, N_SEEDS)
    per_time = A.mean(axis=0)
    assert lo < A.mean() < hi
    # the mean over runs at each time lies in its 95% band most of the time
    assert np.mean((per_time > lo) & (per_time < hi)) >= 0.85


@pytest.mark.slow
@pytest.mark.parametrize("assoc", ["nn", "jcbb"])
def test_unknown_association_at_most_one_spurious_landmark(assoc):
    worst = 0
    nees = []
    for seed in range(N_SEEDS):
        recs, tt, tp, L = toy_run(seed, with_ids=False)
        run = run_slam(recs, SlamSettings(association=assoc))
        m = match_landmarks(run.map_means, L, max_dist_m=1.0)
        worst = max(worst, m.spurious)
        nees.append(pose_nees(run.times, run.poses, run.pose_covs, tt, tp)[1].mean())
    assert worst <= 1
    lo, hi = chi2_band(3, N_SEEDS)
    assert np.mean(nees) < hi * 1.1      # unknown association stays (nearly) consistent


@pytest.mark.slow
def test_jcbb_beats_nn_under_clutter():
    # false alarms inside the sensor footprint: the joint test rejects the pairings
    # that nearest neighbour accepts one by one
    spur = {"nn": 0, "jcbb": 0}
    err = {"nn": [], "jcbb": []}
    for seed in range(12):
        recs, tt, tp, L = toy_run(100 + seed, with_ids=False, false_alarms=3.0, sr=0.15, sb=0.05)
        for assoc in spur:
            run = run_slam(recs, SlamSettings(association=assoc, confirm_after=3,
                                              confirm_window=5))
            spur[assoc] += match_landmarks(run.map_means, L, max_dist_m=1.0).spurious
            err[assoc].append(np.hypot(*(run.poses[-1, :2] - tp[-1, :2])))
    assert spur["jcbb"] <= spur["nn"]
    assert np.mean(err["jcbb"]) <= np.mean(err["nn"]) * 1.05


def test_provisional_landmarks_remove_false_alarms():
    recs, tt, tp, L = toy_run(7, with_ids=False, false_alarms=1.0)
    plain = run_slam(recs, SlamSettings(association="nn"))
    prov = run_slam(recs, SlamSettings(association="nn", confirm_after=3, confirm_window=5))
    sp = match_landmarks(plain.map_means, L).spurious
    sq = match_landmarks(prov.map_means, L).spurious
    assert sp >= 5 and sq <= 1
    assert prov.counts["removed"] >= sp - 1


@pytest.mark.slow
def test_covariance_stays_symmetric_psd_over_1e5_updates():
    from slamnav.slam import EkfSlam
    rng = np.random.default_rng(11)
    a = np.linspace(-math.pi, math.pi, 10, endpoint=False)
    L = np.column_stack([4 * np.cos(a), 4 * np.sin(a)])
    ekf = EkfSlam(SlamSettings(association="known", sigma_range_m=0.05,
                               sigma_bearing_rad=0.01))
    ids = list(range(len(L)))
    d = np.array([0.05, 0.0, 0.02])
    C = odometry_cov(d)
    steps = 10_000                       # x 10 observations = 10⁵ observation updates
    odo_noise = rng.normal(size=(steps, 3)) * np.sqrt(np.diag(C))
    z_noise = rng.normal(size=(steps, len(L), 2)) * [0.05, 0.01]
    x = np.zeros(3)
    for step in range(steps):
        c, s = math.cos(x[2]), math.sin(x[2])
        x = np.array([x[0] + c * d[0] - s * d[1], x[1] + s * d[0] + c * d[1], x[2] + d[2]])
        ekf.predict(Odom(step * 0.1, d + odo_noise[step], C))
        ekf.update(step * 0.1, h_batch(x, L) + z_noise[step], ids)
        if step % 2500 == 0:
            P = ekf.cov
            assert np.array_equal(P, P.T)
            assert np.linalg.eigvalsh(P).min() > -1e-12
    assert ekf.counts["matched"] == (steps - 1) * len(L)
    P = ekf.cov
    assert np.array_equal(P, P.T)
    assert np.linalg.eigvalsh(P).min() > -1e-12
    assert np.all(np.isfinite(ekf.state))
