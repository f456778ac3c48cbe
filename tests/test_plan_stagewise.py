"""The thesis' stage-wise DP: its recursion, its limits, its place beside the exact DP."""

import itertools
import math

import numpy as np
import pytest

from slamnav.config.planner import PlannerSettings
from slamnav.planning import plan_route
from slamnav.planning.dp import cost_to_go
from slamnav.planning.stagewise import solve_stagewise, transitions


def _brute_force_stage_paths(free, start, end, fan, res):
    """Every sequence of one cell per column from start to end (tiny grids)."""
    H, W = free.shape
    (sr, sc), (er, ec) = start, end
    best = math.inf
    n = ec - sc
    tr = {j: (L, mid) for j, L, mid in transitions(fan)}
    for rows in itertools.product(range(H), repeat=n - 1):
        seq = [sr, *rows, er]
        L = 0.0
        for k in range(n):
            j = seq[k + 1] - seq[k]
            if j not in tr or not free[seq[k], sc + k] or not free[seq[k + 1], sc + k + 1]:
                L = math.inf
                break
            if any(not (0 <= seq[k] + a < H) or not free[seq[k] + a, sc + k + b]
                   for a, b in tr[j][1]):
                L = math.inf
                break
            L += tr[j][0] * res
        best = min(best, L)
    return best


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("fan", [1, 2])
def test_stage_recursion_equals_brute_force_over_stage_paths(seed, fan):
    rng = np.random.default_rng(seed)
    free = rng.random((4, 6)) > 0.3
    free[1, 0] = free[2, 5] = True
    sol = solve_stagewise(free, (1, 0), (2, 5), 0.5, fan)
    bf = _brute_force_stage_paths(free, (1, 0), (2, 5), fan, 0.5)
    assert sol.value[1, 0] == pytest.approx(bf) if math.isfinite(bf) else \
        math.isinf(sol.value[1, 0])
    if math.isfinite(bf):
        cells = sol.cells
        assert tuple(cells[0]) == (1, 0) and tuple(cells[-1]) == (2, 5)
        assert np.all(np.diff(cells[:, 1]) == 1)  # one stage per step


@pytest.mark.parametrize("flip", [False, True])
@pytest.mark.parametrize("transpose", [False, True])
def test_stagewise_is_never_shorter_than_exact_and_works_in_every_direction(flip, transpose):
    rng = np.random.default_rng(42)
    free = rng.random((25, 40)) > 0.15
    s, e = (12, 0), (10, 39)
    if transpose:
        free, s, e = free.T, s[::-1], e[::-1]
    if flip:
        s, e = e, s
    free[s] = free[e] = True
    sol = solve_stagewise(free, s, e, 0.1, 2)
    exact = cost_to_go(free, e, 0.1, 16)
    assert sol.axis == (0 if transpose else 1)
    if np.isfinite(sol.value[s]):
        assert sol.value[s] >= exact[s] - 1e-9
        assert tuple(sol.cells[0]) == s and tuple(sol.cells[-1]) == e
        assert free[sol.cells[:, 0], sol.cells[:, 1]].all()


def test_open_space_stagewise_equals_exact():
    free = np.ones((20, 30), bool)
    sol = solve_stagewise(free, (5, 2), (12, 27), 0.1, 1)
    assert sol.value[5, 2] == pytest.approx(cost_to_go(free, (12, 27), 0.1, 8)[5, 2])


def _u_posts():
    # a U open towards -x: the robot starts inside and must first go back (-x)
    xs = np.arange(0.0, 4.01, 0.25)
    top = np.stack([xs, np.full_like(xs, 2.0)], axis=1)
    bot = np.stack([xs, np.full_like(xs, -2.0)], axis=1)
    ys = np.arange(-2.0, 2.01, 0.25)
    back = np.stack([np.full_like(ys, 4.0), ys], axis=1)
    return np.vstack([top, bot, back])


def test_u_that_must_be_left_backwards_is_reported_not_faked():
    M = _u_posts()
    s = PlannerSettings(resolution_m=0.05, robot_radius_m=0.25, margin_m=0.05,
                        method="stagewise")
    start, goal = np.array([2.0, 0.0]), np.array([7.0, 0.0])
    r = plan_route(M, None, start, goal, s)
    assert r.status == "no_path" and r.reason == "stagewise_cannot_represent"
    assert "--method grid" in r.message and len(r.path) == 0
    g = plan_route(M, None, start, goal, s.model_copy(update={"method": "grid"}))
    assert g.status == "reached" and g.path[:, 0].min() < 0.0


def test_stagewise_route_on_a_random_map_is_valid_and_smoothed():
    rng = np.random.default_rng(2)
    M = rng.uniform(1, 9, (12, 2))
    s = PlannerSettings(resolution_m=0.05, robot_radius_m=0.25, method="stagewise",
                        stage_fan=2)
    r = plan_route(M, None, np.zeros(2), np.array([10.0, 10.0]), s)
    e = plan_route(M, None, np.zeros(2), np.array([10.0, 10.0]),
                   s.model_copy(update={"method": "grid"}))
    assert r.status == "reached"
    assert r.raw_length_m >= e.raw_length_m * (1 - 1e-9) - 0.2  # different move sets
    pts = np.vstack([np.linspace(p, q, 200) for p, q in zip(r.path[:-1], r.path[1:])])
    d = np.hypot(*(pts[:, None] - M[None]).transpose(2, 0, 1)) - r.grid.radii[None]
    assert d.min() >= -1e-9
