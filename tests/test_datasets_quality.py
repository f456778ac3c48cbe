"""Issue 4 quality targets on the shipped real data: per-robot MRCLAM bounds, car park
landmark management, and the car-park split-reflector merge (a pure function)."""

import numpy as np
import pytest

from slamnav.datasets import load_dataset
from slamnav.datasets.carpark import merge_close
from slamnav.datasets.runner import dataset_settings, run_dataset

from conftest import need  # the shared data-dir helper


# ---------------------------------------------------------------- merge_close

def test_merge_close_joins_a_split_reflector_only():
    # two halves of one reflector 0.2 m apart, and a beacon 3 m away
    a, b = np.array([10.0, 0.1]), np.array([10.0, 0.12])
    z = np.array([a, b, [7.0, -0.3]])
    out = merge_close(z, 1.0)
    assert out.shape == (2, 2)
    pa = a[0] * np.array([np.cos(a[1]), np.sin(a[1])])
    pb = b[0] * np.array([np.cos(b[1]), np.sin(b[1])])
    m = 0.5 * (pa + pb)
    assert np.allclose(out[0], [np.hypot(*m), np.arctan2(m[1], m[0])])
    assert np.allclose(out[1], [7.0, -0.3])


def test_merge_close_chains_and_keeps_far_points():
    z = np.array([[5.0, 0.0], [5.0, 0.15], [5.0, 0.30], [5.0, 1.0]])
    # neighbours 0.75 m apart chain into one group; the last one is ~3.5 m away
    assert merge_close(z, 0.8).shape == (2, 2)
    assert merge_close(z, 0.5).shape == (4, 2)
    assert np.array_equal(merge_close(z[:1], 1.0), z[:1])


def test_carpark_loader_merges_split_detections():
    on = load_dataset("car-park", need("acfr_carpark"))
    off = load_dataset("car-park", need("acfr_carpark"), merge_within_m=0.0)
    # measured: 72 detections merged away on the shipped log
    assert on.counts["merged_split_detections"] >= 60
    assert off.n_obs - on.n_obs == on.counts["merged_split_detections"]
    assert off.counts["merged_split_detections"] == 0


@pytest.mark.slow
def test_carpark_fewer_spurious_landmarks():
    """Merging split reflectors and provisional landmarks (confirm_after=3).

    Measured: 29 landmarks (was 37), 13 of 15 beacons matched within 1.5 m, RMS 1.33 m
    (was 1.50; dead reckoning 2.13), final 3.1 m (was 4.6; DR 7.3).
    """
    ds = load_dataset("car-park", need("acfr_carpark"))
    m = run_dataset(ds, dataset_settings(ds)).metrics
    assert m["landmarks_mapped"] <= 32
    assert m["map"]["n_matched"] >= 12
    assert m["position"]["rmse_m"] < 0.8 * m["dead_reckoning"]["rmse_m"]
    assert m["position"]["final_m"] < 0.6 * m["dead_reckoning"]["final_m"]


# ---------------------------------------------------------------- MRCLAM per robot

#: Measured position RMSE / dead-reckoning RMSE with known ids (robots 1..5):
#: 0.35/4.99, 0.58/4.68, 0.17/6.58, 0.40/1.58, 2.17/5.91 m.
@pytest.mark.slow
@pytest.mark.parametrize("robot", [1, 2, 3, 4, 5])
def test_mrclam_known_ids_well_below_dead_reckoning(robot):
    ds = load_dataset("mrclam", need("mrclam_dataset1"), robot=robot, known_ids=True)
    m = run_dataset(ds, dataset_settings(ds, known_ids=True)).metrics
    assert m["map"]["n_matched"] == 15
    # worst measured ratio 0.37 (robot 5, an unobservable start-heading error)
    assert m["position"]["rmse_m"] < 0.5 * m["dead_reckoning"]["rmse_m"]


#: Unknown association, measured: 3.49/4.99, 1.18/4.68, 1.00/6.58, 8.29/1.58, 3.05/5.91.
#: The results hinge on a few association decisions (small setting changes move them
#: by metres), so the bound is only "below dead reckoning".
@pytest.mark.slow
@pytest.mark.parametrize("robot", [1, 2, 3, 5])
def test_mrclam_unknown_ids_below_dead_reckoning(robot):
    ds = load_dataset("mrclam", need("mrclam_dataset1"), robot=robot)
    m = run_dataset(ds, dataset_settings(ds)).metrics
    assert m["position"]["rmse_m"] < m["dead_reckoning"]["rmse_m"]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="issue 4 target not met: robot 4 with unknown "
                   "association matches a wrong tube at 138 s after an EKF heading "
                   "collapse (see docs/readme/datasets.md)")
def test_mrclam_robot4_unknown_ids_below_dead_reckoning():
    ds = load_dataset("mrclam", need("mrclam_dataset1"), robot=4)
    m = run_dataset(ds, dataset_settings(ds)).metrics
    assert m["position"]["rmse_m"] < m["dead_reckoning"]["rmse_m"]
