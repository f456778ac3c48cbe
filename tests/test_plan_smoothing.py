"""Supercover line of sight and shortcuts."""

import numpy as np
import pytest

from slamnav.planning.smoothing import (path_length, segment_clear, segments_clear,
                                        shortcut_path, supercover)


@pytest.mark.parametrize("seed", range(3))
def test_supercover_contains_every_cell_a_dense_sampling_touches(seed):
    rng = np.random.default_rng(seed)
    for _ in range(25):
        p, q = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
        cov = {tuple(c) for c in supercover(p, q, 0.0, 0.0, 0.3)}
        t = np.linspace(0, 1, 2001)[:, None]
        pts = p + t * (q - p)
        cells = np.floor(pts[:, ::-1] / 0.3 + 0.5).astype(int)
        assert {tuple(c) for c in cells} <= cov
        # and no cell is far from the segment (only cells the segment meets)
        centres = np.array(sorted(cov))[:, ::-1] * 0.3
        u, w = q - p, centres - p
        d = np.abs(u[0] * w[:, 1] - u[1] * w[:, 0]) / np.hypot(*u)
        assert d.max() <= 0.3 * np.sqrt(2) / 2 + 1e-9


def test_supercover_through_a_corner_takes_all_four_cells():
    cov = {tuple(c) for c in supercover(np.array([0.0, 0.0]), np.array([1.0, 1.0]), 0, 0, 1)}
    assert {(0, 1), (1, 0)} <= cov


def test_batched_check_agrees_with_single_check():
    rng = np.random.default_rng(5)
    free = rng.random((30, 30)) > 0.02
    P, Q = rng.uniform(-0.2, 3.2, (400, 2)), rng.uniform(-0.2, 3.2, (400, 2))
    P[:100] = np.round(P[:100], 1) + 0.05  # exact corners
    Q[:100] = np.round(Q[:100], 1) + 0.05
    a = segments_clear(free, P, Q, 0.0, 0.0, 0.1)
    b = np.array([segment_clear(free, p, q, 0.0, 0.0, 0.1) for p, q in zip(P, Q)])
    assert np.array_equal(a, b) and 0.05 < a.mean() < 0.95


def test_shortcut_straightens_a_staircase_and_respects_obstacles():
    free = np.ones((20, 20), bool)
    stair = np.array([[i // 2 + i % 2, i // 2] for i in range(20)], float) * 1.0  # x, y
    out = shortcut_path(stair, free, 0.0, 0.0, 1.0)
    assert len(out) == 2 and path_length(out) < path_length(stair)
    free[5:8, 3:7] = False  # rows 5-7 (y), cols 3-6 (x): in the straight line's way
    route = np.array([[0, 0], [0, 10], [10, 10.0]])
    out = shortcut_path(route, free, 0.0, 0.0, 1.0)
    assert path_length(out) <= path_length(route) + 1e-12
    for p, q in zip(out[:-1], out[1:]):
        assert segment_clear(free, p, q, 0.0, 0.0, 1.0)
    assert np.allclose(out[0], route[0]) and np.allclose(out[-1], route[-1])


def test_drop_collinear_keeps_the_route_and_its_corners():
    from slamnav.planning.smoothing import drop_collinear
    pts = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 3], [1, 3.0]])
    out = drop_collinear(pts)
    assert np.array_equal(out, [[0, 0], [2, 0], [2, 3], [1, 3]])
    assert path_length(out) == pytest.approx(path_length(pts))
    # a reversal is a corner, not a straight continuation
    assert len(drop_collinear(np.array([[0, 0], [2, 0], [1, 0.0]]))) == 3


def test_greedy_fallback_is_valid_and_shorter():
    rng = np.random.default_rng(9)
    free = rng.random((40, 40)) > 0.04
    free[0, :] = True
    free[:, 39] = True
    # a clear route: along the bottom row, then up the right column
    route = np.array([[x, 0.0] for x in range(40)] + [[39.0, y] for y in range(1, 40)])
    for mv in (400, 3):  # full DP, then the greedy fallback
        out = shortcut_path(route, free, 0.0, 0.0, 1.0, max_vertices=mv)
        assert path_length(out) <= path_length(route) + 1e-9
        assert all(segment_clear(free, p, q, 0.0, 0.0, 1.0) for p, q in zip(out[:-1], out[1:]))
