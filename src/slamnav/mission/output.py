"""The result folders of ``field``, ``navigate`` and ``mission`` (C9), written through
:mod:`slamnav.io.results`. Writers write what the runs hold; they compute nothing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.results import (add_files, write_grid_npz, write_occupancy, write_path_csv,
                          write_summary)
from .setup import _settings_dict

__all__ = ["write_field_npz", "write_field_result", "write_run_logs", "write_navigation_result",
           "write_mission_result"]


def write_field_npz(path, arrays: dict) -> None:
    """``field.npz`` with ``xs (W,)``, ``ys (H,)``, ``U (H, W)`` (C9)."""
    write_grid_npz(path, arrays["xs"], arrays["ys"], U=arrays["U"])


def write_field_result(out_dir, run, arrays: dict, goal, settings,
                       extra: dict | None = None, path_name: str = "path.csv") -> dict:
    """Write ``path.csv``, ``summary.json`` and ``field.npz`` of a fixed-map run.

    Parameters
    ----------
    run : slamnav.planning.potential_field.FieldRun
    arrays : dict
        :func:`slamnav.mission.setup.fixed_map_field` of the run.
    goal : ndarray, shape (2,)
    settings : FieldSettings

    Returns
    -------
    dict
        ``arrays``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    means = arrays["obstacles"]
    write_path_csv(out / path_name, run.path)
    write_field_npz(out / "field.npz", arrays)
    summary = run.summary()
    summary["start"] = [float(v) for v in run.poses[0]]
    summary["goal"] = [float(v) for v in np.asarray(goal, float)]
    summary["n_obstacles"] = int(len(means))
    summary["settings"] = _settings_dict(settings)
    if extra:
        summary.update(extra)
    write_summary(out / "summary.json", summary)
    return arrays


def write_run_logs(out, scenario, log_records, truth_records, with_ids: bool,
                   command: str) -> None:
    """``log.txt`` (PARAM, ODOM, OBS; ids only ``with_ids``) and ``truth.txt``
    (LANDMARK, TRUTH) of a closed-loop run of ``slamnav <command>``."""
    from ..io.eventlog import write_log
    sc = scenario
    write_log(Path(out) / "log.txt", log_records, with_ids=with_ids,
              comments=[f"slamnav {command}: scenario {sc.name}, seed {sc.seed}, "
                        f"dt {sc.dt_s!r} s"])
    write_log(Path(out) / "truth.txt", truth_records,
              comments=[f"ground truth of scenario {sc.name}, seed {sc.seed}"])


def write_navigation_result(out_dir, run, scenario=None) -> dict:
    """Write the C9 result directory of a closed-loop navigation (no figures).

    Files: ``log.txt``, ``truth.txt`` (event logs), ``poses.csv``, ``map.csv``,
    ``trajectory.tum``, ``map_history.npz`` (EKF-SLAM files of docs/results.md, from the
    online filter; a replay of ``log.txt`` with :func:`slamnav.slam.run_slam` and the
    recorded settings gives the same numbers), ``path_to_goal.csv`` (the
    TRUE path driven, ``x,y``), ``field.npz`` (the field on the final estimated map)
    and ``summary.json`` (the SLAM summary plus ``status`` and ``navigation``).

    Parameters
    ----------
    out_dir : str or Path
    run : NavigationRun
    scenario : ScenarioSettings, optional
        Ignored (the run carries its resolved scenario); accepted for callers that pass it.

    Returns
    -------
    dict
        Arrays for a figure: the field (``xs``, ``ys``, ``U``, ``grad``), ``means``,
        ``radii``, the ``slam`` run.
    """
    from ..io.results import write_slam_result

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sc = run.scenario
    write_run_logs(out, sc, run.log_records, run.truth_records,
                   run.slam_settings.association == "known", "navigate")
    slam_run = run.slam_run
    nav = run.nav
    fs = sc.field
    arrays = dict(run.field)
    write_path_csv(out / "path_to_goal.csv", nav.true_poses[:, :2])
    write_field_npz(out / "field.npz", arrays)
    extra = {"status": nav.status, "navigation": nav.summary(),
             "scenario": sc.name, "seed": int(sc.seed),
             "goal": [float(v) for v in run.goal],
             "field_settings": _settings_dict(fs)}
    from ..metrics import unique_stamps
    write_slam_result(out, slam_run, run.slam_settings, extra=extra,
                      truth=(*unique_stamps(nav.times, nav.true_poses), True))
    add_files(out, {"log.txt", "truth.txt", "path_to_goal.csv", "field.npz"})
    arrays["slam"] = slam_run
    return arrays


