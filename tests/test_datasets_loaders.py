"""Real-dataset loaders on the shipped data (skipped, with the reason, where absent)."""

import numpy as np
import pytest

from slamnav.datasets import export_log, load_dataset
from slamnav.datasets.mrclam import detect_swaps
from slamnav.datasets.odometry import dead_reckoning
from slamnav.metrics import trajectory_errors
from slamnav.io.eventlog import read_log
from slamnav.types import Landmark, Obs, Odom, Param, Truth

from conftest import need  # the shared data-dir helper


_CACHE = {}


def mrclam(robot, **kw):
    key = (robot, tuple(sorted(kw.items())))
    if key not in _CACHE:
        _CACHE[key] = load_dataset("mrclam", need("mrclam_dataset1"), robot=robot,
                                   known_ids=True, **kw)
    return _CACHE[key]


def _odoms(ds):
    return [r for r in ds.records if isinstance(r, Odom)]


def _time_ordered(ds):
    t = [r.t for r in ds.records if not isinstance(r, Param)]
    return bool(np.all(np.diff(t) >= 0))


# ---------------------------------------------------------------- Victoria Park

@pytest.fixture(scope="module")
def vp():
    return load_dataset("victoria-park", need("victoria_park"))


def test_vp_counts_and_conventions(vp):
    c = vp.counts
    assert c["odometry_samples"] == 61945 and c["scans"] == 7249
    assert c["detections"] == 52974 and c["reversing_samples"] == 268
    # every detection is either an OBS or counted as dropped
    dropped = c["dropped_invalid"] + c["dropped_beyond_max_range"] + c["dropped_outside_odometry"]
    assert vp.n_obs + dropped == c["detections"]
    assert _time_ordered(vp)
    assert all(o.cov is not None and np.all(np.linalg.eigvalsh(o.cov) > 0) for o in _odoms(vp))
    b = np.array([r.bearing for r in vp.records if isinstance(r, Obs)])
    assert np.all(np.abs(b) <= np.pi / 2 + 1e-9)  # a front 180° laser
    assert all(r.id is None for r in vp.records if isinstance(r, Obs))
    assert vp.signatures is not None and len(vp.signatures) == vp.n_obs


def test_vp_start_at_first_gps_fix_heading_from_track(vp):
    assert np.allclose(vp.start_pose[:2], [-67.65, -41.71], atol=0.01)
    # public implementations: heading about 36 degrees
    assert abs(np.degrees(vp.start_pose[2]) - 36.0) < 3.0
    assert 1540 < vp.duration_s < 1560 and 3800 < vp.distance_m < 4400


def test_vp_gps_jumps_dropped_gaps_kept(vp):
    t = vp.truth.t
    assert vp.counts["gps_jumps_dropped"] > 0
    assert np.max(np.diff(t)) > 50.0              # the 58 s gap is a gap, not filled
    # no kept fix is a jump: consecutive kept fixes move at most ~ a car's speed
    v = np.hypot(*np.diff(vp.truth.xy, axis=0).T) / np.maximum(np.diff(t), 0.2)
    assert np.max(v) < 25.0


def test_vp_dead_reckoning_drift_matches_published(vp):
    # README: DR drifts ~26 m from GPS after 120 s. Our bound: 15-40 m at 120 s.
    t, p = dead_reckoning(vp.start_pose, _odoms(vp))
    t = np.r_[vp.start_t, t]
    p = np.vstack([vp.start_pose, p])
    tq, e, _ = trajectory_errors(t, p, vp.truth.t, vp.truth.poses(), vp.truth.th is not None)
    k = np.searchsorted(tq, vp.start_t + 120.0)
    assert 15.0 < e[k] < 40.0
    assert e[np.searchsorted(tq, vp.start_t + 30.0)] < 5.0


# ---------------------------------------------------------------- car park

