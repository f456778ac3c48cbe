"""``slamnav slam LOG --out DIR``: EKF-SLAM on an event log, optionally scored."""

from __future__ import annotations

import click

from ..errors import ConfigError
from ._options import (FiniteRange, association_phrase, deprecated_alias, out_dir,
                       record_progress)


_PROB = FiniteRange(0, 1, min_open=True, max_open=True)


@click.command("slam", context_settings={"help_option_names": ["-h", "--help"]})
@click.argument("log", metavar="LOG")
@click.option("--out", "-o", "out_dir", callback=out_dir, required=True, metavar="DIR",
              help="Output folder (created): poses.csv, map.csv, summary.json, "
                   "timing.json, trajectory.tum (+ metrics.json and figures with --truth).")
@click.option("--known-ids", is_flag=True,
              help="Use the landmark ids carried by the OBS records (association known).")
@click.option("--association", type=click.Choice(["jcbb", "nn", "known"]), default=None,
              help="Data association [default: known with --known-ids, else jcbb].")
@click.option("--gate-prob", "gate", type=_PROB, default=None,
              help="χ²(2) probability of the matching gate [0.99].")
@click.option("--new-gate-prob", "new_gate", type=_PROB, default=None,
              help="χ²(2) probability of the wider new-landmark gate "
                   "(Bailey's second gate) [0.99999].")
@click.option("--sigma-range", type=FiniteRange(0, min_open=True), default=None,
              metavar="M", help="Range noise σ, m (overrides PARAM sigma_range).")
@click.option("--sigma-bearing", type=FiniteRange(0, min_open=True), default=None,
              metavar="RAD", help="Bearing noise σ, rad (overrides PARAM sigma_bearing).")
@click.option("--update", "update", type=click.Choice(["batch", "sequential"]), default=None,
              help="One stacked update per time step, or one per observation [batch].")
@click.option("--joseph", is_flag=True, default=None, help="Joseph-form covariance update.")
@click.option("--fej", is_flag=True, default=None,
              help="First-estimates Jacobians (consistent heading on long blind stretches).")
@click.option("--confirm-after", type=click.IntRange(min=0), default=None, metavar="K",
              help="Provisional landmarks confirmed after K sightings (0 = off) [0].")
@click.option("--backend", type=click.Choice(["ekf", "isam2", "batch"]), default=None,
              help="Estimator: the EKF, or a smoother on GTSAM (incremental iSAM2, batch "
                   "Levenberg-Marquardt; needs the gtsam extra) [ekf].")
@click.option("--config", "config", default=None, metavar="TOML",
              help="SlamSettings from a TOML file (top-level keys or a [slam] section); "
                   "the options above override it.")
@click.option("--truth", default=None, metavar="TRUTH.txt",
              help="Ground truth (event log with TRUTH/LANDMARK records): also write "
                   "metrics.json and the error, NEES, NIS and map figures.")
@click.option("--match-dist", type=FiniteRange(0, min_open=True), default=1.0,
              show_default=True, metavar="M",
              help="Largest distance of an estimated-to-true landmark match, m.")
@click.option("--snapshot-every", type=click.IntRange(min=1), default=None, metavar="N",
              help="Keep the map every N scans in map_history.npz (for the viewer).")
@click.option("--figures/--no-figures", default=True, show_default=True,
              help="With --truth, write the PNG figures.")
@click.option("--progress/--no-progress", default=None,
              help="Progress bar on stderr [default: when stderr is a terminal].")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing on success.")
@click.option("--kernels", type=click.Choice(["auto", "numpy", "numba"]), default=None,
              help="Filter kernel backend (speed only; default: $SLAMNAV_KERNELS or auto).")
