"""slamnav.models.laser (ray casting) and slamnav.models.features (point features)."""

import numpy as np
import pytest

from slamnav.config.sensor import SENSOR_PRESETS, LaserSettings
from slamnav.config.world import RandomLandmarksWorld, ThreeWallsWorld
from slamnav.geometry import angle_diff
from slamnav.models.features import extract_point_features, segment_scan
from slamnav.models.laser import beam_angles, scan
from slamnav.models.range_bearing import h_batch
from slamnav.models.sensors import observe
from slamnav.world import World, build_world

LMS = SENSOR_PRESETS["lms200"]
QUIET = LMS.model_copy(update={"sigma_range_m": 0.0})


def _pole_world(centres, radii, segments=None):
    return World(landmarks=np.asarray(centres, float), landmark_radii=np.asarray(radii, float),
                 segments=np.zeros((0, 4)) if segments is None else np.asarray(segments, float))


# --- scan -----------------------------------------------------------------------------

def test_lms200_beam_layout():
    a = beam_angles(LMS)
    assert a.shape == (361,) and a[0] == pytest.approx(-np.pi / 2) and a[-1] == pytest.approx(np.pi / 2)
    assert np.allclose(np.diff(a), np.radians(0.5))


def test_scan_of_a_wall_is_exact_without_noise():
    w = World(segments=np.array([[5.0, -100.0, 5.0, 100.0]]))
    a, r = scan(np.random.default_rng(0), np.zeros(3), w, QUIET)
    hit = np.abs(a) < np.arccos(5.0 / 80.0)
    assert np.allclose(r[hit], 5.0 / np.cos(a[hit]))
    assert np.all(np.isinf(r[~hit]))  # beyond 80 m: no return


def test_scan_respects_pose_offset_and_range_limits():
    w = _pole_world([[10.0, 0.5]], [0.5])
    laser = QUIET.model_copy(update={"offset_x_m": 3.78, "offset_y_m": 0.5, "range_mode_m": 8})
    a, r = scan(np.random.default_rng(0), np.zeros(3), w, laser)
    # the sensor sits at (3.78, 0.5): the pole's front is 10 - 0.5 - 3.78 m ahead
    assert np.min(r) == pytest.approx(10.0 - 0.5 - 3.78) and np.argmin(r) == 180
    a, r = scan(np.random.default_rng(0), np.array([-3.0, 0.0, 0.0]), w, laser)
    assert np.all(np.isinf(r))  # 8.72 m: beyond the 8 m mode
    close = laser.model_copy(update={"min_range_m": 7.0})
    a, r = scan(np.random.default_rng(0), np.zeros(3), w, close)
    assert np.all(np.isinf(r))  # 5.72..6.2 m: below the minimum range


def test_scan_noise_dropout_intensity_and_seed():
    w = _pole_world([[6.0, 0.0], [0.0, 6.0]], [0.3, 0.0])
    a, r, inten = scan(np.random.default_rng(1), np.zeros(3), w, LMS, return_intensity=True)
    refl = inten > 0
    assert refl.any() and np.all(np.abs(a[refl] - np.pi / 2) < 0.02)  # the post at +90°
    assert not np.any(refl & (np.abs(a) < 0.1))  # the pole is not reflective
    a2, r2 = scan(np.random.default_rng(1), np.zeros(3), w, LMS)
    assert np.array_equal(r, r2)
    wall = World(segments=np.array([[3.0, -50, 3.0, 50]]))
    drop = LMS.model_copy(update={"p_dropout": 0.3})
    lost = np.mean([np.isinf(scan(np.random.default_rng(s), np.zeros(3), wall, drop)[1][150:211]).mean()
                    for s in range(30)])
    assert lost == pytest.approx(0.3, abs=0.04)
    errs = np.concatenate([scan(np.random.default_rng(s), np.zeros(3), wall, LMS)[1][180] - np.array([3.0])
                           for s in range(400)])
    assert errs.std() == pytest.approx(LMS.sigma_beam_m, rel=0.1)


# --- segmentation and fitting ---------------------------------------------------------

