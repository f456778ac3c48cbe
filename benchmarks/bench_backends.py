"""Benchmark: EKF vs iSAM2 vs batch Levenberg–Marquardt on the same logs (issue 16).

One run, side by side: time, ATE and mean pose NEES on simulated logs (known ids and
unknown ids), anchored and aligned ATE and pose NEES on MRCLAM Datasets 1 and 2 (known
ids, every robot) and position RMS on Victoria Park (against GPS, with the worst
stretch). The "GTSAM LM" column is an independent optimum: the log written as a g2o
graph with GTSAM ``BR`` landmark records (``slamnav convert log LOG --to g2o
--g2o-landmarks br``), read back with GTSAM's own ``readG2o`` and solved by GTSAM's
``LevenbergMarquardtOptimizer`` with default parameters: slamnav writes the file, GTSAM
builds the factors and noise models (the range-bearing ones then put inside the same
robust kernel as the back-ends', Huber by default, with ``cloneWithNewNoiseModel``).
"isam2-own" is isam2 associating with its own gating (no EKF).

    .venv/bin/python benchmarks/bench_backends.py                      # everything
    .venv/bin/python benchmarks/bench_backends.py --only synthetic --seeds 4 \
        --set sensor.sigma_range_m=0.1 --set sensor.sigma_bearing_rad=0.02
    .venv/bin/python benchmarks/bench_backends.py --only vp mrclam

Targets: known ids, batch ATE ≤ 1.02× the independent optimum, isam2 ≤ 1.05×, mean
pose NEES ≤ 6; unknown ids, isam2 mean ATE ≤ 0.9× the EKF's; MRCLAM known ids, isam2 no
worse than the EKF on any robot; Victoria Park isam2 ≤ 60 s, RMS vs GPS ≤ 3.0 m.
Needs the gtsam extra. Data: $SLAMNAV_DATA or ../shared/data.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("SLAMNAV_DATA", ROOT.parent / "shared" / "data"))


def independent_lm(records, sigma_r, sigma_b, smoother=None):
    """Poses (K, 3) of GTSAM's LM on the log's g2o graph read with readG2o.

    With ``smoother.kernel`` (the back-ends' default is Huber) every range-bearing factor
    readG2o made is given the same GTSAM robust noise model (``cloneWithNewNoiseModel``),
    so that both solve the same graph.
    """
    import gtsam

    from slamnav.config.slam import SlamSettings
    from slamnav.io.g2o import log_to_g2o

    with tempfile.TemporaryDirectory() as d:
        f = str(Path(d) / "g.g2o")
        s = SlamSettings(association="known", sigma_range_m=sigma_r, sigma_bearing_rad=sigma_b)
        log_to_g2o(records, f, s, landmarks="br")
        fg, vals = gtsam.readG2o(f, False)
    kernel = None if smoother is None else smoother.kernel
    if kernel in ("huber", "cauchy"):
        est = (gtsam.noiseModel.mEstimator.Huber if kernel == "huber"
               else gtsam.noiseModel.mEstimator.Cauchy).Create(smoother.kernel_k)
        for i in range(fg.size()):
            f = fg.at(i)
            if isinstance(f, gtsam.BearingRangeFactor2D):
                fg.replace(i, f.cloneWithNewNoiseModel(
                    gtsam.noiseModel.Robust.Create(est, f.noiseModel())))
    fg.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(), gtsam.noiseModel.Isotropic.Sigma(3, 1e-6)))
    res = gtsam.LevenbergMarquardtOptimizer(fg, vals).optimize()
    n = sum(1 for k in res.keys() if gtsam.Symbol(k).chr() == 0)
    return np.array([[res.atPose2(i).x(), res.atPose2(i).y(), res.atPose2(i).theta()]
                     for i in range(n)])


def key_rows(records, times):
    """Rows of ``times`` that are keyframes (steps without a scan are composed away)."""
    from slamnav.config.slam import SlamSettings
    from slamnav.smoothing import build_graph
    kt = build_graph(records, SlamSettings(association="known")).key_t
    return np.searchsorted(times, kt)


def _ate(poses, truth):
    return float(np.sqrt(np.mean(np.sum((poses[:, :2] - truth[:, :2]) ** 2, axis=1))))


def synthetic(scenario: str, seeds, duration: float, sets=()):
    from slamnav.config.scenario import load_scenario
    from slamnav.experiments.runners import slam_metrics
    from slamnav.simulation import simulate
    from slamnav.smoothing import run_backend

    import tomllib
    over = {"duration_s": duration}
    for kv in sets:
        k, v = kv.split("=", 1)
        over[k] = tomllib.loads(f"v = {v}")["v"]
    print(f"\nSimulated logs: {scenario}, {duration:g} s, seeds {seeds[0]}..{seeds[-1]}, "
          f"settings {over}")
    rows = {"known": [], "unknown": []}
    for seed in seeds:
        sc = load_scenario(scenario, over)
        sim = simulate(sc, seed=seed)
        for mode in ("known", "unknown"):
            known = mode == "known"
            recs = sim.log_records(with_ids=known)
            base = sc.slam.model_copy(update={"association": "known" if known else "jcbb"})
            r = {"seed": seed}
            for b in ("ekf", "isam2", "batch"):
                t0 = time.perf_counter()
                run = run_backend(recs, base.model_copy(update={"backend": b}))
                wall = time.perf_counter() - t0
                m = slam_metrics(run, sim.times, sim.poses, sim.world, sim.obs_true_ids,
                                 known).metrics
                r[b] = (m["ate_rmse_m"], m["mean_pose_nees"], wall)
                r[b + "_poses"] = run.poses
            if not known:
                # isam2 gating against its own estimate and marginals, no EKF
                own = base.model_copy(update={"backend": "isam2", "smoother": base.smoother.
                                              model_copy(update={"association": "backend"})})
                t0 = time.perf_counter()
                run = run_backend(recs, own)
                wall = time.perf_counter() - t0
                m = slam_metrics(run, sim.times, sim.poses, sim.world, sim.obs_true_ids,
                                 False).metrics
                r["isam2-own"] = (m["ate_rmse_m"], m["mean_pose_nees"], wall)
            if known:
                t0 = time.perf_counter()
                ref = independent_lm(recs, sc.sensor.sigma_range_m, sc.sensor.sigma_bearing_rad,
                                     base.smoother)
                rows_k = key_rows(recs, sim.times)
                r["lm"] = (_ate(ref, sim.poses[rows_k]), None, time.perf_counter() - t0)
                # the ratios compare keyframe poses only (the independent graph has no others)
                r["kf"] = {b: _ate(r[b + "_poses"][rows_k], sim.poses[rows_k])
                           for b in ("ekf", "isam2", "batch")}
            rows[mode].append(r)
    for mode, rs in rows.items():
        cols = ["ekf", "isam2", "batch"] + (["lm"] if mode == "known" else ["isam2-own"])
        print(f"\n{mode} ids | " + " | ".join(f"{c} ATE m / NEES / s" for c in cols))
        for r in rs:
            cells = []
            for c in cols:
                a, n, w = r[c]
                cells.append(f"{a:.4f} / {'-' if n is None else f'{n:.2f}'} / {w:.1f}")
            print(f"seed {r['seed']} | " + " | ".join(cells))
        mean = {c: float(np.mean([r[c][0] for r in rs])) for c in cols}
        nees = {c: float(np.mean([r[c][1] for r in rs])) for c in cols if c != "lm"}
        print("mean | " + " | ".join(f"{mean[c]:.4f} / "
                                     f"{nees.get(c, float('nan')):.2f} / -" for c in cols))
        if mode == "known":
            kf = {b: float(np.mean([r["kf"][b] for r in rs])) for b in ("ekf", "isam2", "batch")}
            print(f"ratios to the independent GTSAM LM (keyframe ATE; 'lm' column is at "
                  f"keyframes): batch {kf['batch'] / mean['lm']:.4f}, isam2 "
                  f"{kf['isam2'] / mean['lm']:.4f} (targets 1.02, 1.05); "
                  f"EKF {kf['ekf'] / mean['lm']:.3f}")
        else:
            print(f"isam2 / EKF mean ATE: {mean['isam2'] / mean['ekf']:.3f} (target <= 0.9); "
                  f"isam2 with its own gating / EKF: {mean['isam2-own'] / mean['ekf']:.3f}")


def _dataset_row(name, path, backend, robot=None, known=False, extra=None):
    from slamnav.datasets import load_dataset
    from slamnav.datasets.runner import dataset_settings, run_dataset

    t0 = time.perf_counter()
    ds = load_dataset(name, path, robot=robot, known_ids=known)
    st = dataset_settings(ds, {"backend": backend, **(extra or {})}, known_ids=known)
    res = run_dataset(ds, st)
    wall = time.perf_counter() - t0
    ev = ds.truth.reference().evaluate(res.run.times, res.run.poses, covs=res.run.pose_covs,
                                       initial_pose=st.initial_pose)
    tq, err = ev.t, np.hypot(ev.err[:, 0], ev.err[:, 1])  # position error at the estimate's times
    # worst 100 s stretch: the largest mean error over a 100 s window
    worst, at = 0.0, float("nan")
    for t in tq[:: max(1, tq.size // 400)]:
        sel = (tq >= t) & (tq < t + 100.0)
        if sel.sum() > 5 and err[sel].mean() > worst:
            worst, at = float(err[sel].mean()), float(t - tq[0])
    nees = np.asarray(ev.nees, float)
    nees = nees[np.isfinite(nees)]
    return {"rmse": res.metrics["ate_rmse_m"], "aligned": res.metrics["ate_aligned_rmse_m"],
            "nees_median": float(np.median(nees)) if nees.size else float("nan"),
            "max": float(err.max()),
            "max_at": float(tq[np.argmax(err)] - tq[0]), "worst100": worst, "worst_at": at,
            "slam_s": res.metrics["slam_wall_s"], "cpu_s": res.metrics["slam_cpu_s"],
            "wall_s": wall}


def mrclam(robots, datasets=(1, 2)):
    """Every robot of MRCLAM Datasets 1 and 2, known ids: EKF, isam2, batch."""
    print("\nMRCLAM, known ids: anchored ATE m / aligned ATE m / pose NEES median / SLAM CPU s")
    print("dataset robot | ekf | isam2 | batch | isam2 / ekf (anchored)")
    for d in datasets:
        p = DATA / f"mrclam_dataset{d}"
        if not p.is_dir():
            print(f"MRCLAM: {p} absent, skipped")
            continue
        for r in robots:
            row = {b: _dataset_row("mrclam", p, b, robot=r, known=True)
                   for b in ("ekf", "isam2", "batch")}
            cells = " | ".join(f"{x['rmse']:.3f} / {x['aligned']:.3f} / {x['nees_median']:.2f}"
                               f" / {x['cpu_s']:.1f}" for x in row.values())
            print(f"D{d} r{r} | {cells} | {row['isam2']['rmse'] / row['ekf']['rmse']:.3f}")


def victoria_park():
    p = DATA / "victoria_park"
    if not p.is_dir():
        print(f"\nVictoria Park: {p} absent, skipped")
        return
    print("\nVictoria Park (nn association, EKF front-end for isam2), against GPS")
    print("backend | RMS m | max m (at s) | worst 100 s mean m (from s) | SLAM wall s | "
          "SLAM CPU s | load+SLAM+score wall s")
    for b in ("ekf", "isam2"):
        r = _dataset_row("victoria-park", p, b)
        print(f"{b} | {r['rmse']:.2f} | {r['max']:.1f} ({r['max_at']:.0f}) | "
              f"{r['worst100']:.2f} ({r['worst_at']:.0f}) | {r['slam_s']:.1f} | "
              f"{r['cpu_s']:.1f} | {r['wall_s']:.1f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=["synthetic", "mrclam", "vp"],
                    default=["synthetic", "mrclam", "vp"])
    ap.add_argument("--scenario", default="thesis-40")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--duration", type=float, default=130.0)
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override, e.g. --set sensor.sigma_range_m=0.1")
    ap.add_argument("--robots", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--datasets", type=int, nargs="+", default=[1, 2], choices=[1, 2],
                    help="MRCLAM datasets")
    a = ap.parse_args()
    try:
        import gtsam  # noqa: F401
    except ImportError:
        print("bench_backends needs the gtsam extra: pip install 'slamnav[gtsam]'",
              file=sys.stderr)
        return 2
    if "synthetic" in a.only:
        synthetic(a.scenario, list(range(a.seeds)), a.duration, a.sets)
    if "mrclam" in a.only:
        mrclam(a.robots, a.datasets)
    if "vp" in a.only:
        victoria_park()
    return 0


if __name__ == "__main__":
    sys.exit(main())
