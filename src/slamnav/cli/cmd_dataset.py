"""``slamnav dataset NAME PATH --out DIR``: EKF-SLAM on a real dataset, scored."""

from __future__ import annotations

import click

from ..datasets.options import DATASET_NAMES, loader_options
from ._options import MRCLAM_ROBOT, RESULT_DIR, association_phrase, dataset_file_options


def _parse_set(values):
    """``KEY=VALUE`` pairs, VALUE read as TOML; a dotted KEY (``smoother.update_every=5``)
    becomes a nested table, so the dataset's other nested defaults are kept."""
    from ..config.base import apply_overrides, parse_assignments
    return apply_overrides({}, parse_assignments(values, "--set"))


@click.command(name="dataset")
@click.argument("name", type=click.Choice(DATASET_NAMES))
@click.argument("path", type=click.Path(path_type=str))
@RESULT_DIR
@MRCLAM_ROBOT
@click.option("--known-ids", is_flag=True,
              help="Use the dataset's landmark ids (association 'known'; mrclam, freiburg).")
@click.option("--association", type=click.Choice(["known", "nn", "jcbb"]), default=None,
              help="Data association (default: known with --known-ids, else the dataset's "
                   "own: jcbb for mrclam, nn for the others).")
@click.option("--sigma-range", type=float, default=None, help="Range noise std, m.")
@click.option("--sigma-bearing", type=float, default=None, help="Bearing noise std, rad.")
@click.option("--gate-prob", type=float, default=None, help="χ²(2) matching gate probability.")
@click.option("--new-gate-prob", type=float, default=None,
              help="χ²(2) probability of the wider new-landmark gate.")
@click.option("--confirm-after", type=int, default=None,
              help="Provisional landmarks: confirm after this many sightings (0 = off).")
@click.option("--backend", type=click.Choice(["ekf", "isam2", "batch"]), default=None,
              help="Estimator: the EKF or a GTSAM smoother (gtsam extra) [ekf].")
@click.option("--set", "set_", multiple=True, metavar="KEY=VALUE",
              help="Any other SlamSettings key, e.g. --set joseph=true (repeatable).")
@dataset_file_options
@click.option("--no-figures", is_flag=True, help="Skip the PNG figures.")
@click.option("--progress/--no-progress", default=None,
              help="Progress bar on stderr [default: when stderr is a terminal].")
@click.option("--write-log", is_flag=True, help="Also write log.txt (the filter's input).")
@click.option("--quiet", "-q", is_flag=True, help="Print only the result line.")
@click.option("--kernels", type=click.Choice(["auto", "numpy", "numba"]), default=None,
              help="Filter kernel backend (speed only; default: $SLAMNAV_KERNELS or auto).")
def command(name, path, out, robot, known_ids, association, sigma_range, sigma_bearing,
            gate_prob, new_gate_prob, confirm_after, backend, set_, max_range, strict,
            no_figures, progress, write_log, quiet, loader_, odom_topic, scan_topic,
            base_frame, laser_offset, kernels=None):
    """Run EKF-SLAM on a real dataset (NAME in victoria-park, car-park, mrclam,
    freiburg, rosbag; PATH its folder or bag), write the result files, metrics.json
    against the ground truth, and figures."""
    from .. import api

    overrides = _parse_set(set_)
    overrides.update({k: v for k, v in {
        "association": association, "sigma_range_m": sigma_range,
        "sigma_bearing_rad": sigma_bearing, "gate_prob": gate_prob,
        "new_gate_prob": new_gate_prob, "confirm_after": confirm_after,
        "backend": backend, "kernels": kernels}.items()
        if v is not None})
    from ._options import record_progress
    with record_progress(progress, name) as cb:
        res = api.dataset(name, path, out, settings=overrides, robot=robot,
                          known_ids=known_ids,
                          loader=loader_options(name, strict=strict, max_range=max_range,
                                                pairs=loader_,
                                                ros=dict(odom_topic=odom_topic,
                                                         scan_topic=scan_topic,
                                                         base_frame=base_frame,
                                                         laser_offset=laser_offset)),
                          figures=not no_figures, write_log=write_log, progress=cb)
    ds = res.dataset
    m = res.metrics
    dr = m.get("dead_reckoning") or {}
    line = (f"{name}: {m['landmarks_mapped']} landmarks, association {m['association']}")
    if m.get("ate_rmse_m") is not None:
        line += (f"; ATE {m['ate_rmse_m']:.2f} m, aligned {m['ate_aligned_rmse_m']:.2f} m"
                 f" (dead reckoning {dr['ate_rmse_m']:.2f} m, aligned "
                 f"{dr['ate_aligned_rmse_m']:.2f} m)")
    if m.get("map_rmse_m") is not None:
        line += f"; map RMSE {m['map_rmse_m']:.2f} m ({m['landmarks_matched']} matched)"
    rb = res.run.summary.get("range_bias") if res.run.summary else None
    if rb is not None:
        line += f"; range bias {rb['estimate_m']:+.3f} ± {rb['std_m']:.3f} m"
        if rb["beyond_prior"]:
            line += (f" (beyond 2σ of its prior {rb['prior_std_m']:g} m: the calibration ran"
                     " away, do not trust this run's covariances)")
    ts = res.run.summary.get("turn_scale") if res.run.summary else None
    if ts is not None:
        line += f"; turn scale {ts['estimate']:.3f} ± {ts['std']:.3f}"
    for key in ("range_scale", "speed_scale"):
        sc = res.run.summary.get(key) if res.run.summary else None
        if sc is not None:
            line += f"; {key.replace('_', ' ')} {sc['estimate']:.3f} ± {sc['std']:.3f}"
    refused = (m.get("filter_counts") or {}).get("outlier", 0)
    if refused:                                     # known ids: misread, not fused
        line += (f"; {refused} sighting(s) refused: beyond outlier_gate_prob of the "
                 "landmark their id names")
    assoc = association_phrase(m.get("association_scores"), "the true ids")
    if assoc:                                       # against the dataset's own ids
        line += "; " + assoc
    line += (f"; SLAM {m['slam_wall_s']:.1f} s (CPU {m['slam_cpu_s']:.1f} s), total "
             f"{m['total_wall_s']:.1f} s -> {out}")
    if not quiet:
        for k, v in ds.counts.items():
            if k.startswith("dropped") and v:
                click.echo(f"  {k}: {v}")
        for n in ds.notes:
            click.echo(f"  note: {n}")
    click.echo(line)
    return 0
