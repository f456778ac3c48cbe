"""MRCLAM camera ranges against Vicon: the error's structure, per robot (a diagnosis).

Run from the repository root (data: $SLAMNAV_DATA or ../shared/data)::

    .venv/bin/python benchmarks/bench_mrclam_ranges.py              # Datasets 1 and 2
    .venv/bin/python benchmarks/bench_mrclam_ranges.py --data DIR --datasets mrclam_dataset1

For every robot: the range error (measured minus the Vicon distance to the surveyed
tube; inliers within 0.5 m of the median) as logged and with ``range_is_depth=1``
(depth / cos(bearing)): its median near the camera axis (|b| < 0.1 rad) and at the edge
of the view (|b| > 0.4), its std, the coefficient q of a quadratic fit in the bearing
(−r(1 − cos b) ≈ −r b²/2 gives q ≈ −r/2 ≈ −1.5 m/rad² at MRCLAM's ranges), the
correlation of the errors of consecutive sightings of one landmark (< 1.5 s apart),
and — from the log alone, no Vicon — the robust std of the range difference of those
consecutive sightings (a white error of std σ would give σ√2 there).
Truth is used here for DIAGNOSIS only; no loader default is fitted to it.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("SLAMNAV_DATA", ROOT.parent / "shared" / "data"))
sys.path.insert(0, str(ROOT / "src"))

from slamnav.datasets import load_dataset  # noqa: E402
from slamnav.datasets.mrclam import robots_in  # noqa: E402
from slamnav.types import Obs  # noqa: E402

#: no calibration pass: only the measurements matter here
FIXED = {"omega_scale": 1.0, "odom_tau_s": 0.0}


def _mad(x):
    return 1.4826 * float(np.median(np.abs(x - np.median(x))))


def range_errors(ds):
    """Per sighting (t, id, range, bearing, range error against Vicon), inliers only."""
    o = [r for r in ds.records if isinstance(r, Obs)]
    t = np.array([r.t for r in o])
    ids = np.array([r.id for r in o])
    r = np.array([r.range for r in o])
    b = np.array([r.bearing for r in o])
    g = ds.truth
    lm = dict(zip(g.landmark_ids.tolist(), g.landmarks))
    p = np.array([lm[i] for i in ids])
    e = r - np.hypot(p[:, 0] - np.interp(t, g.t, g.xy[:, 0]),
                     p[:, 1] - np.interp(t, g.t, g.xy[:, 1]))
    ok = np.abs(e - np.median(e)) < 0.5
    return t[ok], ids[ok], r[ok], b[ok], e[ok]


def consecutive(t, ids, x, max_dt=1.5):
    """(x_k, x_k+1) of consecutive sightings of one landmark, at most ``max_dt`` apart."""
    out = []
    for i in np.unique(ids):
        q = np.flatnonzero(ids == i)
        w = np.diff(t[q]) <= max_dt
        out.append(np.stack([x[q][:-1][w], x[q][1:][w]], 1))
    return np.concatenate(out)


def row(ds):
    t, ids, r, b, e = range_errors(ds)
    centre, edge = np.abs(b) < 0.1, np.abs(b) > 0.4
    pairs = consecutive(t, ids, e)
    dr = np.diff(consecutive(t, ids, r), axis=1)[:, 0]
    return (float(np.median(e[centre])), float(np.median(e[edge])), float(np.std(e)),
            float(np.polyfit(b, e, 2)[0]), float(np.corrcoef(pairs.T)[0, 1]), _mad(dr))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--datasets", nargs="+", default=["mrclam_dataset1", "mrclam_dataset2"])
    a = ap.parse_args(argv)
    print("| recording | robot | ranges | median err, abs(b) < 0.1 | median err, abs(b) > 0.4 "
          "| std | q (m/rad²) | corr. consecutive | log only: consecutive diff std |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name in a.datasets:
        folder = a.data / name
        if not folder.is_dir():
            print(f"(skipped: {folder} absent)")
            continue
        for n in robots_in(folder):
            for depth in (0, 1):
                ds = load_dataset("mrclam", folder, robot=n, known_ids=True,
                                  range_is_depth=depth, **FIXED)
                c, ed, sd, q, rho, dd = row(ds)
                print(f"| {name} | {n} | {'depth/cos b' if depth else 'as logged'} | "
                      f"{c:+.3f} | {ed:+.3f} | {sd:.3f} | {q:+.2f} | {rho:.2f} | {dd:.3f} |",
                      flush=True)


if __name__ == "__main__":
    main()
