"""``slamnav sweep [SCENARIO]``: seeds x parameters, on a local pool or a Dask cluster."""

from __future__ import annotations

import click

from ._options import FiniteRange, out_dir


@click.command("sweep")
@click.argument("scenario", required=False)
@click.option("--seeds", default=None,
              help="Seeds: A:B (A..B-1), A:B:STEP, N or N,M,... [default: the grid "
                   "file's `seeds`, else 0 for --kind dataset, else 0:10].")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE",
              help="Override a scenario setting (dotted key, TOML value). A list "
                   "KEY=[a,b,c] sweeps those values; several lists sweep their product. "
                   "Repeatable.")
@click.option("--grid", type=click.Path(dir_okay=False, path_type=str), default=None,
              help="TOML file of settings to sweep (lists = axes, [[case]] = explicit "
                   "combinations).")
@click.option("--kind", type=click.Choice(["slam", "navigate", "mission", "dataset",
                                          "mrclam-sim"]), default="slam",
              show_default=True,
              help="What one run does: simulate a scenario (slam, navigate, mission), or "
                   "load a recorded dataset (dataset: SCENARIO is NAME:PATH or a study "
                   "TOML file) or a simulated MRCLAM-format recording (mrclam-sim), "
                   "filter and score it.")
@click.option("--workers", type=click.IntRange(1, 1024), default=None,
              help="Local worker processes; 1 runs in this process [default: all cores].")
@click.option("--scheduler", default=None, metavar="tcp://HOST:PORT",
              help="Run on this Dask distributed scheduler instead (pip install "
                   "'slamnav[dask]'; start it with `dask scheduler` and `dask worker`).")
@click.option("--timeout", "timeout_s", type=FiniteRange(0, 3600, min_open=True),
              default=None, metavar="S",
              help="Seconds to wait for the Dask scheduler before giving up [5].")
@click.option("--out", "-o", "out_dir", callback=out_dir, required=True,
              type=click.Path(file_okay=False, path_type=str),
              help="Sweep directory (reused: finished runs are skipped).")
@click.option("--save-runs", is_flag=True,
              help="Also keep each run's result directory in OUT/runs/<key>/.")
@click.option("--prob", type=FiniteRange(0.5, 0.9999), default=0.95, show_default=True,
              help="Probability of the chi-square consistency band.")
@click.option("--figures/--no-figures", default=True, show_default=True,
              help="Write the summary and consistency figures.")
@click.option("--progress/--no-progress", default=None,
              help="Progress bar on stderr [default: when stderr is a terminal].")
@click.option("--dry-run", is_flag=True,
              help="Validate every combination and print the plan; run nothing.")
def command(scenario, seeds, sets, grid, kind, workers, scheduler, timeout_s, out_dir,
            save_runs, prob, figures, progress, dry_run):
    """Run SCENARIO (a bundled name or a TOML file) for every seed and parameter value.

    With --kind dataset, SCENARIO is a recorded dataset, NAME:PATH (e.g.
    mrclam:data/mrclam_dataset2) or a study TOML file ([dataset], [loader], [slam],
    [perturb] tables), and --set sweeps dataset.robot, loader.*, slam.* and perturb.*
    keys; --kind mrclam-sim makes a simulated MRCLAM recording from each seed.

    Every combination is validated before anything runs. Each finished run is saved
    on its own under OUT/runs/, so an interrupted sweep resumes where it stopped and
    the same sweep gives the same OUT/runs.csv whichever engine ran it.

    Writes OUT/runs.csv (one row per run), timings.csv, failures.csv, summary.csv/.md,
    consistency.csv/.md (runs with NEES/NIS series) and figures/. Exit code 1 when some runs failed.

    \b
    Examples:
      slamnav sweep small-loop --seeds 0:50 --out results/sweep
      slamnav sweep small-loop --seeds 0:20 --set "slam.association=[nn,jcbb]" \\
          --set "slam.gate_prob=[0.95,0.99]" --out results/assoc
      slamnav sweep --seeds 0:100 --scheduler tcp://10.0.0.5:8786 --out results/big
      slamnav sweep --kind dataset mrclam:data/mrclam_dataset2 \\
          --set "dataset.robot=[1,2]" --set "slam.association=[known,nn]" --out results/d2
      slamnav sweep --kind mrclam-sim --seeds 0:50 --set slam.association=jcbb --out results/sim
    """
    import sys

    from ..experiments.campaign import run_campaign

    def say_plan(o):
        click.echo(f"{len(o.plan.specs)} runs ({o.n_combinations} combination(s) x "
                   f"{len(o.plan.seeds)} seeds) of {kind} on {o.plan.scenario}; swept: "
                   f"{', '.join(o.plan.swept) or 'seeds only'}; {o.already_done} already done")

    o = run_campaign(kind, scenario, out_dir, seeds=seeds, sets=sets, grid=grid,
                     workers=workers, scheduler=scheduler, save_runs=save_runs, prob=prob,
                     figures=figures, dry_run=dry_run, on_plan=say_plan, timeout_s=timeout_s,
                     progress=sys.stderr.isatty() if progress is None else progress)
    if dry_run:
        return 0
    for g in o.groups:
        c = g.curves.get("pose_nees")
        if c is not None:
            click.echo(f"  {g.label}: {g.n_runs} runs, mean pose NEES {c.overall:.3g} "
                       f"(dof 3), {c.fraction_inside:.0%} of time inside the {prob:.0%} band")
    report, out = o.report, o.out
    eng = f" on {report.engine}" if report.engine else ""
    click.echo(f"done{eng}: {report.n_done} ran, {report.n_skipped} skipped (already "
               f"done), {report.n_failed} failed -> {out / 'runs.csv'}")
    if report.n_stale:
        click.echo(f"  warning: {report.n_stale} skipped runs were made by other slamnav "
                   "code (same settings and seed); use a new --out to redo them",
                   err=True)
    for spec, err in report.failures[:5]:
        click.echo(f"  failed seed {spec.seed} {dict(spec.params)}: {err}", err=True)
    if report.n_failed:
        click.echo(f"  see {out / 'failures.csv'}; rerun the same command to retry them",
                   err=True)
        return 1
    return 0
