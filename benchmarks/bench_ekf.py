"""Benchmark: EKF-SLAM update cost, slamnav vs the Robotics Toolbox for Python (RTB).

Targets (issue 3): one observation update at n = 1,000 landmarks <= 2 ms; a full step at
n = 20 with 10 observations <= 0.2 ms. Measured side by side in one run:

* slamnav ``EkfSlam.update`` with ONE known-id observation (in-place rank-2 update of
  the preallocated P; compiled with numba when installed), and with a batch of 10
  observations (time per observation);
* the textbook numpy variants on the same P: ``P -= K @ PHt.T`` (with temporaries) and
  a dense ``(I - KH) P`` (O(N³), run up to n = 1,000);
* RTB's ``EKF.step()`` in SLAM mode (``pip install roboticstoolbox-python``, the
  ``bench`` extra), which absorbs one observation per step, with its default Joseph
  form (up to n = 1,000: it is O(N³)) and with ``joseph=False``. Its state is injected
  with all n landmarks already mapped.

Times are medians of repeated runs (``min`` columns: the fastest run, less sensitive to
other jobs on a shared machine); the ratio column is peer / slamnav. ``np pass`` is one
plain numpy read-and-write pass over the active P (``np.add(P, 0, out=P)``), measured in
the same run: the memory-bandwidth yardstick (slamnav's update touches only the upper
triangle, half of that traffic).

    .venv/bin/python benchmarks/bench_ekf.py
    .venv/bin/python benchmarks/bench_ekf.py --sizes 20 80 320 1000 --repeat 5
    .venv/bin/python benchmarks/bench_ekf.py --no-rtb --set invariant=true   # a form's cost
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
import warnings

import numpy as np

from slamnav.config.base import parse_assignments
from slamnav.config.slam import SlamSettings
from slamnav.models.range_bearing import h_batch
from slamnav.slam import EkfSlam
from slamnav.slam import kernels
from slamnav.types import Odom


def _times(fn, repeat, inner=1):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        ts.append((time.perf_counter() - t0) / inner)
    return ts


def _median_time(fn, repeat, inner=1):
    return statistics.median(_times(fn, repeat, inner))


def landmarks(rng, n):
    """n landmarks on rings 3-30 m around the origin, shape (n, 2)."""
    r = rng.uniform(3, 30, n)
    a = rng.uniform(-math.pi, math.pi, n)
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


KERNELS = "numba"      # --kernels: the backend the filters below use
EXTRA: dict = {}       # --set: further SlamSettings of the filters below


def build_slamnav(L, rng, association="known"):
    """A filter that has mapped all landmarks L (one scan seeing them all)."""
    ekf = EkfSlam(SlamSettings(association=association, sigma_range_m=0.1,
                               sigma_bearing_rad=0.01, initial_pose_std=(0.1, 0.1, 0.02),
                               kernels=KERNELS, **EXTRA))
    Z = h_batch(np.zeros(3), L) + rng.normal(0, [0.1, 0.01], (len(L), 2))
    ekf.update(0.0, Z, list(range(len(L))))
    d = np.array([0.1, 0.0, 0.01])
    ekf.predict(Odom(0.1, d, np.diag([1e-4, 1e-4, 1e-5])))
    return ekf


def slamnav_per_obs(L, rng, repeat, batch=1):
    ekf = build_slamnav(L, rng)
    n = len(L)
    x = ekf.pose
    Zall = h_batch(x, L)
    inner = max(1, int(2000 / max(n, 1)))
    # the observations are drawn before the clock starts: only the filter is timed
    scans = []
    for _ in range(repeat * inner + 1):
        j = rng.integers(0, n, batch) if batch > 1 else [int(rng.integers(0, n))]
        j = np.unique(j)
        scans.append((Zall[j] + rng.normal(0, [0.1, 0.01], (len(j), 2)), j.tolist()))
    it = iter(scans)

    def one():
        z, ids = next(it)
        ekf.update(0.2, z, ids)
        return len(ids)

    one()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        k = 0
        for _ in range(inner):
            k += one()
        ts.append((time.perf_counter() - t0) / k)
    return statistics.median(ts), min(ts), ekf


def numpy_variants(ekf, rng, repeat, dense_max_n):
    """Time the textbook updates on a copy of the filter's P (one observation)."""
    N = ekf.dim
    P0 = ekf.cov.copy()
    j = 3 + 2 * int(rng.integers(0, ekf.n_landmarks))
    H = np.zeros((2, N))
    H[:, :3] = rng.normal(size=(2, 3))
    H[:, j:j + 2] = rng.normal(size=(2, 2))
    R = np.diag([0.01, 1e-4])
    P = P0.copy()

    def temporaries():
        nonlocal P
        PHt = P @ H.T
        S = H @ PHt + R
        K = PHt @ np.linalg.inv(S)
        P -= K @ PHt.T

    out = {"tmp": _median_time(temporaries, repeat)}
    B = P0.copy()
    out["pass"] = _median_time(lambda: np.add(B, 0.0, out=B), max(repeat, 5))
    if ekf.n_landmarks <= dense_max_n:
        P = P0.copy()

        def dense():
            nonlocal P
            S = H @ P @ H.T + R
            K = P @ H.T @ np.linalg.inv(S)
            P = (np.eye(N) - K @ H) @ P

        out["dense"] = _median_time(dense, max(1, min(repeat, 3)))
    return out


