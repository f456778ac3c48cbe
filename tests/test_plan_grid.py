"""Dead zones: radii, conservative marking, unknown space, input errors."""

import numpy as np
import pytest

from slamnav.config.planner import PlannerSettings
from slamnav.errors import InputError
from slamnav.planning.grid import build_grid, dead_radii


def test_dead_radius_adds_robot_margin_obstacle_and_k_sigma():
    s = PlannerSettings(robot_radius_m=0.3, margin_m=0.1, obstacle_radius_m=0.2, sigma_k=2.0)
    covs = np.array([np.diag([0.04, 0.01]), np.zeros((2, 2)), [[0.05, 0.04], [0.04, 0.05]]])
    r = dead_radii(covs, s)
    assert r == pytest.approx([0.6 + 2 * 0.2, 0.6, 0.6 + 2 * np.sqrt(0.09)])
    assert dead_radii(None, s, n=2) == pytest.approx([0.6, 0.6])


def test_free_cells_lie_entirely_outside_every_dead_disc():
    rng = np.random.default_rng(3)
    M = rng.uniform(0, 5, (8, 2))
    covs = np.array([np.eye(2) * v for v in rng.uniform(0, 0.02, 8)])
    s = PlannerSettings(resolution_m=0.1, robot_radius_m=0.2, margin_m=0.05, sigma_k=3.0)
    g = build_grid(M, covs, np.zeros(2), np.array([5.0, 5.0]), s)
    free = np.argwhere(~g.dead)
    # random points anywhere inside each free cell's square
    u = rng.uniform(-0.5, 0.5, (len(free), 2)) * g.resolution
    pts = g.cell_center(free) + u
    d = np.hypot(*(pts[:, None, :] - g.centers[None]).transpose(2, 0, 1))
    assert np.all(d >= g.radii[None] - 1e-12)
    # and a cell whose centre is inside a disc is dead
    centres = g.cell_center(np.argwhere(np.ones(g.shape, bool)))
    inside = (np.hypot(*(centres[:, None] - g.centers[None]).transpose(2, 0, 1))
              < g.radii[None]).any(axis=1)
    assert g.dead.ravel()[inside].all()


def test_grid_covers_start_goal_and_padding():
    s = PlannerSettings(resolution_m=0.25, padding_m=1.0, robot_radius_m=0.3, margin_m=0.0)
    g = build_grid(np.array([[2.0, 2.0]]), None, np.array([-3.0, 0.0]), np.array([4.0, 6.0]), s)
    x0, y0, x1, y1 = g.bounds
    assert x0 <= -3 - 1.3 + 0.25 and y1 >= 6 + 1.3 - 0.25
    assert g.contains(g.to_cell([-3.0, 0.0])) and g.contains(g.to_cell([4.0, 6.0]))


def test_unknown_space_blocked_or_free():
    seen = np.array([[0.0, 0.0], [1.0, 0.0]])
    base = dict(resolution_m=0.1, seen_radius_m=1.0, bounds=(-3, -3, 3, 3))
    gb = build_grid(np.zeros((0, 2)), None, np.zeros(2), np.ones(2),
                    PlannerSettings(unknown_space="blocked", **base), seen=seen)
    gf = build_grid(np.zeros((0, 2)), None, np.zeros(2), np.ones(2),
                    PlannerSettings(unknown_space="free", **base), seen=seen)
    assert not gf.dead.any()
    assert gb.dead[gb.to_cell([-2.5, 2.5])] and not gb.dead[gb.to_cell([0.5, 0.5])]
    assert (gb.seen == ~gb.dead).all()


def test_linked_posts_close_the_gaps_of_a_wall():
    posts = np.stack([np.zeros(7), np.arange(7.0)], axis=1)  # a wall x = 0, posts 1 m apart
    s = PlannerSettings(resolution_m=0.05, robot_radius_m=0.2, margin_m=0.0)
    g = build_grid(posts, None, np.array([-2.0, 3.5]), np.array([2.0, 3.5]), s)
    assert not g.dead[g.to_cell([0.0, 0.5])]
    g = build_grid(posts, None, np.array([-2.0, 3.5]), np.array([2.0, 3.5]),
                   s.model_copy(update={"link_distance_m": 1.05}))
    assert g.dead[g.to_cell([0.0, 0.5])] and g.dead[g.to_cell([0.15, 2.5])]


def test_bad_input_raises_input_error():
    s = PlannerSettings()
    with pytest.raises(InputError, match="non-finite"):
        build_grid(np.array([[np.nan, 0.0]]), None, np.zeros(2), np.ones(2), s)
    with pytest.raises(InputError, match="max_cells"):
        build_grid(np.zeros((0, 2)), None, np.zeros(2), np.array([1e4, 1e4]),
                   PlannerSettings(resolution_m=0.01, max_cells=10**6))
    with pytest.raises(Exception):
        PlannerSettings(bounds=(0, 0, -1, 1))
