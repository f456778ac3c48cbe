"""slamnav.viz.world: drawing a world and a scan with the object API."""

import numpy as np
from matplotlib.figure import Figure

from slamnav.config.world import ExplicitWorld, UShapeWorld
from slamnav.io.atomic import save_figure
from slamnav.models.presets import SENSOR_PRESETS, robot_preset, sensor_preset
from slamnav.viz.world import plot_scan, plot_world
from slamnav.world import build_world
from slamnav.errors import ConfigError

import pytest


def test_plot_world_draws_every_part(tmp_path):
    w = build_world(ExplicitWorld(landmarks=[(1, 1), (3, 3)], landmark_radii=[0.5, 0.0],
                                  segments=[(0, 5, 4, 5)], polygons=[[(6, 0), (8, 0), (7, 2)]]),
                    np.random.default_rng(0))
    fig = Figure()
    ax = fig.add_subplot()
    arts = plot_world(ax, w, show_ids=True)
    # walls, polygons, circles, landmarks, + one id label per landmark
    assert len(arts) == 4 + w.n_landmarks
    assert ax.get_xlim() == (w.bounds[0], w.bounds[2])
    save_figure(fig, tmp_path / "w.png")
    assert (tmp_path / "w.png").read_bytes()[:4] == b"\x89PNG"


def test_plot_scan_points_land_on_the_walls():
    w = build_world(UShapeWorld(), np.random.default_rng(0))
    from slamnav.models.laser import scan
    laser = SENSOR_PRESETS["lms200"]
    pose = np.array([-1.0, 0.0, 0.0])
    a, r = scan(np.random.default_rng(0), pose, w, laser)
    fig = Figure()
    ax = fig.add_subplot()
    pc = plot_scan(ax, pose, a, r)
    pts = pc.get_offsets()
    assert len(pts) == np.isfinite(r).sum() > 100
    assert np.all(np.abs(w.clearance(np.asarray(pts))) < 0.2)


def test_preset_lookup():
    assert robot_preset("b21r").radius_m == 0.2625
    assert sensor_preset("lms200").n_beams == 361
    with pytest.raises(ConfigError, match="did you mean 'lms200'"):
        sensor_preset("lms20")
