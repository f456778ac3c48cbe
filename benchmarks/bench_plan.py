"""Benchmark: exact grid DP (slamnav) vs the Robotics Toolbox's DistanceTransformPlanner.

Targets (issue 6): exact DP on a 500x500 grid <= 0.3 s, >= 10x faster than RTB's
DistanceTransformPlanner in the same run; routes within 2% of the any-angle shortest
path around the inflated obstacles.

Both planners get the SAME occupancy grid (random discs, then a 1-cell inflation) and
the same 8-connected Euclidean metric. slamnav: ``cost_to_go`` (CSR graph built with
numpy + scipy.sparse.csgraph.dijkstra) + ``extract_path``; RTB (``pip install
roboticstoolbox-python``, the ``bench`` extra): ``plan()`` + ``query()``. The table
prints the median times and their ratio, and how many cells of RTB's distance map
are larger than the exact cost-to-go (its brush-fire sweeps stopping early).

    .venv/bin/python benchmarks/bench_plan.py
    .venv/bin/python benchmarks/bench_plan.py --size 300 --repeat 3 --grids 10
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from slamnav.config.planner import PlannerSettings
from slamnav.planning import any_angle_reference, plan_route
from slamnav.planning.dp import cost_to_go, extract_path
from slamnav.planning.stagewise import solve_stagewise


def random_grid(rng, n, n_discs=None, inflate=1):
    """Occupancy grid (n, n) bool (True = obstacle): random discs, inflated by cells."""
    from scipy.ndimage import binary_dilation

    n_discs = n_discs if n_discs is not None else max(4, int(0.6 * n))
    occ = np.zeros((n, n), bool)
    yy, xx = np.mgrid[0:n, 0:n]
    for _ in range(n_discs):
        cx, cy = rng.uniform(0, n, 2)
        r = rng.uniform(0.01, 0.025) * n
        occ |= (xx - cx) ** 2 + (yy - cy) ** 2 < r * r
    if inflate:
        occ = binary_dilation(occ, iterations=inflate)
    k = max(2, n // 50)
    occ[:k, :k] = False
    occ[-k:, -k:] = False
    return occ


def _timeit(fn, repeat):
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def slamnav_plan(occ, start, goal):
    V, nxt = cost_to_go(~occ, goal, 1.0, 8, return_predecessors=True)
    return V, extract_path(nxt, start)


def rtb_plan(occ, start, goal, query=True):
    from roboticstoolbox import DistanceTransformPlanner

    dx = DistanceTransformPlanner(occ.astype(np.uint8), goal=(goal[1], goal[0]),
                                  metric="euclidean")
    dx.plan()
    # query raises NoPathError when the start cannot reach the goal
    path = dx.query(start=(start[1], start[0])) if query else None
    return dx.distancemap, path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=500)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--grids", type=int, default=30, help="100x100 grids for the "
                    "optimality check")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    n = args.size
    occ = random_grid(rng, n)
    start, goal = (n - 1, n - 1), (0, 0)
    try:
        import roboticstoolbox  # noqa: F401
        have_rtb = True
    except ImportError as exc:  # pragma: no cover - depends on the machine
        have_rtb = False
        print(f"RTB not available ({exc}); pip install roboticstoolbox-python")
    slamnav_plan(occ, start, goal)  # warm-up (imports)
    t_s, (V, path) = _timeit(lambda: slamnav_plan(occ, start, goal), args.repeat)
    t_sw, _ = _timeit(lambda: solve_stagewise(~occ, start, goal, 1.0, 3), args.repeat)
    print(f"\n{n}x{n} random grid, {occ.mean():.1%} occupied (1-cell inflation), "
          f"start {start} -> goal {goal}; median of {args.repeat}")
    print("| planner | time [s] | ratio (RTB / this) | route cost [cells] |")
    print("|---|---|---|---|")
    rows = [("slamnav exact DP (8-conn, csgraph)", t_s, V[start]),
            ("slamnav stage-wise DP (fan 3)", t_sw, None)]
    t_r = None
    if have_rtb:
        rtb_plan(occ, start, goal)
        t_r, (D, rpath) = _timeit(lambda: rtb_plan(occ, start, goal), args.repeat)
        rows.append(("RTB DistanceTransformPlanner (plan + query)", t_r,
                     float(D[start[0], start[1]])))
    for name, t, c in rows:
        ratio = "" if t_r is None else f"{t_r / t:.1f}x"
        print(f"| {name} | {t:.4f} | {ratio} | {'' if c is None else f'{c:.3f}'} |")
    if have_rtb:
        fin = np.isfinite(V)
        worse = np.sum(D[fin] > V[fin] + 1e-3)
        print(f"\nRTB distance map vs exact cost-to-go on this grid: {worse} of {fin.sum()} "
              f"reachable cells larger by > 1e-3 (max {np.nanmax(D[fin] - V[fin]):.3f})")
        subopt = 0
        for _ in range(args.grids):
            o = random_grid(rng, 100)
            Vs, _ = slamnav_plan(o, (99, 99), (0, 0))
            Dr, _ = rtb_plan(o, (99, 99), (0, 0), query=False)
            f = np.isfinite(Vs)
            subopt += bool(np.any(Dr[f] > Vs[f] + 1e-3))
        print(f"100x100 random grids where RTB's map is above the exact cost-to-go somewhere: "
              f"{subopt} of {args.grids}")
    # route quality: plan_route on a landmark map vs the any-angle reference
    print("\nplan_route on random landmark maps (20x20 m, 0.04 m cells = 500x500 grid):")
    print("| seed | route [m] | any-angle ref [m] | ratio | grid+DP+smoothing [s] |")
    print("|---|---|---|---|---|")
    ratios = []
    for seed in range(5):
        r2 = np.random.default_rng(100 + seed)
        M = r2.uniform(0, 18, (30, 2))
        s = PlannerSettings(resolution_m=0.04, robot_radius_m=0.3, margin_m=0.1,
                            obstacle_radius_m=0.2, padding_m=0.0, bounds=(-1, -1, 19, 19))
        t0 = time.perf_counter()
        res = plan_route(M, None, np.array([-0.5, -0.5]), np.array([18.5, 18.5]), s)
        dt = time.perf_counter() - t0
        ref, _ = any_angle_reference(M, res.grid.radii, [-0.5, -0.5], [18.5, 18.5])
        if res.reached and math.isfinite(ref):
            ratios.append(res.length_m / ref)
            print(f"| {seed} | {res.length_m:.3f} | {ref:.3f} | {res.length_m / ref:.4f} | "
                  f"{dt:.3f} |")
        else:
            print(f"| {seed} | {res.status} | {ref:.3f} | | {dt:.3f} |")
    if ratios:
        print(f"worst ratio {max(ratios):.4f} (target <= 1.02)")


if __name__ == "__main__":
    main()
