"""MRCLAM validation table: every robot of every given recording, known ids and unknown.

Run from the repository root (data: $SLAMNAV_DATA or ../shared/data)::

    .venv/bin/python benchmarks/bench_mrclam_validation.py                 # Datasets 1 and 2
    .venv/bin/python benchmarks/bench_mrclam_validation.py --perturb 0.65,0.9
    .venv/bin/python benchmarks/bench_mrclam_validation.py --perturb-noise 2 --outliers 0.1 \\
        --heading-error-deg 10
    .venv/bin/python benchmarks/bench_mrclam_validation.py --data DIR --loader omega_scale=0.9

Each perturbation option adds one variant of every recording (repeatable; the
perturbed copy is written to a temporary folder for each run,
slamnav.datasets.validation.perturb_mrclam): ``--perturb FW,FV`` scales the odometry
commands by FW (turn rate) and FV (speed), a turn-rate scale unknown to the loader;
``--perturb-noise N`` adds white noise to the commands so that the odometry error
variance is N times the loader's noise model; ``--outliers F`` gives a fraction F of the
landmark sightings gross range and bearing errors; ``--heading-error-deg D`` starts the
filter D degrees off the Vicon heading (scored against the true start). Noise and
outliers are drawn from ``--seed``. One run is the ``slamnav sweep --kind dataset`` run
(slamnav.experiments.dataset_kind), so the two give the same numbers.

Targets (issue 13): unknown association RMS <= 1.0 m with <= 30 landmarks for the 15
tubes; known ids <= 0.5 m with median pose NEES <= 6. The references printed beside
each row are dead reckoning from the same start and χ²(3) (median 2.37, 95 % in band).
The "range bias" column is the camera offset the filter estimated from the log
(``range_bias_std_m`` > 0, the MRCLAM default; "-" without that state; "(beyond
prior)" when it left 2 prior σ: a calibration that ran away). The "turn scale"
column is the odometry's turn scale the filter estimated as a state (× the fitted ω
scale; ``--set turn_scale_std=0.1``, off by default: "-"). The "range scale / speed
scale" column is the pair the filter estimated (known ids: the MRCLAM default; "-"
without those states).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("SLAMNAV_DATA", ROOT.parent / "shared" / "data"))


def _scales(row) -> str:
    """'1.027 / 1.027' (the range and speed scales estimated), or '-'."""
    rs, vs = row.get("range_scale"), row.get("speed_scale")
    if rs is None and vs is None:
        return "-"
    return " / ".join("-" if v is None else f"{v:.3f}" for v in (rs, vs))


def _kv(items):
    out = {}
    for it in items or []:
        k, _, v = it.partition("=")
        out[k] = v
    return out


def _value(v: str):
    """A --set/--loader value: a number, true/false, JSON, else the text."""
    try:
        return json.loads(v)
    except json.JSONDecodeError:
        return v


def run_one(folder, robot, known, loader=None, overrides=None, perturb=None, seed=0):
    """One row: the sweep kind's metrics (slamnav.datasets.validation.validation_metrics)
    plus ``folder``, ``robot``, ``association`` and ``wall_s``."""
    from slamnav.experiments.dataset_kind import run_dataset_kind, study_from_spec

    t0 = time.perf_counter()
    slam = dict(overrides or {})
    if known:
        slam["association"] = "known"
    elif slam.get("association") == "known":
        slam.pop("association")
    study = study_from_spec({"dataset": {"name": "mrclam", "path": str(folder), "robot": robot},
                             "loader": dict(loader or {}), "slam": slam,
                             "perturb": dict(perturb or {})}, "dataset")
    row = dict(run_dataset_kind(study, seed, None).metrics)
    row.update(folder=str(folder), robot=robot, association=study.slam.association,
               wall_s=time.perf_counter() - t0)
    return row


def _variants(a):
    """(label suffix, perturb settings) of every variant asked for."""
    out = [("", {})]
    for p in a.perturb:
        fw, fv = (float(x) for x in p.split(","))
        out.append((f" ω×{fw} v×{fv}", {"omega_factor": fw, "v_factor": fv}))
    for n in a.perturb_noise:
        out.append((f" noise×{n:g}", {"noise_factor": n}))
    for f in a.outliers:
        out.append((f" outliers {100 * f:g}%", {"outliers": f}))
    for d in a.heading_error_deg:
        out.append((f" heading {d:+g}°", {"heading_error_deg": d}))
    return out


def _f(v, fmt=".2f"):
    return "-" if v is None else format(v, fmt)


def _assoc(row):
    """Association against the true ids: precision / wrong / duplicate landmarks."""
    if row.get("association.precision") is None:
        return "-"
    return (f"{row['association.precision']:.3f} / {row['association.wrong']} / "
            f"{row['association.duplicates']}")


def main(argv=None):
    from slamnav.datasets.mrclam import robots_in

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", action="append", default=None,
                    help="MRCLAM folder (repeatable); default Datasets 1 and 2")
    ap.add_argument("--robots", default=None, help="comma list (default: all)")
    ap.add_argument("--perturb", action="append", default=[],
                    help="FW,FV: also run copies with odometry ω×FW, v×FV (repeatable)")
    ap.add_argument("--perturb-noise", action="append", type=float, default=[],
                    metavar="N", help="also run copies with odometry noise ×N (repeatable)")
    ap.add_argument("--outliers", action="append", type=float, default=[], metavar="F",
                    help="also run copies with a fraction F of sightings gross (repeatable)")
    ap.add_argument("--heading-error-deg", action="append", type=float, default=[],
                    metavar="D", help="also run with the start heading D° off (repeatable)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the noise and outliers")
    ap.add_argument("--loader", action="append", default=[], help="KEY=VALUE loader option")
    ap.add_argument("--set", action="append", default=[], help="KEY=VALUE filter setting")
    ap.add_argument("--only", choices=["known", "unknown"], default=None)
    ap.add_argument("--json", default=None, help="also write the rows here")
    a = ap.parse_args(argv)
    folders = [Path(d) for d in a.data] if a.data else [DATA / "mrclam_dataset1",
                                                        DATA / "mrclam_dataset2"]
    folders = [f for f in folders if f.is_dir()]
    if not folders:
        print(f"no MRCLAM data under {DATA}; nothing measured")
        return 0
    runs = [(f, f.name + suffix, pert) for suffix, pert in _variants(a) for f in folders]
    loader = {k: _value(v) for k, v in _kv(a.loader).items()}
    overrides = {k: _value(v) for k, v in _kv(a.set).items()}
    modes = [m for m in (True, False) if a.only is None or (a.only == "known") == m]
    print("| recording | robot | association | ATE, m | aligned ATE, m | DR ATE, m | landmarks |"
          " pose NEES median | in 95 % band | ω scale | v scale | range bias, m | turn scale |"
          " range scale / speed scale | association: precision / wrong / duplicates | s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for folder, label, pert in runs:
        robots = robots_in(folder) if a.robots is None else [int(r) for r in
                                                              a.robots.split(",")]
        for r in robots:
            for known in modes:
                try:
                    row = run_one(folder, r, known, loader, overrides, pert, a.seed)
                except Exception as e:  # a failed run is a row, not the end of the table
                    print(f"| {label} | {r} | {'known' if known else 'unknown'} | FAILED: "
                          f"{type(e).__name__}: {e} |")
                    rows.append({"folder": str(folder), "robot": r, "failed": str(e)})
                    continue
                row["label"] = label
                row["perturb"] = pert
                rows.append(row)
                print(f"| {label} | {r} | {row['association']} | {_f(row['ate_rmse_m'])} | "
                      f"{_f(row['ate_aligned_rmse_m'])} | "
                      f"{_f(row['dead_reckoning.ate_rmse_m'])} | {row['landmarks_mapped']} | "
                      f"{_f(row['pose_nees_median'])} | {_f(row['pose_nees_in_band'])} | "
                      f"{row.get('calibration.omega_scale', '-')} | "
                      f"{row.get('calibration.v_scale', '-')} | "
                      f"{_f(row.get('range_bias_m'), '+.3f')}"
                      f"{' (beyond prior)' if row.get('range_bias_beyond_prior') else ''} | "
                      f"{_f(row.get('turn_scale'), '.3f')} | "
                      f"{_scales(row)} | "
                      f"{_assoc(row)} | {row['wall_s']:.1f} |")
                sys.stdout.flush()
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