def write_mission_result(out_dir, run) -> dict:
    """Write the result directory of a mission (C9), no figures.

    Files: ``log.txt``, ``truth.txt``, ``poses.csv``, ``map.csv``, ``trajectory.tum``,
    ``map_history.npz`` (the online filter over the whole mission), ``path_to_goal.csv``
    (TRUE path out), ``route_home.csv`` (the planned route, estimated frame),
    ``path_home.csv`` (TRUE path home), ``field.npz`` (the field on the map estimated
    at the goal), ``plan.npz`` (the DP's value and dead cells), ``map.yaml`` +
    ``map.pgm`` + ``grid.npz`` (with ``mission.home_map = "grid"``: the occupancy grid
    of the run's scans the last plan home was made on, estimated frame),
    ``dead_reckoning.csv`` (``t,x,y,theta``: the TRUE path of the robot driven on dead
    reckoning), ``scenario.toml`` (the resolved settings), ``summary.json`` and
    ``timing.json``.

    Parameters
    ----------
    out_dir : str or Path
    run : MissionRun

    Returns
    -------
    dict
        Arrays for the report: ``field`` (xs, ys, U, grad, means, radii).
    """
    from ..io.atomic import write_text
    from ..io.results import write_slam_result, write_timing, write_track_csv

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sc = run.scenario
    d = run.slam
    write_run_logs(out, sc, run.log_records, run.truth_records,
                   run.slam_settings.association == "known", "mission")
    files = {"log.txt", "truth.txt", "path_to_goal.csv", "field.npz", "scenario.toml"}
    write_path_csv(out / "path_to_goal.csv", d.goal_leg.true_poses[:, :2])
    if d.home_legs:
        write_path_csv(out / "path_home.csv", d.home_true_path)
        files.add("path_home.csv")
    if len(d.route):
        write_path_csv(out / "route_home.csv", d.route)
        files.add("route_home.csv")
    if d.plans:
        g = d.plans[-1].grid
        write_grid_npz(out / "plan.npz", np.asarray(g.xs, float), np.asarray(g.ys, float),
                       compress=False, value=np.asarray(d.plans[-1].value, float),
                       dead=np.asarray(g.dead, bool))
        files.add("plan.npz")
    if d.home_grid is not None:
        written = write_occupancy(out, d.home_grid, frame="estimate")
        files |= {p.name for p in written.values()}
    arrays = dict(run.field)
    write_field_npz(out / "field.npz", arrays)
    if run.dead_reckoning is not None:
        dr = run.dead_reckoning
        write_track_csv(out / "dead_reckoning.csv", dr.times, dr.true_poses)
        write_track_csv(out / "dead_reckoning_estimate.csv", dr.times, dr.est_poses)
        files |= {"dead_reckoning.csv", "dead_reckoning_estimate.csv"}
    from ..simulation.output import scenario_toml_text
    write_text(out / "scenario.toml", scenario_toml_text(sc).replace(
        "slamnav simulate scenario.toml", "slamnav mission scenario.toml"))
    summary = run.summary()
    summary["scenario_settings"] = sc.model_dump(mode="json")
    from ..metrics import unique_stamps
    write_slam_result(out, run.slam_run, run.slam_settings, extra=summary,
                      truth=(*unique_stamps(d.times, d.true_poses), True))
    add_files(out, files)
    timing = {"wall_s": round(float(run.wall_s), 3),
              "slam_drive_s": round(float(d.wall_s), 3),
              "dead_reckoning_drive_s": None if run.dead_reckoning is None else
              round(float(run.dead_reckoning.wall_s), 3),
              "plans_s": [p.summary().get("time_s", {}) for p in d.plans]}
    write_timing(out / "timing.json", timing)
    return {"field": arrays}
