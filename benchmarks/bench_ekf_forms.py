"""Benchmark: consistency of the EKF's forms (standard, FEJ, right-invariant) when the
heading is uncertain by tens of degrees.

A robot starts with its heading drawn from N(0, σ0²) (the filter is told σ0), drives
200 steps past 20 landmarks (known ids) with small odometry noise
(:func:`slamnav.experiments.consistency.heading_unknown_drive`), and the pose NEES is
averaged over the seeds and the drive. A consistent filter's average is 3 (χ²(3));
the 95 % band of the final pose's average over M seeds is printed beside it. The NEES
is given twice: in x, y, θ (what ``slamnav`` reports) and in the invariant error's
coordinates ξ = log(X X̂⁻¹) (:func:`slamnav.metrics.invariant_pose_nees`: where the
invariant filter's Gaussian lives; for a large heading error a consistent filter's
x, y, θ NEES is bent upwards by the rotation).

    .venv/bin/python benchmarks/bench_ekf_forms.py                 # 40 seeds, ~2 min
    .venv/bin/python benchmarks/bench_ekf_forms.py --seeds 20 --sigmas 0.5

The χ²-band claim itself is tested in ``tests/test_slam_invariant.py``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy import stats

from slamnav.experiments.consistency import heading_unknown_drive

FORMS = {"standard": {}, "fej": {"fej": True}, "invariant": {"invariant": True}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--sigmas", type=float, nargs="+", default=[0.2, 0.5, 1.0],
                    help="start heading σ0, rad")
    a = ap.parse_args(argv)
    lo, hi = stats.chi2.ppf([0.025, 0.975], 3 * a.seeds) / a.seeds
    print(f"pose NEES, mean over {a.seeds} seeds; final pose's 95 % band "
          f"[{lo:.2f}, {hi:.2f}] (χ²(3) mean 3)")
    print(f"{'σ0 rad':>6} {'form':>10} {'final x,y,θ':>12} {'final ξ':>8} "
          f"{'drive x,y,θ':>12} {'drive ξ':>8} {'s':>6}")
    for s0 in a.sigmas:
        for name, form in FORMS.items():
            t0 = time.perf_counter()
            runs = [heading_unknown_drive(sd, s0, a.steps, **form) for sd in range(a.seeds)]
            A = np.array([r[0] for r in runs])
            B = np.array([r[1] for r in runs])
            print(f"{s0:>6.2f} {name:>10} {A[:, -1].mean():>12.2f} {B[:, -1].mean():>8.2f} "
                  f"{A.mean():>12.2f} {B.mean():>8.2f} {time.perf_counter() - t0:>6.1f}")


if __name__ == "__main__":
    main()
