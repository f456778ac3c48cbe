"""Simulated MRCLAM-format recordings over many seeds: the loader's defaults on odometry
scales it cannot know (issue 13).

Run from the repository root::

    .venv/bin/python benchmarks/bench_mrclam_sim.py --seeds 50
    .venv/bin/python benchmarks/bench_mrclam_sim.py --seeds 10 --set tentative_after=3

Each seed writes one recording (slamnav.datasets.mrclam_sim: 15 tubes in 15 × 8 m, camera
±31°, 3 % gross range errors, two occluding robots) with a turn-rate scale drawn from
[0.75, 1.12], a speed scale from [0.9, 1.1] and a command lag from [0, 0.4] s, loads it
with the MRCLAM loader's defaults (turn scale estimated from the log; the lag column
is the one the fit found, not applied) and runs
EKF-SLAM with unknown association. Targets: RMS <= 0.5 m with <= 20 landmarks. The
reference printed beside is dead reckoning with the same calibrated odometry and the
calibration error against the simulated truth.

One seed is one run of ``slamnav sweep --kind mrclam-sim`` (slamnav.experiments.
dataset_kind: the recording from ``default_rng(seed)``, the scales drawn first), so
``slamnav sweep --kind mrclam-sim --seeds 0:50 --set slam.KEY=VALUE ...`` gives the same
numbers in runs.csv.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def main(argv=None):
    from slamnav.experiments.dataset_kind import resolve_mrclam_sim, run_dataset_kind

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--set", action="append", default=[], help="KEY=VALUE filter setting")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    overrides = {"sim.duration_s": a.duration}
    for it in a.set:
        k, _, v = it.partition("=")
        try:
            overrides[f"slam.{k}"] = json.loads(v)
        except json.JSONDecodeError:
            overrides[f"slam.{k}"] = v
    study = resolve_mrclam_sim(None, overrides)
    rows = []
    print("| seed | ω scale true / est | v scale true / est | lag true / est, s | "
          "τ true / est, s | turn coef true / est | RMS, m | DR RMS, m | landmarks | "
          "association precision / wrong (first at, s) | ok |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in range(a.first_seed, a.first_seed + a.seeds):
        m = run_dataset_kind(study, seed, None).metrics
        kw, kv, lag = m["sim.omega_scale"], m["sim.v_scale"], m["sim.odom_lag_s"]
        est = {k: m.get(f"calibration.{k}") for k in ("omega_scale", "v_scale", "fitted_lag_s",
                                                       "odom_tau_s", "v_turn_coef")}
        ok = m["ate_rmse_m"] <= 0.5 and m["landmarks_mapped"] <= 20
        rows.append({"seed": seed, "omega_scale": kw, "v_scale": kv, "lag": lag, "est": est,
                     "rmse_m": m["ate_rmse_m"], "dr_rmse_m": m["dead_reckoning.ate_rmse_m"],
                     "landmarks": m["landmarks_mapped"], "ok": ok,
                     "precision": m.get("association.precision"),
                     "wrong": m.get("association.wrong")})
        pr, fw = m.get("association.precision"), m.get("association.first_wrong_t")
        assoc = "-" if pr is None else (f"{pr:.4f} / {m['association.wrong']}"
                                        + ("" if fw is None else f" ({fw:.1f})"))
        print(f"| {seed} | {kw:.3f} / {est['omega_scale']:.3f} | {kv:.3f} / "
              f"{est['v_scale']:.3f} | {lag:.2f} / {est['fitted_lag_s'] or 0.0:.2f} | "
              f"{m.get('sim.drive_tau_s', 0.0):.2f} / {est['odom_tau_s'] or 0.0:.2f} | "
              f"{m.get('sim.v_turn_coef', 0.0):.2f} / {est['v_turn_coef'] or 0.0:.2f} | "
              f"{m['ate_rmse_m']:.2f} | {m['dead_reckoning.ate_rmse_m']:.2f} | "
              f"{m['landmarks_mapped']} | {assoc} | {'yes' if ok else 'NO'} |")
        sys.stdout.flush()
    rm = np.array([r["rmse_m"] for r in rows])
    lm = np.array([r["landmarks"] for r in rows])
    werr = np.array([abs(r["est"]["omega_scale"] / r["omega_scale"] - 1) for r in rows])
    print(f"\n{len(rows)} seeds: {sum(r['ok'] for r in rows)} meet both targets; RMS median "
          f"{np.median(rm):.2f} m, max {rm.max():.2f} m; landmarks median {np.median(lm):.0f}, "
          f"max {lm.max()}; ω-scale error median {100 * np.median(werr):.1f} %, max "
          f"{100 * werr.max():.1f} %")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
