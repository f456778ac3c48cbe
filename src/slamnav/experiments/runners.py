"""One run of a sweep: a pure function of (kind, resolved settings, seed).

A runner has the signature ``runner(settings, seed, out_dir) -> RunOutput``: it
returns a flat dict of metrics (floats, ints, strings, bools or None) and optional time
series (1-D arrays, e.g. pose NEES against time), and when ``out_dir`` is a directory it
also writes its result files there. :func:`execute_run` is what an engine executes: it
resolves the runner by import path (so spawned processes and Dask workers find it),
times it, catches its errors and returns the files it wrote as bytes, so that only the
client writes into the sweep directory.
"""

from __future__ import annotations

import functools
import importlib
import math
import os
import socket
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..errors import SlamnavError

#: kind -> "module:function" of its runner
KINDS: dict[str, str] = {
    "slam": "slamnav.experiments.runners:run_slam_kind",
    "navigate": "slamnav.experiments.runners:run_navigate_kind",
    "mission": "slamnav.experiments.runners:run_mission_kind",
    "dataset": "slamnav.experiments.dataset_kind:run_dataset_kind",
    "mrclam-sim": "slamnav.experiments.dataset_kind:run_dataset_kind",
}

#: kind -> "module:function" resolving (scenario, dotted overrides) into its settings,
#: for kinds whose scenario is not a simulated scenario (default: load_scenario)
RESOLVERS: dict[str, str] = {
    "dataset": "slamnav.experiments.dataset_kind:resolve_dataset",
    "mrclam-sim": "slamnav.experiments.dataset_kind:resolve_mrclam_sim",
}

#: kind -> seeds when neither --seeds nor a grid file gives them (default 0..9): a
#: real recording is the same for every seed unless a perturbation draws from it
DEFAULT_SEEDS: dict[str, list[int]] = {"dataset": [0]}

#: kind -> library function it needs (checked before a sweep starts)
REQUIRES: dict[str, str] = {
    "slam": "slamnav.slam:run_slam",
    "navigate": "slamnav.mission.driver:navigate_scenario",
    "mission": "slamnav.mission:run_mission",
}


def check_kind(kind: str, settings) -> None:
    """Fail before any run when ``kind`` cannot run ``settings``.

    Raises
    ------
    SlamnavError
        The library function of the kind is missing (not in this version).
    ConfigError
        ``navigate``/``mission`` on a scenario without a goal.
    """
    need = REQUIRES.get(kind)
    if need is not None:
        try:
            resolve_runner(need)
        except SlamnavError:
            raise SlamnavError(f"kind {kind!r} needs {need.replace(':', '.')}, which this "
                               "version of slamnav does not have yet") from None
    if kind in ("navigate", "mission") and getattr(settings, "goal", 0) is None:
        from ..errors import ConfigError
        raise ConfigError(f"kind {kind!r} needs a goal; add goal = [x, y] or "
                          "--set goal=[[x,y]]", key="goal")


