"""slamnav.models.sensors.observe and slamnav.config.sensor."""

import numpy as np
import pytest

from slamnav.config import Settings, load_settings
from slamnav.config.sensor import (SENSOR_PRESETS, LaserSettings, RangeBearingSettings,
                                   SensorSettings)
from slamnav.errors import ConfigError
from slamnav.geometry import angle_diff
from slamnav.models.range_bearing import h_batch
from slamnav.models.sensors import observe, visible
from slamnav.world import World


def _ring(n=36, radius=5.0):
    a = np.linspace(-np.pi, np.pi, n, endpoint=False)
    return World(landmarks=radius * np.column_stack([np.cos(a), np.sin(a)]),
                 landmark_ids=100 + np.arange(n))


def test_field_of_view_and_range():
    w = World(landmarks=np.array([[3.0, 0.0], [0.0, 3.0], [-3.0, 0.0], [9.0, 0.0], [0.05, 0.0],
                                  [3.0, 2.8], [3.0, 3.2]]))
    s = RangeBearingSettings(fov_rad=np.pi / 2, max_range_m=8.0, min_range_m=0.1)
    mask, z = visible(np.zeros(3), w, s)
    assert mask.tolist() == [True, False, False, False, False, True, False]
    assert np.allclose(z[:, 0], np.hypot(*w.landmarks.T))


def test_noise_free_observations_equal_h():
    w = _ring()
    s = RangeBearingSettings(fov_rad=2 * np.pi, sigma_range_m=0.0, sigma_bearing_rad=0.0)
    pose = np.array([0.5, -0.3, 2.9])
    z, ids = observe(np.random.default_rng(0), pose, w, s)
    assert len(z) == 36 and sorted(ids.tolist()) == list(range(100, 136))
    expect = h_batch(pose, w.landmarks[w.landmark_index(ids)])
    assert np.allclose(z, expect)
    assert np.all(z[:, 1] >= -np.pi) and np.all(z[:, 1] < np.pi)


def test_offset_sensor_uses_the_mount():
    w = World(landmarks=np.array([[10.0, 0.0]]))
    s = RangeBearingSettings(sigma_range_m=0.0, sigma_bearing_rad=0.0, max_range_m=20,
                             offset_x_m=3.78, offset_y_m=0.5)
    z, _ = observe(np.random.default_rng(0), np.zeros(3), w, s)
    assert z[0, 0] == pytest.approx(np.hypot(10 - 3.78, 0.5))
    assert z[0, 1] == pytest.approx(np.arctan2(-0.5, 10 - 3.78))


def test_noise_statistics():
    w = World(landmarks=np.array([[4.0, 1.0]]))
    s = RangeBearingSettings(sigma_range_m=0.1, sigma_bearing_rad=0.02)
    rng = np.random.default_rng(3)
    zt = h_batch(np.zeros(3), w.landmarks)[0]
    e = np.array([observe(rng, np.zeros(3), w, s)[0][0] - zt for _ in range(4000)])
    assert e.mean(axis=0) == pytest.approx([0, 0], abs=0.006)
    assert e.std(axis=0) == pytest.approx([0.1, 0.02], rel=0.05)


def test_detection_probability_and_false_alarms():
    w = _ring()
    s = RangeBearingSettings(fov_rad=2 * np.pi, p_detect=0.7, false_alarms_per_scan=2.0)
    rng = np.random.default_rng(4)
    n_true = n_fa = 0
    for _ in range(300):
        z, ids = observe(rng, np.zeros(3), w, s)
        n_true += np.sum(ids >= 0)
        n_fa += np.sum(ids == -1)
        fa = z[ids == -1]
        assert np.all((fa[:, 0] >= s.min_range_m) & (fa[:, 0] <= s.max_range_m))
    assert n_true / (300 * 36) == pytest.approx(0.7, abs=0.02)
    assert n_fa / 300 == pytest.approx(2.0, abs=0.2)


