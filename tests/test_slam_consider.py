"""Provisional landmarks fused by a Schmidt (consider) update (``provisional_update``).

Checked against the dense formulas, for consistency (P stays symmetric PSD, the pose
block and every other landmark untouched) and for the property it exists for: a
provisional landmark removed later leaves the filter exactly as if it had never been
seen.
"""

import math

import numpy as np
import pytest

from slamnav.config.slam import SlamSettings
from slamnav.models.range_bearing import h_batch
from slamnav.slam import EkfSlam, run_slam
from slamnav.types import Odom

from test_slam_stats import toy_run


def _filter(consider=True, kernels="numpy", fej=False):
    return EkfSlam(SlamSettings(association="nn", confirm_after=3, confirm_window=4,
                                fej=fej, kernels=kernels, sigma_range_m=0.1,
                                sigma_bearing_rad=0.02,
                                provisional_update="consider" if consider else "full"))


def _seen(ekf, pts, rng, noise=True):
    """One scan of world points ``pts`` from the filter's true-ish pose (0-noise model)."""
    x = ekf.pose
    z = h_batch(x, np.asarray(pts, float))
    if noise:
        z = z + rng.normal(0, [0.1, 0.02], z.shape)
    return z


def _predict(t, *filters):
    """The same odometry step (0.1 m ahead, 0.03 rad left) for every filter."""
    odo = Odom(t=t, delta=np.array([0.1, 0.0, 0.03]), cov=np.diag([1e-4, 1e-4, 1e-4]))
    for f in filters:
        f.predict(odo)


def _drive(ekf, rng, L, steps=12):
    for k in range(steps):
        _predict(0.1 * (k + 1), ekf)
        ekf.update(0.1 * (k + 1), _seen(ekf, L, rng))


@pytest.mark.parametrize("kernels", ["numpy", "numba"])
@pytest.mark.parametrize("fej", [False, True])
def test_consider_update_matches_the_dense_schmidt_formulas(kernels, fej):
    rng = np.random.default_rng(3)
    L = np.array([[3.0, 1.0], [2.5, -1.5], [4.0, 0.5]])
    ekf = _filter(kernels=kernels, fej=fej)
    _drive(ekf, rng, L[:2])                      # two confirmed landmarks
    ekf.update(1.5, _seen(ekf, L[2:], rng))      # the third: new, provisional
    assert ekf.n_landmarks == 3 and not ekf.confirmed_mask()[2]
    x0, P0 = ekf.state.copy(), ekf.cov.copy()
    slot, j = 2, 7
    zp, S, Hx, Hm = ekf._predict_obs(np.array([slot]))
    z = _seen(ekf, L[2:], rng)[0]
    H = np.zeros((2, x0.size))
    H[:, :3], H[:, j:j + 2] = Hx[0], Hm[0]
    S_dense = H @ P0 @ H.T + ekf.R
    assert np.allclose(S[0], S_dense, atol=1e-12)
    nu = z - zp[0]
    nu[1] = math.remainder(nu[1], 2 * math.pi)
    K = P0 @ H.T @ np.linalg.inv(S_dense)
    K[:j] = 0.0                                  # Schmidt: only the landmark's rows
    K[j + 2:] = 0.0
    I_KH = np.eye(x0.size) - K @ H
    P_ref = I_KH @ P0 @ I_KH.T + K @ ekf.R @ K.T  # Joseph form of the constrained gain
    d2 = ekf._consider_update(z, slot)
    P1 = ekf.cov.copy()
    assert d2 == pytest.approx(float(nu @ np.linalg.solve(S_dense, nu)))
    assert np.allclose(ekf.state, x0 + K @ nu, atol=1e-12)
    assert np.allclose(P1, P_ref, atol=1e-12)
    keep = np.r_[0:j, j + 2:x0.size]
    assert np.array_equal(ekf.state[keep], x0[keep])           # nothing else moved
    assert np.array_equal(P1[np.ix_(keep, keep)], P0[np.ix_(keep, keep)])
    assert np.allclose(P1, P1.T) and np.linalg.eigvalsh(P1).min() > -1e-12


def test_a_removed_provisional_landmark_leaves_no_trace():
    rng = np.random.default_rng(5)
    L = np.array([[3.0, 1.0], [2.5, -1.5]])
    ghost = np.array([[3.5, 0.2]])
    a = _filter()
    _drive(a, rng, L, steps=3)
    b = a.copy()
    zs = []
    for k in range(4):                            # seen twice, then never again
        t = 0.4 + 0.1 * k
        _predict(t, a, b)
        z = _seen(a, L, rng)
        zs.append(z)
        za = np.vstack([z, _seen(a, ghost, rng)]) if k < 2 else z
        a.update(t, za)
        b.update(t, z)
    a.update(0.8, zs[-1])
    b.update(0.8, zs[-1])                        # past the window: the ghost is removed
    assert a.counts["removed"] == 1 and a.n_landmarks == b.n_landmarks == 2
    assert np.allclose(a.state, b.state, atol=1e-12)
    assert np.allclose(a.cov, b.cov, atol=1e-12)
    # with full updates the ghost's corrections stay in the pose after it is gone
    c = _filter(consider=False)
    rng = np.random.default_rng(5)
    _drive(c, rng, L, steps=3)
    d = c.copy()
    for k in range(4):
        t = 0.4 + 0.1 * k
        _predict(t, c, d)
        z = zs[k]
        c.update(t, np.vstack([z, _seen(c, ghost, rng)]) if k < 2 else z)
        d.update(t, z)
    assert not np.allclose(c.pose_cov, d.pose_cov, atol=1e-9)


