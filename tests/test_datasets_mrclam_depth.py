"""MRCLAM ranges are camera depths: ``range_is_depth`` and :func:`depth_to_range`."""

import numpy as np
import pytest

from slamnav.datasets import load_dataset
from slamnav.datasets.mrclam import depth_to_range
from slamnav.datasets.mrclam_sim import write_mrclam_like
from slamnav.errors import InputError
from slamnav.types import Obs

from conftest import need

# no calibration pass: these tests are about the ranges only
FIXED = {"omega_scale": 1.0, "odom_tau_s": 0.0}


def test_depth_to_range_is_the_distance_of_a_point_in_the_camera_frame():
    rng = np.random.default_rng(3)
    p = rng.uniform([0.5, -4.0], [9.0, 4.0], size=(200, 2))     # x forward, y left
    depth, bearing = p[:, 0], np.arctan2(p[:, 1], p[:, 0])
    np.testing.assert_allclose(depth_to_range(depth, bearing), np.hypot(*p.T), rtol=1e-12)
    np.testing.assert_allclose(depth_to_range([2.0], [0.0]), [2.0])


def _obs(ds):
    o = [r for r in ds.records if isinstance(r, Obs)]
    return np.array([r.t for r in o]), np.array([r.range for r in o]), \
        np.array([r.bearing for r in o])


def test_loader_converts_logged_depths_back_to_the_distances(tmp_path):
    # a simulated recording of distances, rewritten here as the camera's depths
    write_mrclam_like(tmp_path, np.random.default_rng(5), duration_s=60.0, gross_frac=0.0,
                      range_is_depth=0)
    f = tmp_path / "Robot1_Measurement.dat"
    m = np.loadtxt(f)
    dist = m[:, 2].copy()
    m[:, 2] = m[:, 2] * np.cos(m[:, 3])
    np.savetxt(f, m, fmt=["%.2f", "%d", "%.6f", "%.5f"])
    _, r_as_logged, _ = _obs(load_dataset("mrclam", tmp_path, known_ids=True,
                                          range_is_depth=0, **FIXED))
    ds = load_dataset("mrclam", tmp_path, known_ids=True, **FIXED)      # the default
    t, r, b = _obs(ds)
    # each loaded sighting is a file row (same time and bearing): its distance is back
    want = {(round(tt, 2), round(bb, 5)): d for tt, bb, d in zip(m[:, 0], m[:, 3], dist)}
    back = np.array([want[(round(tt, 2), round(bb, 5))] for tt, bb in zip(t, b)])
    assert len(r) == len(r_as_logged) > 50
    np.testing.assert_allclose(r, back, atol=2e-5)
    # as logged, every sighting off the axis is short by r(1 - cos b)
    assert np.all(r_as_logged <= r + 1e-9)
    assert np.max(r - r_as_logged) > 0.05
    assert any("depth / cos(bearing)" in n for n in ds.notes)


def test_range_is_depth_rejects_a_non_number(tmp_path):
    write_mrclam_like(tmp_path, np.random.default_rng(1), duration_s=20.0)
    with pytest.raises(InputError, match="range_is_depth"):
        load_dataset("mrclam", tmp_path, range_is_depth="yes", **FIXED)
    for k in ("range_is_depth", "fix_erratum"):         # switches: 0 or 1
        with pytest.raises(InputError, match="must be 0 or 1"):
            load_dataset("mrclam", tmp_path, **{k: 2}, **FIXED)
    for bad in (2.0, float("nan"), float("inf")):
        with pytest.raises(InputError, match="range_offset_m"):
            load_dataset("mrclam", tmp_path, range_offset_m=bad, **FIXED)


def _range_error_vs_bearing(ds):
    """Measured minus Vicon distance, and the bearing (inliers only)."""
    t, r, b = _obs(ds)
    g = ds.truth
    x, y = np.interp(t, g.t, g.xy[:, 0]), np.interp(t, g.t, g.xy[:, 1])
    ids = np.array([o.id for o in ds.records if isinstance(o, Obs)])
    lm = dict(zip(g.landmark_ids.tolist(), g.landmarks))
    p = np.array([lm[i] for i in ids])
    e = r - np.hypot(p[:, 0] - x, p[:, 1] - y)
    ok = np.abs(e - np.median(e)) < 0.5
    return e[ok], b[ok]


@pytest.mark.parametrize("robot", [3])
def test_dataset1_ranges_are_depths_against_vicon(robot):
    """As logged, the range error falls off with the bearing like −r(1 − cos b) ≈ −r b²/2;
    converted, it does not depend on the bearing (diagnosis against Vicon)."""
    folder = need("mrclam_dataset1")
    e0, b0 = _range_error_vs_bearing(load_dataset("mrclam", folder, robot=robot,
                                                  known_ids=True, range_is_depth=0, **FIXED))
    e1, b1 = _range_error_vs_bearing(load_dataset("mrclam", folder, robot=robot,
                                                  known_ids=True, **FIXED))   # the default
    q0 = np.polyfit(b0, e0, 2)[0]
    q1 = np.polyfit(b1, e1, 2)[0]
    assert q0 < -1.0            # measured: -1.43 (m/rad²) as logged
    assert abs(q1) < 0.4        # measured: +0.09 converted
    centre, edge = np.abs(b1) < 0.1, np.abs(b1) > 0.4
    assert abs(np.median(e1[edge]) - np.median(e1[centre])) < 0.05
    assert np.std(e1) < 0.6 * np.std(e0)


def test_simulated_camera_logs_depths_with_its_offset(tmp_path):
    """The simulator's camera logs what MRCLAM's does, (distance + offset)·cos(bearing):
    the loader's default conversion leaves the offset and no bearing dependence; as
    logged the error falls off with the bearing like −r(1 − cos b)."""
    write_mrclam_like(tmp_path, np.random.default_rng(2), duration_s=300.0, gross_frac=0.0,
                      sigma_range_m=0.0, sigma_bearing_rad=0.0, range_offset_m=0.2)
    # no gross errors here: the helper's inlier cut keeps every sighting
    e1, b1 = _range_error_vs_bearing(load_dataset("mrclam", tmp_path, known_ids=True,
                                                  **FIXED))
    e0, b0 = _range_error_vs_bearing(load_dataset("mrclam", tmp_path, known_ids=True,
                                                  range_is_depth=0, **FIXED))
    assert len(e1) > 200 and np.max(np.abs(b1)) > 0.4
    assert abs(np.median(e1) - 0.2) < 0.03           # the offset (2 % range noise)
    assert abs(np.polyfit(b1, e1, 2)[0]) < 0.3
    assert np.polyfit(b0, e0, 2)[0] < -1.0
    # a camera calibration the user knows: subtracted after the conversion
    ds = load_dataset("mrclam", tmp_path, known_ids=True, range_offset_m=0.2, **FIXED)
    e2, _ = _range_error_vs_bearing(ds)
    assert abs(np.median(e2)) < 0.03
    assert any("range offset 0.2 m subtracted" in n for n in ds.notes)
