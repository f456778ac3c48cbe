"""Metrics: trajectory error, NEES/NIS, χ² bands, landmark matching."""

import math

import numpy as np
import pytest

from slamnav.metrics import (align_to_start, ate_rmse, chi2_band, chi2_interval,
                             evaluate, map_nees, map_rmse, match_landmarks, nis,
                             pose_nees, position_errors)


def test_ate_of_a_constant_offset():
    t = np.linspace(0, 10, 11)
    ref = np.column_stack([t, np.zeros_like(t), np.zeros_like(t)])
    est = ref + [0.3, 0.4, 0.0]
    assert ate_rmse(t, est, t, ref) == pytest.approx(0.5)


def test_position_errors_interpolate_the_reference_and_wrap():
    t_ref = np.array([0.0, 1.0])
    ref = np.array([[0.0, 0.0, math.pi - 0.1], [2.0, 0.0, -math.pi + 0.1]])
    t, e = position_errors([0.5, 2.0], [[1.0, 0.1, -math.pi + 0.05], [0, 0, 0]], t_ref, ref)
    assert t.tolist() == [0.5]                      # 2.0 is outside the reference
    assert e[0] == pytest.approx([0.0, 0.1, 0.05], abs=1e-12)


def test_pose_nees_is_wrapped_and_skips_singular():
    t = np.array([0.0, 1.0])
    covs = np.array([np.zeros((3, 3)), np.diag([1.0, 4.0, 0.01])])
    est = np.array([[0, 0, 0], [1.0, 2.0, math.pi - 0.05]])
    ref = np.array([[0, 0, 0], [0.0, 0.0, -math.pi + 0.05]])
    tt, v = pose_nees(t, est, covs, t, ref)
    assert tt.tolist() == [1.0]
    assert v[0] == pytest.approx(1.0 + 1.0 + 0.01 / 0.01)


def test_nis_and_map_nees():
    S = np.diag([4.0, 1.0])
    assert nis(np.array([2.0, 2 * math.pi + 1.0]), S) == pytest.approx(1.0 + 1.0)
    v = map_nees([[1.0, 0.0], [0.0, 2.0]], np.array([np.eye(2), 4 * np.eye(2)]),
                 [[0.0, 0.0], [0.0, 0.0]])
    assert v.tolist() == pytest.approx([1.0, 1.0])
    joint = map_nees([[1.0, 0.0]], np.eye(2) * 0.5, [[0.0, 0.0]])
    assert joint == pytest.approx(2.0)


def test_a_diverged_covariance_scores_nan_not_a_traceback():
    """A filter that ran away (a singular or overflowed landmark block) gets NaN for
    that row; the others are scored."""
    covs = np.array([np.eye(2), np.zeros((2, 2)), np.full((2, 2), np.inf)])
    v = map_nees(np.ones((3, 2)), covs, np.zeros((3, 2)))
    assert v[0] == pytest.approx(2.0) and np.isnan(v[1:]).all()
    assert math.isnan(map_nees([[1.0, 0.0]], np.zeros((2, 2)), [[0.0, 0.0]]))


def test_chi2_band_against_simulation():
    from scipy.stats import chi2
    lo, hi = chi2_band(3, 50, 0.95)
    assert lo == pytest.approx(chi2.ppf(0.025, 150) / 50)
    assert hi == pytest.approx(chi2.ppf(0.975, 150) / 50)
    rng = np.random.default_rng(0)
    means = rng.chisquare(3, size=(4000, 50)).mean(axis=1)
    inside = np.mean((means > lo) & (means < hi))
    assert 0.93 < inside < 0.97
    assert chi2_interval(2, 0.95)[1] == pytest.approx(chi2.ppf(0.975, 2))


def test_match_landmarks_counts_spurious_and_missed():
    true = np.array([[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]])
    est = np.array([[0.1, 0.0], [0.3, 0.0], [5.0, 0.2], [20.0, 0.0]])
    m = match_landmarks(est, true, max_dist_m=1.0)
    assert m.spurious == 2 and m.missed == 1
    assert sorted(zip(m.est_index.tolist(), m.true_index.tolist())) == [(0, 0), (2, 1)]
    assert map_rmse(est, true) == pytest.approx(math.sqrt((0.01 + 0.04) / 2))
    byid = match_landmarks(est[:2], true, est_ids=[2, 0], true_ids=[0, 1, 2])
    assert byid.true_index.tolist() == [2, 0] and byid.spurious == 0 and byid.missed == 1


@pytest.mark.parametrize("seed", range(40))
def test_matching_equals_the_full_hungarian(seed):
    # the split into lone pairs + a smaller Hungarian must find as many pairs, with
    # the same total distance, as one Hungarian over everything
    from scipy.optimize import linear_sum_assignment
    rng = np.random.default_rng(seed)
    true = rng.uniform(0, 12, (rng.integers(1, 30), 2))
    est = np.vstack([true[rng.random(len(true)) < 0.8] + rng.normal(0, 0.4, (1, 2)),
                     rng.uniform(0, 12, (rng.integers(0, 8), 2))])
    est = est[rng.permutation(len(est))]
    m = match_landmarks(est, true, max_dist_m=1.0)
    D = np.hypot(*(est[:, None] - true[None]).transpose(2, 0, 1))
    r, c = linear_sum_assignment(np.where(D <= 1.0, D, 1e9))
    ok = D[r, c] <= 1.0
    assert m.est_index.size == ok.sum()
    assert m.errors.sum() == pytest.approx(D[r, c][ok].sum(), abs=1e-12)
    assert len(set(m.est_index.tolist())) == len(set(m.true_index.tolist())) == m.est_index.size
    assert np.all(m.errors <= 1.0)


def test_align_to_start_and_evaluate():
    # truth starts at (2, 1, pi/2); the estimate lives in its start frame
    truth = np.array([[2.0, 1.0, math.pi / 2], [2.0, 2.0, math.pi / 2]])
    pts = np.array([[3.0, 1.0]])
    al, ap = align_to_start(truth, truth[0], (0, 0, 0), pts)
    assert al == pytest.approx(np.array([[0, 0, 0], [1.0, 0, 0]]), abs=1e-12)
    assert ap == pytest.approx(np.array([[0.0, -1.0]]), abs=1e-12)
    t = np.array([0.0, 1.0])
    est = np.array([[0, 0, 0], [1.1, 0.0, 0.0]])
    covs = np.array([np.eye(3) * 0.01] * 2)
    m = evaluate(t, est, t, truth, covs=covs, initial_pose=(0, 0, 0), map_ids=np.array([0]),
                 map_means=np.array([[0.0, -1.2]]), true_ids=np.array([0]),
                 true_points=pts).scores
    assert m["final_position_error_m"] == pytest.approx(0.1)
    assert m["map_rmse_m"] == pytest.approx(0.2)
    assert m["spurious_landmarks"] == 0
    assert m["mean_pose_nees"] == pytest.approx((0 + 0.01 / 0.01) / 2)
