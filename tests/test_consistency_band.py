"""Average NEES/NIS over runs against the chi-square band, on synthetic samples."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from slamnav.experiments.consistency import (average_over_runs, chi2_band,
                                             map_nees_check)


def test_band_matches_scipy_and_shrinks_with_runs():
    lo1, hi1 = chi2_band(3, 1)
    assert lo1 == pytest.approx(chi2.ppf(0.025, 3)) and hi1 == pytest.approx(chi2.ppf(0.975, 3))
    lo, hi = chi2_band(2, np.array([1, 10, 100]), prob=0.99)
    assert np.all(np.diff(hi) < 0) and np.all(np.diff(lo) > 0)
    assert np.all((lo < 2) & (hi > 2))
    assert hi[2] == pytest.approx(chi2.ppf(0.995, 200) / 100)
    lo0, hi0 = chi2_band(3, np.array([0]))
    assert np.isnan(lo0[0]) and np.isnan(hi0[0])


def test_consistent_samples_lie_inside_about_prob_of_the_time():
    rng = np.random.default_rng(1)
    M, T = 40, 400
    t = np.arange(T) * 0.1
    runs = [rng.chisquare(3, T) for _ in range(M)]
    c = average_over_runs([t] * M, runs, dof=3)
    assert c.n_runs == M and np.all(c.n == M)
    assert 0.90 <= c.fraction_inside <= 0.99
    assert c.overall == pytest.approx(3.0, abs=0.1)
    # a filter whose covariance is half what it should be: NEES doubles, leaves the band
    bad = average_over_runs([t] * M, [2 * r for r in runs], dof=3)
    assert bad.fraction_inside < 0.05 and bad.fraction_above > 0.95
    # and one that is too cautious falls below it
    shy = average_over_runs([t] * M, [0.5 * r for r in runs], dof=3)
    assert shy.fraction_inside < 0.05 and shy.fraction_above == 0.0


def test_uneven_counts_nan_and_several_samples_per_time():
    # run A: two innovations at t=0.1, run B: one; NaN is dropped
    c = average_over_runs([np.array([0.1, 0.1, 0.2]), np.array([0.1, 0.2, 0.3])],
                          [np.array([1.0, 3.0, np.nan]), np.array([2.0, 4.0, 6.0])], dof=2)
    np.testing.assert_allclose(c.t, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(c.n, [3, 1, 1])
    np.testing.assert_allclose(c.mean, [2.0, 4.0, 6.0])
    lo, hi = chi2_band(2, 3)
    assert c.lower[0] == pytest.approx(lo) and c.upper[0] == pytest.approx(hi)
    # binning merges nearby times
    b = average_over_runs([np.array([0.01, 0.04, 0.12])], [np.array([1.0, 3.0, 5.0])],
                          dof=2, bin_s=0.1)
    np.testing.assert_allclose(b.t, [0.0, 0.1])
    np.testing.assert_allclose(b.mean, [2.0, 5.0])
    with pytest.raises(ValueError):
        average_over_runs([np.zeros(2)], [np.zeros(3)], dof=2)


def test_map_nees_check():
    rng = np.random.default_rng(2)
    counts = [10] * 30
    sums = [rng.chisquare(2, 10).sum() for _ in counts]
    ok = map_nees_check(sums, counts)
    assert ok["map_landmarks"] == 300 and ok["map_nees_inside"] is True
    bad = map_nees_check([3 * s for s in sums], counts)
    assert bad["map_nees_inside"] is False and bad["map_nees"] > bad["map_nees_upper"]
    none = map_nees_check([float("nan")], [0])
    assert none["map_nees"] is None and none["map_landmarks"] == 0