def test_segment_scan_labels():
    a = np.radians(np.arange(8.0))
    r = np.array([5.0, 5.0, 5.0, 9.0, 9.0, np.inf, 9.0, 9.0])
    valid = np.isfinite(r)
    assert segment_scan(a, r, valid, 0.3).tolist() == [0, 0, 0, 1, 1, -1, 2, 2]


@pytest.mark.parametrize("centre, rho", [((8.0, 1.0), 0.3), ((4.0, -2.0), 0.15), ((15.0, 6.0), 0.4)])
def test_noise_free_pole_is_recovered(centre, rho):
    w = _pole_world([centre], [rho])
    a, r = scan(np.random.default_rng(0), np.zeros(3), w, QUIET)
    z, det = extract_point_features(a, r, QUIET, return_details=True)
    zt = h_batch(np.zeros(3), w.landmarks)[0]
    assert len(z) == 1
    # unknown radius: estimated from the angular width, quantised by the beam spacing
    assert abs(z[0, 0] - zt[0]) < 0.05 and abs(angle_diff(z[0, 1], zt[1])) < 0.003
    assert det["radius"][0] == pytest.approx(rho, abs=0.05)
    zk = extract_point_features(a, r, QUIET, radius_m=rho)
    assert abs(zk[0, 0] - zt[0]) < 0.01  # a known radius is better


def test_walls_are_not_point_features_and_hidden_poles_are_dropped():
    # a long wall, a pole in the clear, and a pole half hidden behind a nearer pole
    w = _pole_world([[6.0, 2.0], [10.0, -1.0], [5.0, -0.35]], [0.2, 0.3, 0.2],
                    segments=[[12.0, -30.0, 12.0, 30.0]])
    a, r = scan(np.random.default_rng(0), np.zeros(3), w, QUIET)
    z = extract_point_features(a, r, QUIET)
    zt = h_batch(np.zeros(3), w.landmarks)
    got = [int(np.argmin(np.abs(angle_diff(zt[:, 1], b)))) for b in z[:, 1]]
    assert sorted(got) == [0, 2]


def test_real_scan_conventions_acfr_style():
    """361 beams over 0..π (π/2 ahead), 81.9 = no return, reflector intensity 8192·k, a mask."""
    a = np.radians(np.arange(361) * 0.5)
    r = np.full(361, 81.9)
    inten = np.zeros(361)
    # a reflector at bearing 60°, 12 m: four reflective beams
    k = np.arange(118, 122)
    r[k], inten[k] = 12.0, 8192.0
    # a pole at 120° and 7 m, radius 0.2 (no intensity)
    psi = np.arcsin(0.2 / 7.0)
    for i in range(361):
        d = a[i] - np.radians(120.0)
        if abs(d) < psi:
            r[i] = 7.0 * np.cos(d) - np.sqrt(0.04 - (7.0 * np.sin(d)) ** 2)
    laser = LaserSettings(reflector_radius_m=0.0)
    z, det = extract_point_features(a, r, laser, intensity=inten, return_details=True)
    assert len(z) == 2
    zr = z[det["reflector"]][0]
    assert zr[0] == pytest.approx(12.0) and zr[1] == pytest.approx(np.radians(59.75), abs=1e-9)
    zc = z[~det["reflector"]][0]
    assert zc[0] == pytest.approx(7.0, abs=0.05) and zc[1] == pytest.approx(np.radians(120.0), abs=0.004)
    # masking the pole's beams removes it (and keeps the reflector)
    mask = np.abs(a - np.radians(120.0)) > np.radians(5)
    z2 = extract_point_features(a, r, laser, intensity=inten, mask=mask)
    assert len(z2) == 1 and z2[0, 0] == pytest.approx(12.0)
    only = laser.model_copy(update={"feature_kind": "reflectors"})
    assert len(extract_point_features(a, r, only, intensity=inten)) == 1


def test_empty_scan():
    z = extract_point_features(np.linspace(0, 1, 10), np.full(10, np.inf), LMS)
    assert z.shape == (0, 2)


# --- the acceptance check -----------------------------------------------------