@deprecated_alias("--gate", "gate", "--gate-prob", type=_PROB)
@deprecated_alias("--new-gate", "new_gate", "--new-gate-prob", type=_PROB)
def command(log, out_dir, known_ids, association, gate, new_gate, sigma_range, sigma_bearing,
            update, joseph, fej, confirm_after, backend, config, truth, match_dist,
            snapshot_every, figures, progress, quiet, kernels=None):
    """Run EKF-SLAM on the event log LOG and write the result files to DIR.

    LOG may also be a 2-D g2o graph (a .g2o file, or one whose first record is
    VERTEX_*/EDGE_*): it is solved by batch Levenberg-Marquardt (GTSAM) from its
    vertices' values, the FIX vertices (else the lowest pose id) held; poses.csv has
    one row per pose vertex with t = the vertex id, map.csv the point vertices.

    Without ids in the log and without --known-ids, association is automatic (JCBB
    with the two χ² gates; nearest neighbour for scans of more than 12 observations).
    PARAM records in the log set the measurement noise; options override them.

    Example: slamnav slam runs/t80/log.txt --out runs/t80/slam --truth runs/t80/truth.txt
    """
    from .. import api
    from ..config.slam import slam_settings
    from ..io.g2o import is_g2o

    if is_g2o(log):
        return _graph(log, out_dir, config, backend, quiet, {
            "--known-ids": known_ids or None, "--association": association, "--gate-prob": gate,
            "--new-gate-prob": new_gate, "--sigma-range": sigma_range,
            "--sigma-bearing": sigma_bearing, "--update": update, "--joseph": joseph,
            "--fej": fej, "--confirm-after": confirm_after, "--truth": truth,
            "--snapshot-every": snapshot_every, "--kernels": kernels})
    if known_ids and association not in (None, "known"):
        raise ConfigError("--known-ids contradicts --association " + association,
                          key="association")
    settings = slam_settings(config, {
        "association": "known" if known_ids else association, "gate_prob": gate,
        "new_gate_prob": new_gate, "sigma_range_m": sigma_range,
        "sigma_bearing_rad": sigma_bearing, "update": update, "joseph": joseph, "fej": fej,
        "confirm_after": confirm_after, "backend": backend, "kernels": kernels})
    with record_progress(progress, "slam") as cb:
        res = api.slam(log, settings, truth=truth, out=out_dir, snapshot_every=snapshot_every,
                       progress=cb, figures=figures, match_dist_m=match_dist)
    run = res.run
    lines = [f"slam: {run.counts['odom']} ODOM, {run.counts['obs']} OBS in "
             f"{run.counts['scans']} scans, {run.counts['landmarks']} landmarks "
             f"({run.settings.association}, {run.settings.backend}); wrote {out_dir}"]
    if res.scores is not None:
        lines.append(_fmt_metrics(res.scores))
    if not quiet:
        click.echo("\n".join(lines))
    return 0


def _graph(path, out_dir, config, backend, quiet, unused) -> int:
    """A g2o graph: batch LM over its vertices and edges (no event log, no truth)."""
    from .. import api
    from ..config.slam import slam_settings

    if backend not in (None, "batch"):
        raise ConfigError(f"a g2o graph is solved by the batch back-end, not {backend!r}: "
                          "use --backend batch", key="backend")
    given = [k for k, v in unused.items() if v not in (None, False)]
    if given:
        raise ConfigError("does not apply to a g2o graph (only --out, --config "
                          "with [slam.smoother] keys, --backend batch)", key=given[0])
    res = api.solve_graph(path, slam_settings(config, {"backend": "batch"}), out=out_dir)
    c = res.run.counts
    if not quiet:
        click.echo(f"slam: g2o graph, {c['poses']} poses, {c['landmarks']} landmarks, "
                   f"{c['edges_se2']} EDGE_SE2, {c['edges_se2_xy']} EDGE_SE2_XY, "
                   f"{c['edges_br']} BR; batch LM {c['iterations']} iterations, error "
                   f"{c['initial_error']:.6g} -> {c['final_error']:.6g}; wrote {out_dir}")
    return 0


def _fmt_metrics(m) -> str:
    def f(k, unit=""):
        v = m.get(k)
        return "n/a" if v is None else (f"{v:.3f}{unit}" if isinstance(v, float) else str(v))
    return (f"ATE {f('ate_rmse_m', ' m')} (aligned {f('ate_aligned_rmse_m', ' m')}), "
            f"RPE {f('rpe_trans_rmse_m', ' m')} / {f('rpe_rot_rmse_rad', ' rad')} per 1 m, "
            f"final error {f('final_position_error_m', ' m')}, "
            f"mean pose NEES {f('mean_pose_nees')}, map RMSE {f('map_rmse_m', ' m')}, "
            f"spurious landmarks {f('spurious_landmarks')}" + _fmt_association(m))


def _fmt_association(m) -> str:
    assoc = association_phrase(m.get("association_scores"), "the log's ids")
    return ", " + assoc if assoc else ""