def test_occlusion_by_wall_and_pole():
    w = World(landmarks=np.array([[6.0, 0.0], [3.0, 0.0], [0.0, 6.0], [-6.0, 0.0]]),
              landmark_radii=np.array([0.0, 0.5, 0.0, 0.0]),
              segments=np.array([[-1.0, 3.0, 1.0, 3.0]]))
    s = RangeBearingSettings(fov_rad=2 * np.pi, sigma_range_m=0, sigma_bearing_rad=0)
    _, ids = observe(np.random.default_rng(0), np.zeros(3), w, s)
    # the point behind the pole and the one behind the wall are hidden; the pole is seen
    assert sorted(ids.tolist()) == [1, 3]
    s2 = s.model_copy(update={"occlusion": False})
    _, ids = observe(np.random.default_rng(0), np.zeros(3), w, s2)
    assert sorted(ids.tolist()) == [0, 1, 2, 3]


def test_bearings_near_pi_behind_the_robot():
    w = World(landmarks=np.array([[-5.0, 0.01], [-5.0, -0.01]]))
    s = RangeBearingSettings(fov_rad=2 * np.pi, sigma_range_m=0, sigma_bearing_rad=0)
    z, ids = observe(np.random.default_rng(0), np.zeros(3), w, s)
    zz = dict(zip(ids.tolist(), z[:, 1]))
    assert abs(angle_diff(zz[0], np.pi)) < 0.01 and abs(angle_diff(zz[1], -np.pi)) < 0.01


def test_same_seed_same_scan():
    w = _ring()
    s = RangeBearingSettings(p_detect=0.8, false_alarms_per_scan=1.0)
    a = observe(np.random.default_rng(9), np.zeros(3), w, s)
    b = observe(np.random.default_rng(9), np.zeros(3), w, s)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_empty_world():
    z, ids = observe(np.random.default_rng(0), np.zeros(3), World(), RangeBearingSettings())
    assert z.shape == (0, 2) and ids.shape == (0,)


# --- settings -------------------------------------------------------------------------

class _S(Settings):
    sensor: SensorSettings = RangeBearingSettings()


def test_presets_and_kinds():
    lms = SENSOR_PRESETS["lms200"]
    assert isinstance(lms, LaserSettings)
    assert lms.fov_rad == pytest.approx(np.pi) and lms.n_beams == 361 and lms.range_max_m == 80
    assert SENSOR_PRESETS["lms200_8m"].range_max_m == 8 and SENSOR_PRESETS["lms200_8m"].sigma_beam_m == 0.015
    assert LaserSettings(resolution_deg=0.25, fov_rad=np.radians(100)).n_beams == 401
    vp = SENSOR_PRESETS["victoria_park"]
    assert np.allclose(vp.offset, [3.78, 0.5, 0.0])
    assert RangeBearingSettings().offset is None
    # a preset alone picks the kind
    s = load_settings(_S, {"sensor": {"preset": "lms200", "resolution_deg": 1.0}})
    assert isinstance(s.sensor, LaserSettings) and s.sensor.n_beams == 181
    s = load_settings(_S, {"sensor": {"kind": "range_bearing", "max_range_m": 4}})
    assert s.sensor.max_range_m == 4


@pytest.mark.parametrize("data, words", [
    ({"kind": "range_bearing", "fov_rad": 7.0}, "less than or equal"),
    ({"kind": "range_bearing", "fov_rad": 0.0}, "greater than 0"),
    ({"kind": "range_bearing", "p_detect": 1.5}, "less than or equal to 1"),
    ({"kind": "range_bearing", "min_range_m": 9.0}, "max_range_m must exceed"),
    ({"kind": "range_bearing", "sigma_range_m": -0.1}, "greater than or equal"),
    ({"kind": "laser", "resolution_deg": 0.3}, "0.25, 0.5 or 1.0"),
    ({"kind": "laser", "range_mode_m": 30}, "8 or 80"),
    ({"kind": "laser", "p_dropout": 2}, "less than or equal to 1"),
    ({"kind": "sonar"}, "range_bearing"),
    ({"preset": "lms300"}, "lms200"),
    ({"kind": "range_bearing", "max_rnge_m": 3}, "unknown key"),
])
def test_bad_sensor_settings(data, words):
    with pytest.raises(ConfigError) as ei:
        load_settings(_S, {"sensor": data}, source="s.toml")
    assert str(ei.value).startswith("s.toml: sensor") and words in str(ei.value)