def test_carpark_beacons_from_raw_scans():
    ds = load_dataset("car-park", need("acfr_carpark"))
    assert ds.counts["scans"] == 586 and ds.counts["odometry_samples"] == 5001
    assert ds.n_obs == ds.counts["beacon_detections"] > 300
    assert len(ds.truth.landmarks) == 15
    assert _time_ordered(ds)
    t, p = dead_reckoning(ds.start_pose, _odoms(ds))
    _, e, _ = trajectory_errors(np.r_[ds.start_t, t], np.vstack([ds.start_pose, p]),
                                ds.truth.t, ds.truth.poses(), ds.truth.th is not None)
    # README: dead reckoning ends ~8 m off GPS
    assert 4.0 < e[-1] < 12.0


def test_extract_reflectors_runs():
    from slamnav.datasets.carpark import reflector_laser
    from slamnav.models.features import extract_point_features
    ang = np.linspace(-np.pi / 2, np.pi / 2, 361)
    r = np.full(361, 10.0)
    inten = np.zeros(361)
    inten[180:183] = 8192     # straight ahead
    inten[10:12] = 8192
    r[10:12] = 40.0           # beyond max range: ignored
    z = extract_point_features(ang, r, reflector_laser(30.0), intensity=inten)
    assert z.shape == (1, 2) and np.isclose(z[0, 0], 10.0) and abs(z[0, 1] - ang[181]) < 1e-12


# ---------------------------------------------------------------- MRCLAM

@pytest.mark.parametrize("robot", [1, 2, 3, 4, 5])
def test_mrclam_every_robot(robot):
    ds = mrclam(robot)
    c = ds.counts
    assert c["measurements"] == (c["dropped_other_robots"] + c["dropped_unknown_barcodes"]
                                 + c["dropped_invalid"] + c["dropped_outside_groundtruth"]
                                 + c["landmark_sightings"])
    assert 0.15 < c["dropped_other_robots"] / c["measurements"] < 0.25  # README: 17-23 %
    ids = {r.id for r in ds.records if isinstance(r, Obs)}
    assert ids <= set(range(6, 21))
    assert np.allclose(ds.start_pose, [ds.truth.xy[0, 0], ds.truth.xy[0, 1], ds.truth.th[0]])
    assert _time_ordered(ds)


def test_mrclam_unknown_barcode_counted():
    total = sum(mrclam(r).counts["dropped_unknown_barcodes"] for r in (1, 2, 3, 4, 5))
    assert total == 3  # README: barcode 43 appears 3 times


def test_mrclam_erratum_detected_and_fixed():
    ds = mrclam(1)
    assert any("subjects 11 and 17" in n for n in ds.notes)
    ids = list(ds.truth.landmark_ids)
    # swapped back: subject 11 now holds the row the file gives subject 17
    assert np.allclose(ds.truth.landmarks[ids.index(11)], [0.03596156, -2.84396626])
    # and sightings now land on the surveyed positions
    ds2 = mrclam(1, fix_erratum=0)
    assert np.allclose(ds2.truth.landmarks[ids.index(11)], [3.15071999, 2.38294871])


def test_detect_swaps_synthetic():
    L = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    rng = np.random.default_rng(3)
    sight = {1: L[0] + rng.normal(0, 0.05, (20, 2)), 2: L[2] + rng.normal(0, 0.05, (20, 2)),
             3: L[1] + rng.normal(0, 0.05, (20, 2))}
    pairs = detect_swaps(sight, np.array([1, 2, 3]), L, 0.5)
    assert [(a, b) for a, b, _, _ in pairs] == [(2, 3)]
    assert detect_swaps({1: sight[1]}, np.array([1, 2, 3]), L, 0.5) == []