def rtb_step(L, repeat, joseph):
    """RTB EKF.step() in SLAM mode with all of L already in its state."""
    from roboticstoolbox.mobile import EKF, Bicycle, LandmarkMap, RangeBearingSensor
    n = len(L)
    V = np.diag([0.02, math.radians(0.5)]) ** 2
    W = np.diag([0.1, 0.01]) ** 2
    robot = Bicycle(covar=V, animation=None)
    robot.control = (0.5, 0.02)
    lm = LandmarkMap(L.T.copy(), workspace=40)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sensor = RangeBearingSensor(robot, lm, covar=W, animate=False)
        ekf = EKF(robot=(robot, V), P0=np.diag([0.1, 0.1, 0.02]) ** 2, sensor=(sensor, W),
                  animate=False, history=False, joseph=joseph)
    ekf.init()
    slam = build_slamnav(L, np.random.default_rng(0))
    ekf._x_est = slam.state.copy()
    ekf._P_est = slam.cov.copy()
    ekf._landmarks = {i: [i, 1] for i in range(n)}
    ekf.step()
    inner = 1 if n >= 320 else 20
    return _median_time(ekf.step, max(1, repeat if n <= 1000 else 1), inner)


def full_step(rng, association, repeat):
    """predict + update with 10 observations at n = 20 landmarks, seconds per step."""
    L = landmarks(rng, 20)
    ekf = build_slamnav(L, rng, association)
    d = np.array([0.0, 0.0, 0.0])
    od = Odom(0.3, d, np.diag([1e-6, 1e-6, 1e-7]))
    Zall = h_batch(ekf.pose, L)
    reps = max(repeat, 5)
    scans = []            # drawn before the clock starts: only the filter is timed
    for _ in range(200 * reps + 1):
        j = rng.choice(20, 10, replace=False)
        scans.append((Zall[j] + rng.normal(0, [0.1, 0.01], (10, 2)),
                      j.tolist() if association == "known" else None))
    it = iter(scans)

    def step():
        z, ids = next(it)
        ekf.predict(od)
        ekf.update(0.3, z, ids)

    step()
    ts = _times(step, reps, 200)
    return statistics.median(ts), min(ts)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 80, 320, 1000, 2000, 4000])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-rtb", action="store_true", help="skip the Robotics Toolbox")
    ap.add_argument("--rtb-max-n", type=int, default=2000,
                    help="largest n for RTB joseph=False (Joseph runs up to 1000)")
    ap.add_argument("--kernels", choices=["numba", "numpy", "auto"], default="numba",
                    help="slamnav kernel backend (default numba: the compiled filter)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a SlamSettings key of slamnav's filter (TOML value), e.g. "
                         "invariant=true; repeatable")
    a = ap.parse_args(argv)
    global KERNELS
    KERNELS = a.kernels
    EXTRA.update(parse_assignments(a.set))
    if EXTRA:
        print(f"slamnav settings: {EXTRA}")
    rng = np.random.default_rng(1)
    have_rtb = not a.no_rtb
    if have_rtb:
        try:
            import roboticstoolbox  # noqa: F401
        except Exception as exc:  # noqa: BLE001 - report and go on without it
            print(f"RTB not available ({exc}); peer columns skipped")
            have_rtb = False
    try:
        from threadpoolctl import threadpool_info
        pools = ", ".join(f"{p['internal_api']}:{p['num_threads']}" for p in threadpool_info())
    except Exception:  # noqa: BLE001
        pools = "?"
    print(f"slamnav kernels: {a.kernels} (backend {kernels.get(a.kernels).name}); "
          f"BLAS pools: {pools}")
    try:
        print("load average (1, 5, 15 min): %.2f %.2f %.2f" % os.getloadavg())
    except OSError:  # pragma: no cover - not on every platform
        pass
    print("ms per observation update (median); ratio = peer / slamnav (1 obs)")
    hdr = (f"{'n':>5} {'slamnav 1':>10} {'1 min':>7} {'slamnav 10':>11} {'np pass':>8} "
           f"{'np P-=KPHt':>11} {'dense':>9} "
           f"{'RTB Joseph':>11} {'RTB plain':>10} {'x tmp':>7} {'x Joseph':>9} {'x plain':>8}")
    print(hdr)
    # slamnav first for every n, the peers after: OpenBLAS threads keep spinning for a
    # while after a BLAS call and would take the core slamnav's second downdate thread uses
    mine = {}
    for n in a.sizes:
        L = landmarks(rng, n)
        t1, t1min, ekf = slamnav_per_obs(L, rng, a.repeat)
        t10, _, _ = slamnav_per_obs(L, rng, a.repeat, batch=10)
        mine[n] = (L, t1, t1min, t10, ekf)
    steps = {assoc: full_step(rng, assoc, a.repeat) for assoc in ("known", "nn", "jcbb")}
    for n in a.sizes:
        L, t1, t1min, t10, ekf = mine.pop(n)
        var = numpy_variants(ekf, rng, a.repeat, dense_max_n=1000)
        del ekf
        rj = rp = None
        if have_rtb:
            if n <= 1000:
                rj = rtb_step(L, a.repeat, True)
            if n <= a.rtb_max_n:
                rp = rtb_step(L, a.repeat, False)

        def ms(v):
            return f"{v * 1e3:.3f}" if v is not None else "-"

        def ratio(v):
            if v is None:
                return "-"
            r = v / t1
            return f"{r:.0f}x" if r >= 10 else f"{r:.2f}x"
        print(f"{n:>5} {ms(t1):>10} {ms(t1min):>7} {ms(t10):>11} {ms(var['pass']):>8} "
              f"{ms(var['tmp']):>11} "
              f"{ms(var.get('dense')):>9} {ms(rj):>11} {ms(rp):>10} {ratio(var['tmp']):>7} "
              f"{ratio(rj):>9} {ratio(rp):>8}")
    print()
    print("full step at n = 20 (predict + update with 10 observations), ms per step "
          "(median, min):")
    for assoc in ("known", "nn", "jcbb"):
        med, lo = steps[assoc]
        print(f"  {assoc:>5}: {med * 1e3:.3f}  {lo * 1e3:.3f}")
    if have_rtb:
        L = landmarks(rng, 20)
        print(f"  RTB step at n = 20 (one observation): {rtb_step(L, a.repeat, True) * 1e3:.3f}"
              " (Joseph)")


if __name__ == "__main__":
    main()
