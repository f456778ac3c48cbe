"""Exact grid DP: brute force on tiny grids, csgraph Dijkstra on random grids."""

import itertools
import math

import numpy as np
import pytest

from slamnav.planning.dp import (cost_to_go, descend_value, extract_path, moves,
                                 value_iteration)


def _edges_loop(free, res, conn):
    """The grid graph built cell by cell with Python loops (independent of dp.py's
    vectorised construction)."""
    H, W = free.shape
    E = {}
    for r, c in itertools.product(range(H), range(W)):
        if not free[r, c]:
            continue
        for dr, dc, L, mid in moves(conn):
            rr, cc = r + dr, c + dc
            if not (0 <= rr < H and 0 <= cc < W) or not free[rr, cc]:
                continue
            if all(0 <= r + a < H and 0 <= c + b < W and free[r + a, c + b] for a, b in mid):
                E.setdefault((r, c), []).append(((rr, cc), math.hypot(dr, dc) * res))
    return E


def _brute_force(free, target, res, conn):
    """Shortest distance to target by enumerating every simple path (tiny grids)."""
    E = _edges_loop(free, res, conn)
    H, W = free.shape
    best = np.full((H, W), np.inf)
    best[target] = 0.0

    def dfs(v, length, visited):
        # walk away from the target; every simple path from it is enumerated once
        if length < best[v]:
            best[v] = length
        for u, w in E.get(v, []):
            if u not in visited:
                visited.add(u)
                dfs(u, length + w, visited)
                visited.remove(u)

    if free[target]:
        dfs(target, 0.0, {target})
    return best


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("conn", [8, 16])
def test_cost_to_go_equals_brute_force_on_tiny_grids(seed, conn):
    rng = np.random.default_rng(seed)
    free = rng.random((3, 4)) > 0.25
    free[1, 1] = True
    V = cost_to_go(free, (1, 1), 0.5, conn)
    B = _brute_force(free, (1, 1), 0.5, conn)
    assert np.array_equal(np.isinf(V), np.isinf(B))
    assert np.allclose(V[np.isfinite(V)], B[np.isfinite(B)], rtol=0, atol=1e-12)


def _dijkstra_csgraph_loop(free, target, res, conn):
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import dijkstra

    H, W = free.shape
    rows, cols, w = [], [], []
    for (r, c), out in _edges_loop(free, res, conn).items():
        for (rr, cc), L in out:
            rows.append(r * W + c)
            cols.append(rr * W + cc)
            w.append(L)
    g = coo_matrix((w, (rows, cols)), shape=(H * W, H * W)).tocsr()
    return dijkstra(g, indices=target[0] * W + target[1]).reshape(H, W)


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("conn", [8, 16])
def test_value_iteration_and_cost_to_go_equal_csgraph_dijkstra(seed, conn):
    rng = np.random.default_rng(100 + seed)
    free = rng.random((17, 23)) > 0.3
    target = (8, 11)
    free[target] = True
    ref = _dijkstra_csgraph_loop(free, target, 0.1, conn)
    for V in (cost_to_go(free, target, 0.1, conn), value_iteration(free, target, 0.1, conn)):
        assert np.array_equal(np.isinf(V), np.isinf(ref))
        assert np.allclose(V[np.isfinite(V)], ref[np.isfinite(ref)], atol=1e-9)


def test_value_satisfies_bellman_equation_and_paths_realise_it():
    rng = np.random.default_rng(7)
    free = rng.random((30, 30)) > 0.25
    target = (15, 15)
    free[target] = True
    V, nxt = cost_to_go(free, target, 0.2, 8, return_predecessors=True)
    # one more Bellman sweep changes nothing: V is its fixed point
    V2 = value_iteration(free, target, 0.2, 8, max_iter=None)
    assert np.allclose(np.nan_to_num(V, posinf=-1), np.nan_to_num(V2, posinf=-1))
    reach = np.argwhere(np.isfinite(V))
    for r, c in reach[rng.choice(len(reach), 10, replace=False)]:
        for cells in (extract_path(nxt, (r, c)), descend_value(V, free, (r, c), 8, 0.2)):
            assert tuple(cells[0]) == (r, c) and tuple(cells[-1]) == target
            assert free[cells[:, 0], cells[:, 1]].all()
            steps = np.diff(cells, axis=0)
            assert np.abs(steps).max() <= 1
            L = np.hypot(*steps.T).sum() * 0.2
            assert L == pytest.approx(V[r, c], abs=1e-9)


def test_unreachable_and_blocked_target_are_inf():
    free = np.ones((9, 9), bool)
    free[3:6, 3:6] = False
    free[4, 4] = True  # an enclosed pocket (diagonals through corners allowed, so a ring)
    free[2:7, 2] = free[2:7, 6] = free[2, 2:7] = free[6, 2:7] = False
    free[3:6, 3:6] = False
    free[4, 4] = True
    V = cost_to_go(free, (4, 4), 1.0)
    assert np.isinf(V[0, 0]) and V[4, 4] == 0.0
    assert np.isinf(cost_to_go(free, (2, 2), 1.0)).all()


def test_knight_moves_need_their_intermediate_cells_free():
    free = np.ones((3, 3), bool)
    free[0, 1] = False  # blocks the knight move (0,0)->(1,2) and the straight ones
    V16 = cost_to_go(free, (1, 2), 1.0, 16)
    assert V16[0, 0] == pytest.approx(1 + math.sqrt(2))  # down, then diagonal
    free[0, 1] = True
    assert cost_to_go(free, (1, 2), 1.0, 16)[0, 0] == pytest.approx(math.sqrt(5))
