"""One library function per command (as evo and scikit-image do); the CLI only parses
its options, calls one of these and prints.

>>> import slamnav.api as sn                                      # doctest: +SKIP
>>> sim = sn.simulate("thesis-80", seed=3, out="runs/t80")        # doctest: +SKIP
>>> res = sn.slam("runs/t80/log.txt", truth="runs/t80/truth.txt") # doctest: +SKIP
>>> res                                                           # doctest: +SKIP
SlamResult(2000 poses, 80 landmarks, jcbb; ATE 0.213 m, NEES 3.1)
>>> res.evaluate("runs/t80/truth.txt")["rpe_trans_rmse_m"]        # doctest: +SKIP

Every function takes ``out=None``: given a folder, it also writes the command's result
files there (through :mod:`slamnav.io.results`).
"""

from __future__ import annotations

import io as _io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["SlamResult", "slam", "solve_graph", "evaluate", "simulate", "dataset", "mission", "navigate",
           "plan", "field_run", "sweep", "read_reference"]


def _records(log):
    """Records from a path (event log) or an iterable of records."""
    if isinstance(log, (str, Path)):
        from .io.eventlog import read_log
        return read_log(log, require=("ODOM", "OBS"))
    return list(log)


def _settings(settings):
    from .config.slam import SlamSettings, slam_settings
    if settings is None or isinstance(settings, SlamSettings):
        return settings
    if isinstance(settings, (str, Path)):
        return slam_settings(settings)
    return slam_settings(None, dict(settings))


def read_reference(truth, records=None):
    """Ground truth as a :class:`slamnav.metrics.Reference`.

    Parameters
    ----------
    truth : path, Reference or iterable of records
        An event log with TRUTH/LANDMARK records, a ``.tum`` file, or records.
    records : list of Record, optional
        The estimator's log: when ``truth`` holds no TRUTH records but these do, they
        are used (a simulated log may carry its truth inline).
    """
    from .metrics.evaluate import Reference, read_reference as _read, reference_from_records
    if isinstance(truth, Reference):
        return truth
    ref = _read(truth) if isinstance(truth, (str, Path)) else reference_from_records(truth)
    if not len(ref.t) and records is not None:
        inline = reference_from_records(records)
        ref.t, ref.poses = inline.t, inline.poses
        if not len(ref.ids):
            ref.ids, ref.points = inline.ids, inline.points
    if not len(ref.t):
        from .errors import InputError
        raise InputError("no TRUTH records", path=str(truth) if isinstance(truth, (str, Path))
                         else None)
    return ref


