"""A whole sweep, as ``slamnav sweep`` runs it: plan → run (pool or Dask) → summary →
consistency study → files. The CLI only parses options and prints the outcome."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["DEFAULT_SCENARIO", "SweepOutcome", "run_campaign"]

DEFAULT_SCENARIO = {"slam": "small-loop", "navigate": "default-mission",
                    "mission": "default-mission", "dataset": "dataset",
                    "mrclam-sim": "mrclam-sim"}


@dataclass
class SweepOutcome:
    """What :func:`run_campaign` did.

    Attributes
    ----------
    plan : slamnav.experiments.sweep.SweepPlan
    out : Path
    already_done : int
        Runs found finished before this call.
    report : slamnav.experiments.sweep.SweepReport or None
        None for a dry run.
    written : list of Path
        Tables and figures written.
    groups : list of GroupStudy
        The consistency study (runs with NEES/NIS series).
    """
    plan: Any
    out: Path
    already_done: int
    report: Any = None
    written: list = field(default_factory=list)
    groups: list = field(default_factory=list)

    @property
    def n_combinations(self) -> int:
        return len(self.plan.specs) // max(1, len(self.plan.seeds))


def run_campaign(kind: str, scenario: str | None, out_dir, *, seeds=None, sets=(),
                 grid=None, workers: int | None = None, scheduler: str | None = None,
                 save_runs: bool = False, prob: float = 0.95, figures: bool = True,
                 progress: bool = False, dry_run: bool = False, on_plan=None,
                 timeout_s: float | None = None) -> SweepOutcome:
    """Plan, run, summarise and study a sweep.

    Parameters
    ----------
    kind : str
        "slam", "navigate", "mission", "dataset" or "mrclam-sim".
    scenario : str, optional
        Bundled name or TOML file (default :data:`DEFAULT_SCENARIO` of ``kind``); for
        ``dataset`` ``NAME:PATH`` or a study TOML file, for ``mrclam-sim`` a study TOML
        file (:mod:`.dataset_kind`).
    out_dir : path
        Sweep folder (reused: finished runs are skipped).
    seeds, sets, grid, save_runs
        See :func:`slamnav.experiments.sweep.build_plan`.
    workers : int, optional
        Local processes (1: in this process); ``scheduler`` a Dask address instead.
    prob : float
        Probability of the χ² consistency band.
    on_plan : callable(SweepOutcome), optional
        Called once the plan is known, before anything runs (for a message).
    timeout_s : float, optional
        Seconds to wait for the Dask scheduler (default
        :data:`slamnav.experiments.engines.DASK_TIMEOUT_S`).

    Returns
    -------
    SweepOutcome
    """
    from . import sweep as sw
    from .engines import make_engine

    scenario = scenario or DEFAULT_SCENARIO[kind]
    if scheduler is not None:  # a malformed or dead address fails before planning
        from .engines import DASK_TIMEOUT_S, check_scheduler_address
        check_scheduler_address(scheduler, timeout_s or DASK_TIMEOUT_S)
    engine = None
    if not dry_run and scheduler is None and workers != 1:
        engine = make_engine(workers=workers)
        engine.start()          # local workers import while the sweep is planned
    try:
        plan = sw.build_plan(scenario, seeds, sets=sets, grid=grid, kind=kind, save=save_runs)
    except BaseException:
        if engine is not None:
            engine.abort()
        raise
    try:
        out = Path(out_dir)
        res = SweepOutcome(plan, out, sum(sw.is_done(out, s.key) for s in plan.specs))
        if on_plan is not None:
            on_plan(res)
        if dry_run:
            return res
        # engine None (serial, Dask): run_sweep makes it, only if something is left to run
        res.report = sw.run_sweep(plan, out, engine=engine, workers=workers,
                                  scheduler=scheduler, progress=progress,
                                  timeout_s=timeout_s)
        from .summary import summarize
        res.written = [out / "runs.csv"] + summarize(plan, out, figures=figures)
        if res.report.rows:
            from .consistency import study, write_study
            res.groups = study(plan, out, prob=prob)
            if any(g.curves for g in res.groups):
                res.written += write_study(res.groups, out, figures=figures)
        return res
    finally:
        if engine is not None:
            engine.close()
