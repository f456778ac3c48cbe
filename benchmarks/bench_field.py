"""Benchmark: potential-field command and field image, slamnav vs PythonRobotics' algorithm.

Targets (issue 5): one command from 1,000 obstacles <= 0.1 ms; a 500x500 field image
<= 0.5 s.

The peer is PythonRobotics' PathPlanning/PotentialFieldPlanning (A. Sakai). Its code is
not on PyPI, so its published algorithm is re-implemented here faithfully (below,
``pr_*``): a grid over the map, and for every cell a Python loop that finds the NEAREST
obstacle only, a conic attraction 0.5*KP*hypot(...), and a repulsion
0.5*ETA*(1/d - 1/rr)^2 with d clamped at 0.1. A "command" of the peer is one step of
its grid descent evaluated on the fly: the potential of the 8 neighbour cells.
slamnav's command is :meth:`ObstacleSet.force` (all obstacles in range, Khatib's quadratic
attraction) plus :func:`field_command`; its image is :func:`field_grid` (U and ∇U).
Both run in the same process; the table gives the ratio.

    .venv/bin/python benchmarks/bench_field.py
    .venv/bin/python benchmarks/bench_field.py --peer-size 200   # quicker peer grid
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

# ------------------------------------------------------------------ the peer (faithful)
KP = 5.0
ETA = 100.0


def pr_attractive(x, y, gx, gy):
    return 0.5 * KP * np.hypot(x - gx, y - gy)


def pr_repulsive(x, y, ox, oy, rr):
    minid = -1
    dmin = float("inf")
    for i, _ in enumerate(ox):
        d = np.hypot(x - ox[i], y - oy[i])
        if dmin >= d:
            dmin = d
            minid = i
    dq = np.hypot(x - ox[minid], y - oy[minid])
    if dq <= rr:
        if dq <= 0.1:
            dq = 0.1
        return 0.5 * ETA * (1.0 / dq - 1.0 / rr) ** 2
    return 0.0


def pr_field(gx, gy, ox, oy, minx, miny, xw, yw, reso, rr):
    pmap = [[0.0 for _ in range(yw)] for _ in range(xw)]
    for ix in range(xw):
        x = ix * reso + minx
        for iy in range(yw):
            y = iy * reso + miny
            pmap[ix][iy] = pr_attractive(x, y, gx, gy) + pr_repulsive(x, y, ox, oy, rr)
    return pmap


PR_MOTION = [[1, 0], [0, 1], [-1, 0], [0, -1], [-1, -1], [-1, 1], [1, -1], [1, 1]]


def pr_command(x, y, gx, gy, ox, oy, reso, rr):
    """One peer step on the fly: the best of the 8 neighbour cells."""
    best, arg = float("inf"), None
    for dx, dy in PR_MOTION:
        p = pr_attractive(x + dx * reso, y + dy * reso, gx, gy) + \
            pr_repulsive(x + dx * reso, y + dy * reso, ox, oy, rr)
        if p < best:
            best, arg = p, (dx, dy)
    return arg


# ------------------------------------------------------------------ timing helpers

def _median_time(fn, reps: int, inner: int = 1) -> float:
    """Median wall-clock time per call (CPU time with --cpu)."""
    clock = time.process_time if CPU else time.perf_counter
    ts = []
    for _ in range(reps):
        t0 = clock()
        for _ in range(inner):
            fn()
        ts.append((clock() - t0) / inner)
    return statistics.median(ts)


CPU = False


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--obstacles", type=int, default=1000, help="for the command [1000]")
    ap.add_argument("--image-obstacles", type=int, default=50,
                    help="for the field image (the peer table's 50) [50]")
    ap.add_argument("--size", type=int, default=500, help="field image cells per side [500]")
    ap.add_argument("--peer-size", type=int, default=500,
                    help="peer image cells per side (smaller = quicker; the ratio is then "
                    "per cell) [500]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cpu", action="store_true",
                    help="time CPU (process) time instead of wall-clock (a loaded machine)")
    args = ap.parse_args(argv)
    global CPU
    CPU = args.cpu

    from slamnav.config.field import FieldSettings
    from slamnav.planning.potential_field import (ObstacleSet, _kernel, effective_radii,
                                                  field_command, field_grid)

    rng = np.random.default_rng(args.seed)
    s = FieldSettings(eta=20.0, xi=2.0, rho0_m=1.0, robot_radius_m=0.3)
    area = 50.0
    obs = rng.uniform(0, area, size=(args.obstacles, 2))
    radii = np.full(len(obs), s.obstacle_radius_m)
    prepared = ObstacleSet(obs, radii, s)  # once per map, as the navigator does
    goal = np.array([area - 1.0, area - 1.0])
    qs = rng.uniform(0, area, size=(256, 2))
    pose = np.array([qs[0, 0], qs[0, 1], 0.3])
    k = [0]

    def ours_cmd(compiled=None):
        q = qs[k[0] & 255]
        k[0] += 1
        f = prepared.force(q, goal, compiled=compiled)
        field_command(pose, f, s)

    def ours_cmd_full():
        # the closed-loop case: the map changed, so radii and the set are rebuilt too
        q = qs[k[0] & 255]
        k[0] += 1
        f = ObstacleSet(obs, effective_radii(len(obs), s), s).force(q, goal)
        field_command(pose, f, s)

    ox, oy = list(obs[:, 0]), list(obs[:, 1])

    def peer_cmd():
        q = qs[k[0] & 255]
        k[0] += 1
        pr_command(q[0], q[1], goal[0], goal[1], ox, oy, 0.5, 5.0)

    ours_cmd()  # compile (numba) outside the timing
    backend = "numba" if _kernel() is not None else "numpy"
    t_cmd = _median_time(ours_cmd, reps=30, inner=200)
    t_cmd_np = _median_time(lambda: ours_cmd(False), reps=30, inner=200)
    t_cmd_full = _median_time(ours_cmd_full, reps=30, inner=200)
    t_cmd_peer = _median_time(peer_cmd, reps=5, inner=3)

    # field image: 500 x 500 over 50 m (0.1 m cells), 50 point obstacles
    obs_i = rng.uniform(0, area, size=(args.image_obstacles, 2))
    r_i = np.full(len(obs_i), s.obstacle_radius_m)
    xs = np.linspace(0, area, args.size)
    ys = np.linspace(0, area, args.size)
    t_img = _median_time(lambda: field_grid(xs, ys, goal, obs_i, r_i, s), reps=5)
    t_img_g = _median_time(lambda: field_grid(xs, ys, goal, obs_i, r_i, s,
                                              with_gradient=True), reps=5)
    obs_k = rng.uniform(0, area, size=(1000, 2))
    t_img_1000 = _median_time(lambda: field_grid(xs, ys, goal, obs_k, np.full(1000, 0.15), s,
                                                 with_gradient=True), reps=3)
    n = args.peer_size
    reso = area / n
    t0 = time.perf_counter()
    pr_field(goal[0], goal[1], list(obs_i[:, 0]), list(obs_i[:, 1]), 0.0, 0.0, n, n, reso, 5.0)
    t_img_peer = time.perf_counter() - t0
    t_img_peer_500 = t_img_peer * (args.size / n) ** 2  # same per-cell cost
    measured = "measured" if n == args.size else f"measured at {n}x{n}, x{(args.size / n) ** 2:.2f}"

    rows = [
        (f"one command, {args.obstacles} obstacles ({backend})", t_cmd * 1e3,
         t_cmd_peer * 1e3, "ms", "<= 0.1 ms"),
        (f"one command, {args.obstacles} obstacles (numpy)", t_cmd_np * 1e3,
         t_cmd_peer * 1e3, "ms", "<= 0.1 ms"),
        (f"one command + map rebuild, {args.obstacles} obst.", t_cmd_full * 1e3,
         t_cmd_peer * 1e3, "ms", "<= 0.1 ms"),
        (f"{args.size}x{args.size} field U, {args.image_obstacles} obstacles", t_img,
         t_img_peer_500, "s", "<= 0.5 s"),
        (f"{args.size}x{args.size} field U+grad, {args.image_obstacles} obstacles", t_img_g,
         t_img_peer_500, "s", "<= 0.5 s"),
        (f"{args.size}x{args.size} field U+grad, 1000 obstacles", t_img_1000, math.nan, "s",
         ""),
    ]
    import os
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"# bench_field (seed {args.seed}, {'CPU' if CPU else 'wall-clock'} time, load "
          f"average {load:.1f} on {os.cpu_count()} cores); peer = PythonRobotics "
          f"potential_field_planning re-implemented faithfully here (not on PyPI); peer "
          f"image {measured}")
    print(f"{'case':48s} {'slamnav':>12s} {'peer (PR)':>12s} {'peer/slamnav':>13s}  target")
    for name, ours, peer, unit, target in rows:
        ratio = peer / ours if math.isfinite(peer) else math.nan
        ps = f"{peer:10.4g} {unit}" if math.isfinite(peer) else f"{'—':>12s}"
        rs = f"{ratio:12.0f}x" if math.isfinite(ratio) else f"{'—':>13s}"
        ok = ""
        if target:
            lim = float(target.split()[1])
            ok = "ok" if ours <= lim else "MISSED"
        print(f"{name:48s} {ours:10.4g} {unit} {ps} {rs}  {target} {ok}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