def test_mrclam_other_dataset_layout(tmp_path):
    """A synthetic MRCLAM folder with other subject numbers, 2 robots, no erratum."""
    rng = np.random.default_rng(5)
    (tmp_path / "Barcodes.dat").write_text("# hdr\n1 11\n2 22\n3 33\n4 44\n5 55\n")
    (tmp_path / "Landmark_Groundtruth.dat").write_text(
        "3 1.0 2.0 0 0\n4 4.0 -1.0 0 0\n5 -2.0 3.0 0 0\n")
    L = {33: (1.0, 2.0), 44: (4.0, -1.0), 55: (-2.0, 3.0)}
    for n in (1, 2):
        t = np.arange(0, 20.0, 0.02)
        (tmp_path / f"Robot{n}_Odometry.dat").write_text(
            "".join(f"{x:.2f} 0.1 0.05\n" for x in t))
        th = 0.05 * t
        x = np.cumsum(np.r_[0, 0.1 * np.cos(th[:-1]) * 0.02])
        y = np.cumsum(np.r_[0, 0.1 * np.sin(th[:-1]) * 0.02])
        (tmp_path / f"Robot{n}_Groundtruth.dat").write_text(
            "".join(f"{a:.2f} {b} {c} {d}\n" for a, b, c, d in zip(t, x, y, th)))
        rows = []
        for k in range(0, len(t), 50):
            for bc, (lx, ly) in L.items():
                r = np.hypot(lx - x[k], ly - y[k])
                b = np.arctan2(ly - y[k], lx - x[k]) - th[k]
                rows.append(f"{t[k]:.2f} {bc} {r} {np.arctan2(np.sin(b), np.cos(b))}\n")
            rows.append(f"{t[k]:.2f} {22 if n == 1 else 11} 2.0 0.1\n")  # the other robot
            rows.append(f"{t[k]:.2f} 99 2.0 0.1\n")                       # unknown barcode
        (tmp_path / f"Robot{n}_Measurement.dat").write_text("".join(rows))
    # these "ranges" are distances all around (no camera): as logged
    ds = load_dataset("mrclam", tmp_path, robot=2, known_ids=True, range_is_depth=0)
    assert ds.counts["dropped_other_robots"] == ds.counts["dropped_unknown_barcodes"] == 20
    assert ds.counts["unknown_barcodes"] == [99]
    assert {r.id for r in ds.records if isinstance(r, Obs)} == {3, 4, 5}
    assert any("no swapped" in n for n in ds.notes)


# ---------------------------------------------------------------- Freiburg

def test_freiburg_bad_lines_dropped_and_reported():
    ds = load_dataset("freiburg", need("freiburg_ekf_slam"), known_ids=True)
    c = ds.counts
    assert c["odometry_lines"] == 331
    assert c["dropped_bearing_outside_pi"] == 5 and c["dropped_negative_range"] == 1
    assert len(ds.notes) == 6 and all("dropped" in n for n in ds.notes)
    assert len(ds.truth.landmarks) == 9
    assert all(isinstance(r.id, int) for r in ds.records if isinstance(r, Obs))


def test_freiburg_strict_raises_with_line():
    from slamnav.errors import LogFormatError
    with pytest.raises(LogFormatError, match=r"sensor_data.dat:410"):
        load_dataset("freiburg", need("freiburg_ekf_slam"), strict=True)


def test_freiburg_dead_reckoning_ends_near_expected():
    ds = load_dataset("freiburg", need("freiburg_ekf_slam"))
    _, p = dead_reckoning(ds.start_pose, _odoms(ds))
    # noise-free-ish odometry already ends near the EKF answer (4.8, 4.9, 1.56)
    assert np.hypot(p[-1, 0] - 4.8, p[-1, 1] - 4.9) < 1.5


# ---------------------------------------------------------------- event log export

def test_export_log_round_trip(tmp_path):
    ds = mrclam(4)
    out = tmp_path / "log.txt"
    n = export_log(ds, out)
    recs = read_log(out)
    assert len(recs) == n
    odo = [r for r in recs if isinstance(r, Odom)]
    assert len(odo) == ds.n_odom and all(r.cov is not None for r in odo)
    assert np.allclose(odo[10].delta, _odoms(ds)[10].delta) and np.allclose(
        odo[10].cov, _odoms(ds)[10].cov)
    assert sum(isinstance(r, Landmark) for r in recs) == 15
    assert sum(isinstance(r, Truth) for r in recs) == len(ds.truth.t)
    assert sum(isinstance(r, Obs) and r.id is not None for r in recs) == ds.n_obs
