"""Benchmark: consistency of the EKF's forms (standard, FEJ, right-invariant) when the
heading is uncertain by tens of degrees.

A robot starts with its heading drawn from N(0, σ0²) (the filter is told σ0), drives
200 steps past 20 landmarks (known ids) with small odometry noise, and the pose NEES is
averaged over the seeds and the drive. A consistent filter's average is 3 (χ²(3));
the 95 % band of the final pose's average over M seeds is printed beside it. The NEES
is given twice: in x, y, θ (what ``slamnav`` reports) and in the invariant error's
coordinates ξ = log(X X̂⁻¹) (where the invariant filter's Gaussian lives; for a large
heading error a consistent filter's x, y, θ NEES is bent upwards by the rotation).

    .venv/bin/python benchmarks/bench_ekf_forms.py                 # 40 seeds, ~2 min
    .venv/bin/python benchmarks/bench_ekf_forms.py --seeds 20 --sigmas 0.5

The χ²-band claim itself is tested in ``tests/test_slam_invariant.py``.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy import stats

from slamnav.config.slam import SlamSettings
from slamnav.geometry import wrap_angle
from slamnav.models.motion import odometry_step
from slamnav.slam import EkfSlam
from slamnav.types import Odom

FORMS = {"standard": {}, "fej": {"fej": True}, "invariant": {"invariant": True}}
_J = np.array([[0.0, -1.0], [1.0, 0.0]])


def invariant_nees(pose, cov, x) -> float:
    """Pose NEES in the right-invariant coordinates: ξ = log(X X̂⁻¹) (SE(2)), P_ξ =
    T⁻¹ P T⁻ᵀ with δ = T ξ, T = I plus the heading column J p̂."""
    th = wrap_angle(x[2] - pose[2])
    c, s = math.cos(th), math.sin(th)
    a, b = (s / th, (1 - c) / th) if abs(th) > 1e-9 else (1.0, 0.0)
    rho = np.linalg.solve([[a, -b], [b, a]], x[:2] - np.array([[c, -s], [s, c]]) @ pose[:2])
    xi = np.r_[rho, th]
    T = np.eye(3)
    T[:2, 2] = _J @ pose[:2]
    P = np.linalg.solve(T, np.linalg.solve(T, cov).T)
    return float(xi @ np.linalg.solve(P, xi))


def drive(seed: int, sigma0: float, steps: int, form: dict):
    """NEES per step in x, y, θ and in ξ (two arrays of ``steps``)."""
    rng = np.random.default_rng(seed)
    L = rng.uniform(-10, 10, (20, 2))
    x = np.array([0.0, 0.0, rng.normal(0, sigma0)])
    e = EkfSlam(SlamSettings(association="known", sigma_range_m=0.1, sigma_bearing_rad=0.02,
                             kernels="numpy", initial_pose_std=(0.0, 0.0, sigma0), **form))
    Q = np.diag([0.02 ** 2, 0.01 ** 2, 0.01 ** 2])
    a, b = np.empty(steps), np.empty(steps)
    for k in range(steps):
        d = np.array([0.3, 0.0, 0.06 if (k // 60) % 2 == 0 else -0.03])
        x = np.array(odometry_step(*x, *(d + rng.multivariate_normal(np.zeros(3), Q)))[:3])
        e.predict(Odom(k + 1.0, d, Q))
        rel = L - x[:2]
        br = wrap_angle(np.arctan2(rel[:, 1], rel[:, 0]) - x[2])
        vis = np.flatnonzero((np.hypot(rel[:, 0], rel[:, 1]) < 6) & (np.abs(br) < 1.0))
        if vis.size:
            r = np.hypot(rel[vis, 0], rel[vis, 1]) + rng.normal(0, 0.1, vis.size)
            z = np.c_[r, wrap_angle(br[vis] + rng.normal(0, 0.02, vis.size))]
            e.update(k + 1.0, z, vis.tolist())
        err = e.pose - x
        err[2] = wrap_angle(err[2])
        a[k] = err @ np.linalg.solve(e.pose_cov, err)
        b[k] = invariant_nees(e.pose, e.pose_cov, x)
    return a, b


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
            runs = [drive(sd, s0, a.steps, form) for sd in range(a.seeds)]
            A = np.array([r[0] for r in runs])
            B = np.array([r[1] for r in runs])
            print(f"{s0:>6.2f} {name:>10} {A[:, -1].mean():>12.2f} {B[:, -1].mean():>8.2f} "
                  f"{A.mean():>12.2f} {B.mean():>8.2f} {time.perf_counter() - t0:>6.1f}")


if __name__ == "__main__":
    main()