def test_consider_keeps_false_alarms_out_of_the_pose():
    # clutter that repeats for a scan or two: provisional landmarks made of it are
    # removed, and with the consider update they never moved the pose
    errs = {"full": [], "consider": []}
    for seed in range(6):
        recs, tt, tp, L = toy_run(200 + seed, with_ids=False, false_alarms=1.0)
        for mode in errs:
            run = run_slam(recs, SlamSettings(association="nn", confirm_after=3,
                                              confirm_window=5, provisional_update=mode))
            errs[mode].append(float(np.hypot(*(run.poses[-1, :2] - tp[-1, :2]))))
            assert run.counts["removed"] >= 1
    assert np.mean(errs["consider"]) <= np.mean(errs["full"]) * 1.05


def test_a_duplicate_is_removed_at_confirmation_without_a_trace():
    # a second copy of a mapped tube, fed by that tube's sightings: when it would be
    # confirmed it is found to be the same point and goes; nothing else moved
    rng = np.random.default_rng(9)
    L = np.array([[3.0, 1.0], [2.5, -1.5]])
    a = _filter()
    _drive(a, rng, L, steps=6)                  # both confirmed
    b = a.copy()
    for k in range(3):
        t = 0.7 + 0.1 * k
        _predict(t, a, b)
        z = _seen(a, L, rng)
        zz = np.vstack([z, z[:1] + rng.normal(0, [0.1, 0.02])])
        a.update(t, zz, assign=[0, 1, -1 if k == 0 else 2])    # a copy of landmark 0
        b.update(t, z, assign=[0, 1])
    assert a.counts["duplicates"] == 1 and a.counts["removed"] == 1
    assert a.n_landmarks == b.n_landmarks == 2
    assert np.allclose(a.state, b.state, atol=1e-12)
    assert np.allclose(a.cov, b.cov, atol=1e-12)


def test_a_second_tube_close_by_is_not_a_duplicate():
    # two tubes 0.7 m apart, both seen well: the test keeps both
    rng = np.random.default_rng(4)
    L = np.array([[3.0, 1.0], [3.0, 0.3], [2.5, -1.5]])
    a = _filter()
    _drive(a, rng, L, steps=10)
    assert a.n_landmarks == 3 and a.counts["duplicates"] == 0


def test_confirmed_landmarks_are_associated_before_provisional_ones():
    rng = np.random.default_rng(2)
    L = np.array([[3.0, 1.0], [2.5, -1.5]])
    a = _filter()
    _drive(a, rng, L, steps=6)
    z = _seen(a, L, rng, noise=False)
    a.update(0.65, np.vstack([z, z[:1] + [0.05, 0.0]]), assign=[0, 1, -1])  # a copy of 0
    assert a.n_landmarks == 3 and not a.confirmed_mask()[2]
    # the next sighting of tube 0, exactly where the copy is: still tube 0's
    zc = a._predict_obs(np.array([2]))[0][0]
    dec = a.update(0.7, zc[None, :])
    assert dec[0].kind == "matched" and dec[0].landmark_id == int(a.landmark_ids[0])
    # without a confirmed candidate the provisional landmark takes it
    far = a._predict_obs(np.array([2]))[0][0]
    b = _filter(consider=True)
    b.update(0.0, far[None, :])
    dec = b.update(0.1, far[None, :] + [0.01, 0.0])
    assert dec[0].kind == "matched" and b.n_landmarks == 1


def test_known_ids_have_no_provisional_landmarks():
    e = EkfSlam(SlamSettings(association="known", confirm_after=3, confirm_window=1,
                             provisional_update="consider"))
    z = h_batch(e.pose, np.array([[3.0, 1.0]]))
    e.update(0.0, z, ids=[7])
    for k in range(3):
        e.update(0.1 * (k + 1), np.zeros((0, 2)), ids=[])
    assert e.confirm_k == 0 and e.counts["removed"] == 0
    assert list(e.landmarks()[0]) == [7]


def test_window_zero_never_removes_by_time():
    rng = np.random.default_rng(1)
    e = EkfSlam(SlamSettings(association="nn", confirm_after=2, confirm_window=0,
                             provisional_update="consider"))
    e.update(0.0, _seen(e, np.array([[3.0, 1.0]]), rng))
    for k in range(50):
        e.update(0.1 * (k + 1), np.zeros((0, 2)))
    assert e.n_landmarks == 1 and e.counts["removed"] == 0
    assert len(e.landmarks()[0]) == 0                  # still provisional
    e.update(5.2, _seen(e, np.array([[3.0, 1.0]]), rng))
    assert len(e.landmarks()[0]) == 1                  # confirmed 5 s later