@dataclass
class SlamResult:
    """The result of :func:`slam`: the run, its settings and (with truth) its scores.

    Attributes
    ----------
    run : slamnav.slam.SlamRun
        ``times (T,)``, ``poses (T, 3)``, ``pose_covs (T, 3, 3)``, ``map_ids (n,)``,
        ``map_means (n, 2)``, ``map_covs (n, 2, 2)``, ``nis``, ``counts``, ...
    settings : SlamSettings
    evaluation : slamnav.metrics.Evaluation or None
    reference : slamnav.metrics.Reference or None
    out : Path or None
        The folder written.
    """
    run: Any
    settings: Any
    evaluation: Any = None
    reference: Any = None
    out: Path | None = None
    _records: list = field(default_factory=list, repr=False)

    @property
    def scores(self) -> dict | None:
        """The scores (:data:`slamnav.metrics.SCORE_KEYS`), or None without truth."""
        return None if self.evaluation is None else self.evaluation.scores

    def evaluate(self, truth, match_dist_m: float = 1.0, delta_m: float = 1.0):
        """Score against ``truth`` (path, records or Reference); kept in ``evaluation``.

        Returns
        -------
        slamnav.metrics.Evaluation
        """
        ref = read_reference(truth, self._records)
        run = self.run
        seen = None
        if self.settings.association == "known":
            from .types import Obs
            seen = sorted({int(r.id) for r in self._records if isinstance(r, Obs)
                           and r.id is not None and r.id >= 0})
        ev = ref.evaluate(run.times, run.poses, covs=run.pose_covs,
                          initial_pose=self.settings.initial_pose, map_ids=run.map_ids,
                          map_means=run.map_means, map_covs=run.map_covs,
                          match_by_id=self.settings.association == "known",
                          match_dist_m=match_dist_m, nis=run.nis, delta_m=delta_m)
        ev.scores["association"] = self.settings.association
        if seen:
            ev.scores["landmarks_observed_true"] = len(seen)
        sc = self._association_scores()
        if sc is not None:
            ev.scores["association_scores"] = sc
        self.evaluation, self.reference = ev, ref
        return ev

    def _association_scores(self):
        """The run's decisions against the ids its log's OBS carry (a log written with
        ``simulate --with-ids``) when it chose its own association; else None."""
        from .metrics import association_scores
        from .types import Obs
        asg = getattr(self.run, "assignments", None)
        if asg is None or self.settings.association == "known":
            return None
        obs = [r for r in self._records if isinstance(r, Obs)]
        if len(obs) != len(asg) or not any(r.id is not None for r in obs):
            return None
        ids = [-1 if r.id is None else int(r.id) for r in obs]
        return association_scores(ids, asg, [r.t for r in obs])

    def plot_map(self, truth: bool = True):
        """The map and path figure (true landmarks and path too when evaluated).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from .viz.slam import map_figure
        run, ev = self.run, self.evaluation
        fig = map_figure(run.map_means, run.map_covs, run.map_ids,
                         true_landmarks=None if ev is None or not truth else ev.true_points,
                         est_path=run.poses[:, :2],
                         true_path=None if ev is None or not truth else ev.truth_poses[:, :2])
        return fig

    def save(self, out, figures: bool = True, log=None) -> Path:
        """Write the result folder (docs/results.md; ``truth.tum`` and ``metrics.json``
        when evaluated; the error, NEES, NIS and map figures with ``figures``)."""
        from .io.results import write_metrics, write_slam_result
        ref = self.reference
        extra = {} if log is None else {"log": str(log)}
        from .metrics import unique_stamps
        write_slam_result(out, self.run, self.settings, extra=extra,
                          truth=None if ref is None else (*unique_stamps(ref.t, ref.poses),
                                                          ref.heading))
        if self.evaluation is not None:
            write_metrics(Path(out) / "metrics.json", self.evaluation.scores)
            if figures:
                _slam_figures(out, self.run, self.evaluation)
        self.out = Path(out)
        return self.out

    def __repr__(self) -> str:
        r = self.run
        s = (f"SlamResult({len(r.times)} poses, {len(r.map_ids)} landmarks, "
             f"{self.settings.association}")
        sc = self.scores
        if sc and sc.get("ate_rmse_m") is not None:
            s += f"; ATE {sc['ate_rmse_m']:.3f} m"
            if sc.get("mean_pose_nees") is not None:
                s += f", NEES {sc['mean_pose_nees']:.2f}"
        return s + ")"

    def _repr_png_(self) -> bytes:
        buf = _io.BytesIO()
        self.plot_map().savefig(buf, format="png", dpi=80)  # a bare Figure: no pyplot state
        return buf.getvalue()


def _slam_figures(out, run, ev) -> None:
    from .io.atomic import save_figure
    from .viz.slam import map_figure, nees_figure, nis_figure, pose_error_figure
    out = Path(out)
    save_figure(pose_error_figure(ev.t, ev.err, ev.covs, title="pose error with ±2σ"),
                out / "pose_errors.png")
    if ev.nees.size:
        save_figure(nees_figure(ev.nees_t, ev.nees), out / "nees.png")
    if run.nis.size:
        save_figure(nis_figure(run.nis_t, run.nis), out / "nis.png")
    save_figure(map_figure(run.map_means, run.map_covs, run.map_ids,
                           true_landmarks=ev.true_points, est_path=run.poses[:, :2],
                           true_path=ev.truth_poses[:, :2]), out / "map.png")


def slam(log, settings=None, truth=None, out=None, *, snapshot_every: int | None = None,
         progress=None, figures: bool = True, match_dist_m: float = 1.0) -> SlamResult:
    """EKF-SLAM on an event log (``slamnav slam``).

    Parameters
    ----------
    log : path or iterable of Record
    settings : SlamSettings, dict, or path of a TOML file, optional
        Default: the log's PARAM records and the SlamSettings defaults.
    truth : path, records or Reference, optional
        Ground truth: the result is then scored (``result.scores``).
    out : path, optional
        Write the result folder there (with truth also ``truth.tum``, ``metrics.json``
        and, with ``figures``, the PNG figures).
    snapshot_every : int, optional
        Keep the map every N scans (``map_history.npz``).
    progress : callable(done, total), optional
    match_dist_m : float
        Largest estimated-to-true landmark match distance, m.

    Returns
    -------
    SlamResult
    """
    from .smoothing import run_backend
    records = _records(log)
    if truth is not None:  # a truth without TRUTH records fails before the run
        truth = read_reference(truth, records)
    run = run_backend(records, _settings(settings), progress=progress,
                      snapshot_every=snapshot_every)
    res = SlamResult(run, run.settings, _records=records)
    if truth is not None:
        res.evaluate(truth, match_dist_m=match_dist_m)
    if out is not None:
        res.save(out, figures=figures, log=log if isinstance(log, (str, Path)) else None)
    return res


def solve_graph(graph, settings=None, out=None) -> SlamResult:
    """Solve a 2-D g2o graph with the batch back-end (``slamnav slam GRAPH.g2o``).

    Parameters
    ----------
    graph : path
        VERTEX_SE2 / VERTEX_XY / EDGE_SE2 / EDGE_SE2_XY (and GTSAM's BR, g2o's FIX)
        records, read by :func:`slamnav.io.g2o.read_g2o`.
    settings : SlamSettings, dict, or path of a TOML file, optional
        ``smoother.kernel``, ``kernel_k``, ``max_iterations``, ``rel_tol``.
    out : path, optional
        Write ``poses.csv`` (one row per pose vertex, ``t`` = the vertex id, marginal
        covariances), ``map.csv`` (the point vertices), ``trajectory.tum``,
        ``summary.json``, ``timing.json`` there.

    Returns
    -------
    SlamResult
    """
    from .io.g2o import read_g2o
    from .smoothing.posegraph import solve_pose_graph
    run = solve_pose_graph(read_g2o(graph), _settings(settings), source=str(graph))
    res = SlamResult(run, run.settings)
    if out is not None:
        from .io.results import write_slam_result
        write_slam_result(out, run, run.settings)
        res.out = Path(out)
    return res


def evaluate(estimate, truth=None, *, known_ids: bool | None = None,
             match_dist_m: float = 1.0, delta_m: float = 1.0, out=None):
    """Score a result folder or a trajectory file (``slamnav eval``).

    Parameters
    ----------
    estimate : path
        Result folder, ``.tum`` file or ``poses.csv``.
    truth : path, optional
        Event log or ``.tum``; default the folder's ``truth.txt`` / ``truth.tum``.
    out : path, optional
        Also write the scores to this JSON file.

    Returns
    -------
    slamnav.metrics.Evaluation
    """
    from .metrics.evaluate import evaluate_files
    ev = evaluate_files(estimate, truth, known_ids=known_ids, match_dist_m=match_dist_m,
                        delta_m=delta_m)
    if out is not None:
        from .io.results import write_metrics
        write_metrics(out, ev.scores)
    return ev


def simulate(scenario, seed: int | None = None, out=None, *, overrides=None,
             with_ids: bool = False, progress=None, figure: bool = True):
    """Simulate a scenario open loop (``slamnav simulate``).

    Parameters
    ----------
    scenario : str, path or ScenarioSettings
        A bundled name, a TOML file or settings.
    seed : int, optional
        Replaces the scenario's seed.
    out : path, optional
        Write ``log.txt``, ``truth.txt``, ``truth.tum``, ``scenario.toml``,
        ``simulation.json`` (and ``world.png`` with ``figure``).
    overrides : dict, optional
        Dotted scenario keys.

    Returns
    -------
    slamnav.simulation.SimRun
    """
    from .config.scenario import ScenarioSettings, load_scenario
    from .simulation import simulate as _simulate, write_simulation
    sc = scenario if isinstance(scenario, ScenarioSettings) else load_scenario(
        scenario, overrides=overrides)
    if seed is not None:
        sc = sc.model_copy(update={"seed": int(seed)})
    run = _simulate(sc, progress=progress)
    if out is not None:
        write_simulation(out, run, with_ids=with_ids)
        if figure:
            from .viz.sim import save_simulation_figure
            save_simulation_figure(f"{out}/world.png", run)
    return run


def dataset(name: str, path, out=None, *, settings=None, robot: int | None = None,
            known_ids: bool = False, loader: dict | None = None, figures: bool = True,
            write_log: bool = False, progress=None):
    """EKF-SLAM on a real dataset, scored against its ground truth (``slamnav dataset``).

    Parameters
    ----------
    name : str
        "victoria-park", "car-park", "mrclam" or "freiburg".
    path : path
        Its folder (or file).
    settings : dict, optional
        SlamSettings overrides on top of the dataset's defaults.
    loader : dict, optional
        Loader options (:func:`slamnav.datasets.options.loader_options`).

    Returns
    -------
    slamnav.datasets.runner.DatasetRun
        ``.metrics`` holds the scores (:data:`slamnav.metrics.SCORE_KEYS`).
    """
    import time

    from .datasets import load_dataset
    from .datasets.runner import dataset_settings, run_dataset, write_run
    t0 = time.perf_counter()
    ds = load_dataset(name, path, robot=robot,
                      known_ids=known_ids or (settings or {}).get("association") == "known",
                      **(loader or {}))
    t_load = time.perf_counter() - t0
    res = run_dataset(ds, dataset_settings(ds, settings, known_ids=known_ids),
                      progress=progress)
    res.metrics["load_wall_s"] = t_load
    if out is not None:
        write_run(out, res, write_log=write_log)
        if figures:
            from .viz.datasets import dataset_figures
            dataset_figures(out, res)
        res.metrics["total_wall_s"] = time.perf_counter() - t0
        from .io.results import write_metrics
        write_metrics(Path(out) / "metrics.json", res.metrics)
    return res


def mission(scenario, seed: int | None = None, out=None, *, overrides=None,
            report: bool | None = None, progress=None):
    """Start → goal → home (``slamnav mission``).

    Returns
    -------
    slamnav.mission.MissionRun
        ``.summary()``, ``.state``, ``.succeeded``.
    """
    from .config.scenario import ScenarioSettings, load_scenario
    from .mission import run_mission, write_mission_result
    ov = dict(overrides or {})
    if report is not None:
        ov["mission.report"] = report
    sc = scenario if isinstance(scenario, ScenarioSettings) else load_scenario(scenario,
                                                                               overrides=ov)
    run = run_mission(sc, seed=seed, progress=progress)
    if out is not None:
        arrays = write_mission_result(out, run)
        if run.scenario.mission.report:
            from .report import write_mission_report
            write_mission_report(out, run, arrays, progress=progress)
    return run


def navigate(scenario, seed: int | None = None, out=None, *, overrides=None,
             max_time_s: float | None = None, snapshot_every: int | None = 10):
    """The closed loop to the goal (``slamnav navigate``).

    Returns
    -------
    slamnav.mission.driver.NavigationRun
        ``.field`` holds the field arrays of ``field.npz``.
    """
    from .config.scenario import ScenarioSettings, load_scenario
    from .mission.driver import navigate_scenario
    from .mission.output import write_navigation_result
    sc = scenario if isinstance(scenario, ScenarioSettings) else load_scenario(
        scenario, overrides=overrides)
    run = navigate_scenario(sc, seed=seed, max_time_s=max_time_s,
                            snapshot_every=snapshot_every)
    if out is not None:
        write_navigation_result(out, run)
    return run


def _map(map_):
    if isinstance(map_, (str, Path)):
        from .io.results import read_map_csv
        return read_map_csv(map_)
    ids, means, covs = map_
    return np.asarray(ids), np.asarray(means, float), np.asarray(covs, float)


def _is_map_yaml(map_) -> bool:
    return isinstance(map_, (str, Path)) and Path(map_).suffix.lower() in (".yaml", ".yml")


def _map_or_grid(map_, grid):
    """``(map_, grid)`` with a map.yaml path given as ``map_`` moved to ``grid``; exactly
    one of the two must be given."""
    from .errors import InputError
    if grid is None and _is_map_yaml(map_):
        map_, grid = None, map_
    if (map_ is None) == (grid is None):
        raise InputError("give either a landmark map (map.csv or (ids, means, covs)) or an "
                         "occupancy map (grid=map.yaml)", key="grid")
    return map_, grid


def _loaded(settings, cls):
    from .config import load_settings
    return settings if isinstance(settings, cls) else load_settings(cls, dict(settings or {}))


def plan(map_, start, goal, settings=None, out=None, *, grid=None, unknown: str | None = None,
         seen=None, figure: bool = True, extra: dict | None = None):
    """Shortest route by dynamic programming on a grid with dead zones (``slamnav plan``).

    Parameters
    ----------
    map_ : path of a map.csv, (ids (n,), means (n, 2), covs (n, 2, 2)), path of a
        map.yaml, or None (with ``grid``)
    start, goal : ndarray, shape (2,)
    settings : PlannerSettings or dict, optional
    grid : path of a ROS map.yaml (+ its image), optional
        Plan on this occupancy map instead: the dead zones are its occupied cells
        inflated by robot radius + margin (``plan --grid``).
    unknown : {"occupied", "blocked", "free"}, optional
        With ``grid``: the policy for its unknown cells (default "occupied"; "blocked"
        = "occupied"), recorded as given.
    seen : ndarray, shape (m, 2), or path of a poses.csv, optional
        Where the landmark map was seen from (``settings.unknown_space == "blocked"``
        needs it); not with ``grid``.
    figure : bool
        With ``out``: also write ``plan.png``.
    extra : dict, optional
        More entries for ``summary.json`` (besides the input file, ``n_landmarks``,
        ``seen_from`` or the occupancy map's ``grid``, ``unknown``, ``map_resolution_m``,
        ``occupied_cells``).

    Returns
    -------
    slamnav.planning.PlanResult

    Raises
    ------
    InputError
        Both or neither of ``map_`` and ``grid``; ``seen`` with ``grid``; unknown space
        "blocked" on a landmark map without ``seen``.
    """
    from .config.planner import PlannerSettings
    from .errors import InputError
    map_, grid = _map_or_grid(map_, grid)
    s = _loaded(settings, PlannerSettings)
    st, gl = np.asarray(start, float), np.asarray(goal, float)
    if grid is not None:
        if seen is not None:
            raise InputError("seen applies to a landmark map; an occupancy map has its own "
                             "unknown cells", key="seen")
        return _plan_on_occupancy(grid, st, gl, s, unknown or "occupied", out, figure,
                                  extra)
    info = {}
    if isinstance(map_, (str, Path)):
        info["map"] = str(map_)
    ids, means, covs = _map(map_)
    info["n_landmarks"] = int(len(ids))
    if isinstance(seen, (str, Path)):
        from .io.results import read_poses_csv
        info["seen_from"] = str(seen)
        seen = read_poses_csv(seen)[1][:, :2]
    elif seen is None and s.unknown_space == "blocked":
        raise InputError("unknown space 'blocked' needs --seen-from POSES.csv (seen=, the "
                         "poses the map was seen from)", key="unknown_space")
    from .planning import plan_route
    res = plan_route(means, covs, st, gl, s, seen=seen)
    if out is not None:
        from .experiments.plan_repro import save_plan
        save_plan(out, res, s, means=means, start=st, goal=gl, figure=figure,
                  extra={**info, **(extra or {})})
    return res



def _plan_on_occupancy(path, start, goal, s, unknown, out, figure, extra):
    """The DP route on a map_server map (``plan --grid``); the files written with ``out``."""
    from .io.occmap import read_map_yaml
    from .planning import grid_from_occupancy, plan_on_grid
    m = read_map_yaml(path)
    grid = grid_from_occupancy(m.occupied, m.free, m.origin[:2], m.resolution, s,
                               unknown="occupied" if unknown == "blocked" else unknown)
    res = plan_on_grid(grid, start, goal, s)
    if out is None:
        return res
    from .experiments.plan_repro import save_plan
    save_plan(out, res, s, means=np.zeros((0, 2)), start=start, goal=goal, figure=False,
              extra={"grid": str(path), "unknown": unknown, "map_resolution_m": m.resolution,
                     "occupied_cells": int(m.occupied.sum()), **(extra or {})})
    if figure:
        from .viz.occupancy import occupancy_figure
        occupancy_figure(f"{out}/plan.png", m.occupied, m.free, m.origin[:2], m.resolution,
                         route_xy=res.path if res.reached else None, dead=grid.dead,
                         start=start, goal=goal,
                         title=f"route on {Path(path).name}: {res.status}\ndead zones: "
                         f"occupied{' + unknown' if unknown != 'free' else ''} cells "
                         f"inflated by robot radius {s.robot_radius_m:g} m + margin "
                         f"{s.margin_m:g} m")
    return res


def field_run(map_, start, goal, settings=None, out=None, *, grid=None,
              grid_block_m: float = 0.2, radii=None, seed: int = 0, grid_cells: int = 400,
              figure: bool = True, extra: dict | None = None):
    """A potential-field drive over a known map (``slamnav field``).

    Parameters
    ----------
    map_ : path of a map.csv, (ids (n,), means (n, 2), covs (n, 2, 2)), path of a
        map.yaml, or None (with ``grid``)
    start : ndarray, shape (2,) or (3,)
        X, Y (and heading, rad; default facing the goal).
    goal : ndarray, shape (2,)
    settings : FieldSettings or dict, optional
    grid : path of a ROS map.yaml (+ its image), optional
        Drive through this occupancy map instead: every occupied block of
        ``grid_block_m`` metres is a disc obstacle (``field --grid``).
    radii : ndarray, shape (n,), optional
        Physical radius of each landmark, m (default ``settings.obstacle_radius_m``);
        not with ``grid`` (its discs have their own).
    seed : int
        Seed of the random-walk escape (recorded in ``summary.json``).
    grid_cells : int
        Cells along the longer side of the field arrays.
    figure : bool
        With ``out``: also write ``field.png``.
    extra : dict, optional
        More entries for ``summary.json`` (besides ``seed`` and the input: ``map``, or
        ``grid``, ``grid_block_m``, ``obstacles``).

    Returns
    -------
    (FieldRun, dict)
        The run and the field arrays (``xs``, ``ys``, ``U``, ``grad``, ``obstacles``,
        ``radii``, ``virtual``).
    """
    from .config.field import FieldSettings
    from .errors import InputError
    from .mission.legs import field_on_map
    from .mission.setup import fixed_map_field
    map_, grid = _map_or_grid(map_, grid)
    s = _loaded(settings, FieldSettings)
    if grid is not None:
        if radii is not None:
            raise InputError("radii apply to a landmark map; an occupancy map's discs have "
                             "their own", key="radii")
        from .io.occmap import read_map_yaml
        from .planning import obstacles_from_occupancy
        m = read_map_yaml(grid)
        means, radii = obstacles_from_occupancy(m.occupied, m.origin[:2], m.resolution,
                                                grid_block_m)
        covs = np.zeros((len(means), 2, 2))
        info = {"grid": str(grid), "grid_block_m": grid_block_m,
                "obstacles": int(len(means))}
    else:
        _, means, covs = _map(map_)
        info = {"map": str(map_)} if isinstance(map_, (str, Path)) else {}
    gl = np.asarray(goal, float)
    run = field_on_map(means, covs, np.asarray(start, float), gl, s,
                       rng=np.random.default_rng(seed), radii=radii)
    arrays = fixed_map_field(run, means, covs, gl, s, grid_cells, radii=radii)
    if out is not None:
        from .mission.output import write_field_result
        write_field_result(out, run, arrays, gl, s,
                           extra={**info, "seed": int(seed), **(extra or {})})
        if figure:
            from .viz.field import save_field_figure
            save_field_figure(Path(out) / "field.png", arrays["xs"], arrays["ys"],
                              arrays["U"], arrays["grad"], path=run.path,
                              obstacles=arrays["obstacles"], radii=arrays["radii"],
                              start=run.poses[0, :2], goal=gl, virtual=arrays["virtual"],
                              title=f"η={s.eta:g}, ξ={s.xi:g}, ρ₀={s.rho0_m:g} m, escape="
                                    f"{s.escape_resolved}: {run.status}")
    return run, arrays


def calibrate(source, path=None, *, robots=(), out=None) -> dict:
    """Odometry scales and the drive's time constant estimated from a log, without ground
    truth or landmark ids (``slamnav calibrate``).

    Parameters
    ----------
    source : path or "mrclam"
        An event log, or ``"mrclam"`` with ``path`` the dataset folder.
    robots : sequence of int
        MRCLAM robots (default: every robot in the folder).
    out : path, optional
        Also write ``{"source": ..., "results": ...}`` as JSON.

    Returns
    -------
    dict
        Name (``"log"`` or ``"robotN"``) → :func:`slamnav.datasets.calibration.calibrate`
        result.
    """
    from .datasets.calibration import calibrate_log, calibrate_mrclam
    from .errors import InputError
    if source == "mrclam":
        if path is None:
            raise InputError("calibrate mrclam needs the dataset folder", key="path")
        results = calibrate_mrclam(path, robots)
    else:
        if path is not None:
            raise InputError("give either 'mrclam PATH' or one event log", key="path")
        results = {"log": calibrate_log(source)}
    if out is not None:
        from .io.atomic import write_json
        write_json(out, {"source": str(path or source), "results": results})
    return results


def sweep(scenario, out, *, kind: str = "slam", seeds=None, sets=(), grid=None, **kw):
    """Many runs (seeds × settings) on a local pool or Dask (``slamnav sweep``).

    ``kind``: ``slam``, ``navigate``, ``mission`` (simulated scenarios), ``dataset``
    (``scenario`` = ``NAME:PATH`` or a study TOML file) or ``mrclam-sim``
    (:mod:`slamnav.experiments.dataset_kind`).

    Other keywords (``workers``, ``scheduler``, ``save_runs``, ``prob``, ``figures``,
    ``progress``, ``dry_run``) go to :func:`slamnav.experiments.campaign.run_campaign`.

    Returns
    -------
    slamnav.experiments.campaign.SweepOutcome
        ``.report.rows`` are the runs.csv rows (the scores of :mod:`slamnav.metrics`).
    """
    from .experiments.campaign import run_campaign
    return run_campaign(kind, scenario, out, seeds=seeds, sets=sets, grid=grid, **kw)