def _visible_poles(pose, w, laser, max_r=30.0):
    """Poles fully in view: clear sight of their whole width plus 2.5 beams each side,
    standing out from what is behind them by more than the extractor's cluster_jump_m,
    at least 3 beams wide, inside the scan and within max_r."""
    a, res = beam_angles(laser), laser.resolution_rad
    z = h_batch(pose, w.landmarks, laser.offset)
    r0, row = w.raycast(pose[:2], pose[2] + a, laser.range_max_m)
    out = []
    for i, (rr, b) in enumerate(z):
        rho = w.landmark_radii[i]
        if rho <= 0 or rr > max_r or rr <= rho:
            continue
        psi = np.arcsin(rho / rr)
        if abs(b) > 0.5 * laser.fov_rad - psi - 3 * res or 2 * psi < 3 * res:
            continue
        inner = np.abs(a - b) < psi - 0.1 * res
        near = (np.abs(a - b) < psi + 2.5 * res) & ~inner
        if np.all(row[inner] == i) and not np.any(r0[near] < rr - rho + laser.cluster_jump_m):
            out.append(i)
    return np.array(out, int), z


def recovery_rate(preset: str, walls: bool, n_seeds: int):
    """Acceptance measurement: (visible poles, recovered within 3σ, spurious features).

    40 poles (r 0.1-0.4 m) in 30 m × 30 m, optionally three walls with reflector posts;
    the scanner at (-3.75, 0) with a random heading; a pole counts as recovered when a
    feature lies within 3σ (the preset's feature σ) of its true range AND bearing.
    """
    from slamnav.models.sensors import associate_features
    laser = SENSOR_PRESETS[preset]
    sr, sb = laser.feature_sigma_range_m, laser.feature_sigma_bearing_rad
    max_r = min(30.0, laser.range_max_m - 1.0)
    pose_xy = (-3.75, 0.0)  # between two of the three walls
    total = good = spurious = 0
    for seed in range(n_seeds):
        rng = np.random.default_rng(seed)
        w = build_world(RandomLandmarksWorld(n=40, area=(-15, -15, 15, 15), radius_range_m=(0.1, 0.4),
                                             min_separation_m=1.0, keepout=[pose_xy]), rng)
        if walls:  # add three walls carrying reflector posts
            tw = build_world(ThreeWallsWorld(area=(-15, -15, 15, 15)), rng)
            w = World(landmarks=np.vstack([w.landmarks, tw.landmarks]),
                      landmark_radii=np.concatenate([w.landmark_radii, tw.landmark_radii]),
                      segments=tw.segments, bounds=w.bounds)
        pose = np.array([*pose_xy, rng.uniform(-np.pi, np.pi)])
        vis, zt = _visible_poles(pose, w, laser, max_r)
        a, r, inten = scan(rng, pose, w, laser, return_intensity=True)
        z = extract_point_features(a, r, laser, intensity=inten)
        spurious += int(np.sum(associate_features(pose, w, laser, z) < 0))
        for i in vis:
            total += 1
            if len(z):
                ok = (np.abs(z[:, 0] - zt[i, 0]) <= 3 * sr) & \
                    (np.abs(angle_diff(z[:, 1], zt[i, 1])) <= 3 * sb)
                good += bool(ok.any())
    return total, good, spurious


@pytest.mark.parametrize("preset", ["lms200", "lms200_8m"])
@pytest.mark.parametrize("walls", [False, True])
def test_lms200_features_recover_95_percent_within_3_sigma(preset, walls):
    total, good, spurious = recovery_rate(preset, walls, 60)
    assert total > (200 if preset == "lms200" else 80)
    assert good / total >= 0.95
    assert spurious <= 0.01 * total


def test_observe_with_a_laser_gives_features_with_true_ids():
    rng = np.random.default_rng(5)
    w = build_world(RandomLandmarksWorld(n=30, area=(-12, -12, 12, 12), radius_range_m=(0.15, 0.35),
                                         keepout=[(0, 0)]), rng)
    n_feat = n_spur = 0
    for _ in range(20):
        z, ids = observe(rng, np.array([0.0, 0.0, rng.uniform(-np.pi, np.pi)]), w, LMS)
        n_feat += len(z)
        n_spur += int(np.sum(ids < 0))
        assert set(ids[ids >= 0].tolist()) <= set(w.landmark_ids.tolist())
    assert n_feat > 100 and n_spur / n_feat < 0.02