@dataclass
class RunOutput:
    """What a runner returns.

    Attributes
    ----------
    metrics : dict
        Flat ``name -> scalar`` (float, int, str, bool or None); one runs.csv row.
    series : dict
        ``name -> ndarray`` of any shape, saved per run in ``runs/<key>.npz``
        (e.g. ``nees_t`` (T,), ``nees`` (T,), ``nis_t`` (K,), ``nis`` (K,)).
    """
    metrics: dict = field(default_factory=dict)
    series: dict = field(default_factory=dict)


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep.

    Attributes
    ----------
    key : str
        Hash of kind + canonical JSON of the resolved settings + seed.
    kind : str
        Run kind (a key of :data:`KINDS`) or a custom label.
    runner : str
        Import path ``module:function`` of the runner.
    settings : object
        The resolved, validated settings (a ``ScenarioSettings``).
    seed : int
        Seed of the run.
    params : dict
        The swept / overridden values, dotted key -> value (for the table).
    index : int
        Position of the parameter combination in the sweep (rows are sorted by it).
    save : bool
        Whether the runner writes a per-run result directory.
    """
    key: str
    kind: str
    runner: str
    settings: Any
    seed: int
    params: Mapping[str, Any]
    index: int = 0
    save: bool = False


def resolve_runner(path: str) -> Callable:
    """Import ``module:function``."""
    mod, _, name = path.partition(":")
    try:
        obj = importlib.import_module(mod)
        for part in name.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise SlamnavError(f"cannot load runner {path!r}: {exc}") from None
    return obj


def execute_run(spec: RunSpec) -> dict:
    """Run one spec; never raises for an error inside the run.

    Returns
    -------
    dict
        ``key``, ``ok`` (bool), ``metrics``, ``series``, ``files`` (relative path ->
        bytes, when ``spec.save``), ``error`` (one line or None), ``traceback``,
        ``wall_s``, ``host``, ``pid``.
    """
    out: dict[str, Any] = {"key": spec.key, "ok": False, "metrics": {}, "series": {},
                           "files": {}, "error": None, "traceback": None,
                           "host": socket.gethostname(), "pid": os.getpid()}
    t0 = time.perf_counter()
    try:
        fn = resolve_runner(spec.runner)
        if spec.save:
            with tempfile.TemporaryDirectory(prefix="slamnav-run-") as tmp:
                res = fn(spec.settings, spec.seed, Path(tmp))
                out["files"] = _read_tree(Path(tmp))
        else:
            res = fn(spec.settings, spec.seed, None)
        out["metrics"] = clean_metrics(res.metrics)
        out["series"] = dict(res.series)
        out["ok"] = True
    except Exception as exc:  # recorded, the sweep goes on
        msg = str(exc).splitlines()[0] if str(exc) else ""
        out["error"] = f"{type(exc).__name__}: {msg}"
        out["traceback"] = traceback.format_exc()
    out["wall_s"] = time.perf_counter() - t0
    out["env"] = run_env()
    return out


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """Hash of the slamnav source files (16 hex digits): which code made a result."""
    import hashlib
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def run_env() -> dict:
    """What could make numbers differ between machines: versions and kernels."""
    import sys
    from importlib.metadata import PackageNotFoundError, version
    try:
        own = version("slamnav")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        own = None
    env = {"slamnav": own, "code": code_fingerprint(), "python": sys.version.split()[0],
           "numpy": np.__version__}
    from ..slam.kernels import resolve_choice
    env["slam_kernel"] = resolve_choice()      # auto | numpy | numba (per filter: summary)
    return env


def _read_tree(root: Path) -> dict[str, bytes]:
    files = {}
    for p in sorted(root.rglob("*")):
        if p.is_file():
            files[p.relative_to(root).as_posix()] = p.read_bytes()
    return files


def clean_metrics(metrics: Mapping[str, Any]) -> dict:
    """Plain JSON scalars: numpy scalars unboxed, NaN/inf become None."""
    out = {}
    for k, v in metrics.items():
        if hasattr(v, "item") and not isinstance(v, (str, bytes)):
            v = v.item()
        if isinstance(v, float) and not math.isfinite(v):
            v = None
        if not (v is None or isinstance(v, (bool, int, float, str))):
            raise TypeError(f"metric {k!r} is not a scalar: {type(v).__name__}")
        out[str(k)] = v
    return out


# ---------------------------------------------------------------- the kinds

def match_gate_m(points: np.ndarray) -> float:
    """Landmark match distance: half the smallest true separation, within [0.2, 1] m."""
    pts = np.asarray(points, float).reshape(-1, 2)
    if len(pts) < 2:
        return 1.0
    d = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
    return float(np.clip(np.min(d[np.triu_indices(len(pts), 1)]) / 2, 0.2, 1.0))


def slam_metrics(run, truth_t, truth_poses, world, obs_true_ids, known: bool,
                 collided: bool = False) -> RunOutput:
    """Metrics and time series of a SLAM run against ground truth.

    Uses :func:`slamnav.metrics.evaluate` (truth moved into the filter's frame,
    landmarks matched by id for known association, else one to one by position within
    :func:`match_gate_m`). Pose NEES leaves out rows with a singular covariance (the
    exact start).

    Parameters
    ----------
    run : slamnav.slam.SlamRun
    truth_t, truth_poses : ndarray, shapes (R,), (R, 3)
    world : slamnav.world.World
    obs_true_ids : ndarray, shape (K,) int
        True id of every observation, -1 for false alarms.
    known : bool
        The filter was given the true ids.
    collided : bool
    """
    from ..stats import chi2_ppf

    from ..metrics import evaluate, map_nees
    true_pts = np.asarray(world.landmarks, float).reshape(-1, 2)
    true_ids = np.asarray(world.landmark_ids, int)
    e = evaluate(run.times, run.poses, truth_t, truth_poses, covs=run.pose_covs,
                 initial_pose=run.settings.initial_pose, map_ids=run.map_ids,
                 map_means=run.map_means, map_covs=run.map_covs, true_ids=true_ids,
                 true_points=true_pts, match_by_id=known, match_dist_m=match_gate_m(true_pts),
                 nis=run.nis)
    ev = e.scores
    nees_t, nees = e.nees_t, e.nees
    pos_err = np.hypot(e.err[:, 0], e.err[:, 1])
    m = e.match
    lm_nees = np.zeros(0)
    matched_true: set = set()
    if m is not None and m.est_index.size:
        lm_nees = np.asarray(map_nees(run.map_means[m.est_index], run.map_covs[m.est_index],
                                      e.true_points[m.true_index]), float).reshape(-1)
        matched_true = set(true_ids[m.true_index].tolist())
    ids = np.asarray(obs_true_ids, int).reshape(-1)
    seen = set(np.unique(ids[ids >= 0]).tolist())
    final_nees = float(nees[-1]) if len(nees) else None
    c = run.counts
    metrics = {
        "success": None if final_nees is None else bool(final_nees <= chi2_ppf(0.99, 3)),
        "final_position_error_m": ev.get("final_position_error_m"),
        "ate_rmse_m": ev.get("ate_rmse_m"),
        "ate_aligned_rmse_m": ev.get("ate_aligned_rmse_m"),
        "rpe_trans_rmse_m": ev.get("rpe_trans_rmse_m"),
        "rpe_rot_rmse_rad": ev.get("rpe_rot_rmse_rad"),
        "max_position_error_m": ev.get("max_position_error_m"),
        "heading_rmse_rad": ev.get("heading_rmse_rad"),
        "mean_pose_nees": ev.get("mean_pose_nees"),
        "pose_nees_final": final_nees,
        "mean_nis": ev.get("mean_nis"),
        "innovations": int(len(run.nis)),
        "map_rmse_m": ev.get("map_rmse_m"),
        "mean_landmark_nees": float(np.mean(lm_nees)) if len(lm_nees) else None,
        "map_nees_sum": float(np.sum(lm_nees)),
        "map_nees_count": int(len(lm_nees)),
        "landmarks_mapped": int(len(run.map_ids)),
        "landmarks_true_seen": int(len(seen)),
        "landmarks_matched": int(ev.get("landmarks_matched", 0)),
        "spurious_landmarks": int(ev.get("spurious_landmarks", 0)),
        "missed_landmarks": int(len(seen - matched_true)),
        "observations": int(c.get("obs", 0)),
        "false_alarms": int(np.sum(ids < 0)),
        "matched_obs": int(c.get("matched", 0)),
        "ambiguous_obs": int(c.get("ambiguous", 0)),
        "time_s": float(run.times[-1] - run.times[0]),
        "collided": bool(collided),
    }
    asg = getattr(run, "assignments", None)
    if not known and asg is not None and len(asg) == len(ids):
        # the association's decisions against the simulator's ids (false alarms: none)
        from ..metrics import association_scores
        sc = association_scores(ids, asg)
        for k in ("precision", "wrong", "duplicates", "impure"):
            metrics[f"association.{k}"] = sc[k]
    series = {"nees_t": nees_t, "nees": nees,
              "err_t": e.t, "pos_err": pos_err,
              "nis_t": np.asarray(run.nis_t, float), "nis": np.asarray(run.nis, float)}
    return RunOutput(metrics=metrics, series=series)


def run_slam_kind(scenario, seed: int, out_dir: Path | None) -> RunOutput:
    """Simulate ``scenario`` with ``seed`` and run EKF-SLAM on its log (C5 + C6).

    With ``slam.association = "known"`` the filter gets the simulator's true ids.
    """
    from ..simulation import simulate
    from ..smoothing import run_backend
    sim = simulate(scenario, seed=seed)
    known = scenario.slam.association == "known"
    run = run_backend(sim.log_records(with_ids=known), scenario.slam)
    out = slam_metrics(run, sim.times, sim.poses, sim.world, sim.obs_true_ids, known,
                       collided=sim.collided)
    if out_dir is not None:
        from ..io.results import write_slam_result
        from ..simulation import write_simulation
        write_simulation(out_dir, sim, with_ids=known)
        write_slam_result(out_dir, run, run.settings,
                          extra={"seed": int(seed), "metrics": clean_metrics(out.metrics)})
    return out


def _flatten_summary(d, prefix=""):
    out = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten_summary(v, name + "."))
        elif v is None or isinstance(v, (bool, int, float, str)) or (
                hasattr(v, "item") and np.ndim(v) == 0):
            out[name] = v
    return out


def run_navigate_kind(scenario, seed: int, out_dir: Path | None) -> RunOutput:
    """Closed-loop potential-field navigation to the goal with EKF-SLAM (C7).

    Metrics: the navigation summary (status, path length, clearance, collisions, goal
    errors) plus the online filter's SLAM metrics and NEES/NIS series.
    """
    from ..mission.driver import navigate_scenario
    res = navigate_scenario(scenario, seed=seed)
    nav = _flatten_summary(res.summary())
    for k in ("scenario", "seed", "goal"):
        nav.pop(k, None)
    slam_out = None
    if res.slam_run is not None:
        ids = np.concatenate([np.asarray(a, int).reshape(-1) for a in res.nav.obs_true_ids]) \
            if res.nav.obs_true_ids else np.zeros(0, int)
        slam_out = slam_metrics(res.slam_run, res.nav.times, res.nav.true_poses, res.world,
                                ids, res.slam_settings.association == "known",
                                collided=bool(res.collisions))
    m = {"success": res.status == "reached", "status": res.status}
    if slam_out is not None:
        m.update({k: v for k, v in slam_out.metrics.items() if k != "success"})
    m.update(nav)
    m["collided"] = bool(res.collisions)
    if out_dir is not None:
        from ..mission.output import write_navigation_result
        write_navigation_result(out_dir, res, scenario)
    return RunOutput(metrics=m, series={} if slam_out is None else slam_out.series)


def run_mission_kind(scenario, seed: int, out_dir: Path | None) -> RunOutput:
    """The full mission (``slamnav.mission.run_mission``): goal, plan home, drive home.

    Metrics: the mission summary (``reached_goal``, ``returned_home``, distances to the
    start, path lengths, durations, replans, collisions, clearance, state), ``success``
    = reached the goal and returned home, the dead-reckoning comparison's key numbers
    (``dead_reckoning.*``) and the online filter's SLAM metrics and NEES/NIS series.
    """
    from ..metrics import truth_arrays
    from ..mission import run_mission
    res = run_mission(scenario, seed=seed)
    summ = res.summary()
    drive = res.slam
    slam_out = None
    if res.slam_run is not None:
        ids = [np.asarray(a, int).reshape(-1) for leg in drive.legs
               for a in getattr(leg, "obs_true_ids", [])]
        ids.append(np.asarray([o.id for o in drive.first_obs if o.id is not None], int))
        tt, tp, _, _ = truth_arrays(res.truth_records)
        slam_out = slam_metrics(res.slam_run, tt, tp, res.world, np.concatenate(ids),
                                res.slam_settings.association == "known",
                                collided=bool(drive.collisions))
    m = {"success": bool(summ.get("reached_goal") and summ.get("returned_home"))}
    if slam_out is not None:
        m.update({k: v for k, v in slam_out.metrics.items() if k != "success"})
    skip = {"scenario", "seed", "start", "goal", "plans", "navigation", "dead_reckoning",
            "states"}
    m.update(_flatten_summary({k: v for k, v in summ.items() if k not in skip}))
    dr = summ.get("dead_reckoning")
    if isinstance(dr, dict):
        for k in ("reached_goal", "returned_home", "final_distance_to_start_true_m",
                  "collisions", "state"):
            m[f"dead_reckoning.{k}"] = dr.get(k)
    m.pop("dead_reckoning_final_distance_to_start_true_m", None)
    m["collided"] = bool(summ.get("collisions"))
    if out_dir is not None:
        from ..mission import write_mission_result
        write_mission_result(out_dir, res)
    return RunOutput(metrics=m, series={} if slam_out is None else slam_out.series)
