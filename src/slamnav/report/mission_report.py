"""The report of a mission run: figures, animation, index.md, index.html, view.html.

Figures (PNG, object API, saved atomically):

* ``map.png`` — true world and landmarks vs the estimated map with 2σ ellipses; true
  and estimated paths out and home, the DP route, the dead-reckoning run's true path;
* ``errors.png`` — error in x_r, y_r (cm) and φ_r (rad) with the filter's ±2σ;
* ``field.png`` — the potential field on the map estimated at the goal, with the path;
* ``plan.png`` — the DP solution space with dead zones and the route home;
* ``comparison.png`` — SLAM vs dead reckoning: true paths and distance to home;
* ``animation.gif`` (and ``animation.mp4`` when ffmpeg is installed).
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np

from ..geometry import wrap_angle
from ..io.atomic import save_figure, write_text

__all__ = ["write_mission_report", "index_markdown", "index_html", "KEY_ROWS"]

KEY_ROWS = (
    ("state", "final state"),
    ("reached_goal", "reached the goal (true error ≤ goal_success_m)"),
    ("returned_home", "returned home (true distance ≤ home_success_m)"),
    ("final_distance_to_start_true_m", "final distance to the start, true [m]"),
    ("final_distance_to_start_estimated_m", "final distance to the start, estimated [m]"),
    ("dead_reckoning_final_distance_to_start_true_m",
     "same mission on dead reckoning alone: final distance to the start, true [m]"),
    ("goal_error_true_m", "distance to the goal when the way out ended, true [m]"),
    ("path_length_to_goal_m", "path length to the goal (true) [m]"),
    ("route_home_length_m", "DP route home, planned length [m]"),
    ("path_length_home_m", "path length home (true) [m]"),
    ("duration_s", "duration [s]"),
    ("landmarks_mapped", "landmarks mapped"),
    ("collisions", "collisions (true world)"),
    ("min_clearance_m", "smallest clearance (true) [m]"),
    ("replans", "replans"),
)

FIGURES = (("map.png", "True vs estimated map (2σ ellipses), paths and the route home"),
           ("errors.png", "Pose error with the filter's ±2σ bounds"),
           ("field.png", "Potential field on the map estimated at the goal"),
           ("plan.png", "DP solution space with dead zones and the route home"),
           ("comparison.png", "EKF-SLAM vs dead reckoning alone"))


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.3f}" if math.isfinite(v) else str(v)
    return "—" if v is None else str(v)


def _map_figure(run):
    from ..viz.slam import map_figure
    from ..viz.world import plot_world

    d = run.slam
    sr = run.slam_run
    fig = map_figure(sr.map_means, sr.map_covs, true_landmarks=run.world.landmarks,
                     est_path=d.est_poses[:, :2], true_path=None,
                     title=f"{run.scenario.name} seed {run.scenario.seed}: map (2σ), "
                           f"{len(sr.map_ids)} landmarks")
    ax = fig.axes[0]
    plot_world(ax, run.world, show_posts=False, obstacle_color="0.85", wall_color="0.5",
               label=False)
    gp = d.goal_leg.true_poses
    ax.plot(gp[:, 0], gp[:, 1], "-", color="tab:red", lw=1.2, label="true path out")
    hp = d.home_true_path
    if len(hp):
        ax.plot(hp[:, 0], hp[:, 1], "-", color="tab:brown", lw=1.2, label="true path home")
    if len(d.route):
        ax.plot(d.route[:, 0], d.route[:, 1], "-", color="tab:green", lw=1.5, alpha=0.8,
                label="DP route home (planned)")
    if run.dead_reckoning is not None:
        q = run.dead_reckoning.true_poses
        ax.plot(q[:, 0], q[:, 1], ":", color="tab:purple", lw=1.0,
                label="dead reckoning only (true)")
    ax.plot(*d.start_true[:2], "s", color="k", ms=7, label="start / home")
    ax.plot(*d.goal_true, "*", color="gold", mec="k", ms=12, label="goal")
    pts = np.vstack([gp[:, :2], d.est_poses[:, :2], np.asarray(sr.map_means).reshape(-1, 2)])
    lo, hi = pts.min(axis=0) - 1.5, pts.max(axis=0) + 1.5
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.legend(fontsize=6, loc="best", ncols=2)
    return fig


def _errors_figure(run):
    from ..viz.slam import pose_error_figure
    d = run.slam
    err = d.est_poses - d.true_poses
    err[:, 2] = wrap_angle(err[:, 2])
    return pose_error_figure(d.times, err, d.est_covs,
                             title=f"{run.scenario.name} seed {run.scenario.seed}: "
                                   "pose error with ±2σ (way out, then home)")


def _comparison_figure(run):
    from matplotlib.figure import Figure

    from ..viz.world import plot_world
    d, dr = run.slam, run.dead_reckoning
    fig = Figure(figsize=(10, 4.2), layout="constrained")
    ax, ax2 = fig.subplots(1, 2, width_ratios=(1.6, 1))
    plot_world(ax, run.world, show_posts=False, label=False)
    ax.plot(d.true_poses[:, 0], d.true_poses[:, 1], "-", color="tab:red", lw=1.2,
            label="EKF-SLAM in the loop (true path)")
    home = d.start_true[:2]
    dist = np.hypot(*(d.true_poses[:, :2] - home).T)
    ax2.plot(d.times, dist, color="tab:red", label="EKF-SLAM")
    if dr is not None:
        ax.plot(dr.true_poses[:, 0], dr.true_poses[:, 1], "-", color="tab:purple", lw=1.0,
                label="dead reckoning only (true path)")
        ax2.plot(dr.times, np.hypot(*(dr.true_poses[:, :2] - home).T), color="tab:purple",
                 label="dead reckoning")
    ax.plot(*home, "s", color="k", ms=7, label="start / home")
    ax.plot(*d.goal_true, "*", color="gold", mec="k", ms=12, label="goal")
    pts = np.vstack([d.true_poses[:, :2]] + ([dr.true_poses[:, :2]] if dr is not None else []))
    lo, hi = pts.min(axis=0) - 2, pts.max(axis=0) + 2
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.legend(fontsize=7, loc="best")
    ax.set_title("true paths", fontsize=9)
    ax2.axhline(run.scenario.mission.home_success_m, color="0.5", ls="--", lw=0.8,
                label="home_success_m")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("true distance to the start [m]")
    ax2.legend(fontsize=7)
    ax2.grid(alpha=0.3)
    return fig


VIEWER_LINK = "Open the interactive viewer"
VIEWER_HINT = "time slider, map layers, errors and NEES over time (view.html)"


def _has_viewer(extras) -> bool:
    return any(f == "view.html" for f, _ in extras)


def index_markdown(summary: dict, figures, extras) -> str:
    """``index.md`` of a mission report.

    Parameters
    ----------
    summary : dict
        The mission's ``summary.json``.
    figures : list of (file, caption)
    extras : list of (file, caption)
        Other links (animation, viewer, data files).
    """
    sc = summary.get("scenario")
    lines = [f"# Mission report: {sc}, seed {summary.get('seed')}", "",
             f"States: {' → '.join(summary.get('states', []))}"
             + (f" — {summary['failure_reason']}" if summary.get("failure_reason") else ""),
             "", "| quantity | value |", "|---|---|"]
    if _has_viewer(extras):
        lines[1:1] = ["", f"**[{VIEWER_LINK}](view.html)** — {VIEWER_HINT}"]
    for key, label in KEY_ROWS:
        lines.append(f"| {label} | {_fmt(summary.get(key))} |")
    dr = summary.get("dead_reckoning")
    if dr:
        lines += ["", f"Dead-reckoning run: {dr.get('state')}, reached goal "
                      f"{_fmt(dr.get('reached_goal'))}, returned home "
                      f"{_fmt(dr.get('returned_home'))}, collisions {dr.get('collisions')}."]
    lines += ["", "Rerun: `slamnav mission scenario.toml --out DIR` (this folder's "
                  "`scenario.toml` holds the resolved settings and seed).", ""]
    for f, cap in figures:
        lines += [f"## {cap}", "", f"![{cap}]({f})", ""]
    if extras:
        lines += ["## Files", ""]
        lines += [f"- [{f}]({f}): {cap}" for f, cap in extras]
        lines.append("")
    return "\n".join(lines)


def index_html(summary: dict, figures, extras) -> str:
    """``index.html``: the same content as :func:`index_markdown`, self-contained."""
    e = html.escape
    sc = summary.get("scenario")
    rows = "".join(f"<tr><td>{e(label)}</td><td>{e(_fmt(summary.get(key)))}</td></tr>"
                   for key, label in KEY_ROWS)
    states = " → ".join(summary.get("states", []))
    why = summary.get("failure_reason") or ""
    figs = "".join(f'<figure><img src="{e(f)}" alt="{e(cap)}"><figcaption>{e(cap)}'
                   f"</figcaption></figure>" for f, cap in figures)
    links = "".join(f'<li><a href="{e(f)}">{e(f)}</a>: {e(cap)}</li>' for f, cap in extras)
    viewer = (f'<p class="viewer"><a href="view.html"><strong>{e(VIEWER_LINK)}</strong></a>'
              f" — {e(VIEWER_HINT)}</p>" if _has_viewer(extras) else "")
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>Mission report: {e(str(sc))}</title><style>"
        "body{font-family:sans-serif;max-width:1000px;margin:2em auto;padding:0 1em}"
        "table{border-collapse:collapse}td{border:1px solid #ccc;padding:3px 8px}"
        "img{max-width:100%}figure{margin:1.5em 0}figcaption{color:#555}"
        ".viewer{font-size:1.15em;padding:.5em .8em;background:#eef4fb;border:1px solid #9bc}"
        "</style></head>"
        f"<body><h1>Mission report: {e(str(sc))}, seed {e(str(summary.get('seed')))}</h1>"
        f"{viewer}"
        f"<p>States: {e(states)}{(' — ' + e(why)) if why else ''}</p>"
        f"<table>{rows}</table>{figs}<h2>Files</h2><ul>{links}</ul></body></html>\n")


def write_mission_report(out_dir, run, arrays: dict | None = None,
                         animation: bool | None = None, viewer: bool = True,
                         progress=None) -> list[str]:
    """Write the figures, animation, viewer and index pages into a mission result folder.

    Parameters
    ----------
    out_dir : str or Path
        The folder :func:`slamnav.mission.write_mission_result` wrote.
    run : MissionRun
    arrays : dict, optional
        Its return value (the field arrays); default ``{"field": run.field}``.
    animation : bool, optional
        Default ``run.scenario.mission.animation``.
    viewer : bool
        Write ``view.html`` (:func:`slamnav.viz.viewer.write_viewer`).
    progress : callable, optional
        ``progress(text)``.

    Returns
    -------
    list of str
        The report files written, relative to ``out_dir``.
    """
    from ..io.results import read_summary
    from ..viz.field import save_navigation_figure
    from ..viz.plan import plan_figure

    out = Path(out_dir)
    sc = run.scenario
    ms = sc.mission
    d = run.slam
    if arrays is None:
        arrays = {"field": run.field}  # the run's derived field; the report writes no results
    written = []
    save_figure(_map_figure(run), out / "map.png", dpi=100)
    save_figure(_errors_figure(run), out / "errors.png", dpi=90)
    fa = arrays["field"]
    gl = d.goal_leg
    save_navigation_figure(out / "field.png", fa, world=run.world,
                           true_xy=gl.true_poses[:, :2], est_xy=gl.est_poses[:, :2],
                           start=d.start_true[:2], goal=d.goal_est,
                           title=f"field on the map at the goal: η={sc.field.eta:g}, "
                                 f"ξ={sc.field.xi:g}, ρ₀={sc.field.rho0_m:g} m: {gl.status}")
    written += ["map.png", "errors.png", "field.png"]
    figures = [f for f in FIGURES if f[0] != "plan.png" or d.plans]
    if d.plans:
        p = d.plans[-1]
        fig = plan_figure(p, d.final_map[1], start=d.plan_poses[-1][:2], goal=d.home_est,
                          start_label="robot (at the goal)", goal_label="home")
        save_figure(fig, out / "plan.png", dpi=90)
        written.append("plan.png")
    save_figure(_comparison_figure(run), out / "comparison.png", dpi=90)
    written.append("comparison.png")
    if progress:
        progress("figures written")
    extras = []
    if animation if animation is not None else ms.animation:
        from .animation import write_animation
        dr = run.dead_reckoning
        files = write_animation(out / "animation.gif", world=run.world, times=d.times,
                                true_poses=d.true_poses, est_poses=d.est_poses,
                                snapshots=run.slam_run.snapshots, route=d.route,
                                dr_true=None if dr is None else (dr.times, dr.true_poses),
                                start=d.start_true[:2], goal=d.goal_true,
                                frames=ms.animation_frames, fps=ms.animation_fps,
                                dpi=ms.animation_dpi, title=f"{sc.name} seed {sc.seed}")
        for f in files:
            extras.append((f.name, "animation of the mission"))
            written.append(f.name)
        figures.append(("animation.gif", "Animation: true and estimated robot, the map "
                                         "growing, the route home"))
        if progress:
            progress("animation written")
    if viewer:
        from ..viz.viewer import write_viewer
        write_viewer(out, max_frames=800)
        extras.append(("view.html", "interactive viewer (time slider, layers)"))
        written.append("view.html")
    summary = read_summary(out / "summary.json")
    for f, cap in (("summary.json", "all numbers and the resolved settings"),
                   ("scenario.toml", "resolved scenario (rerun with it)"),
                   ("poses.csv", "estimated poses with covariance"),
                   ("map.csv", "estimated map"), ("log.txt", "event log (no truth)"),
                   ("truth.txt", "ground truth"),
                   ("route_home.csv", "planned route home"),
                   ("map.yaml", "occupancy grid the route home was planned on (ROS "
                                "map_server, with map.pgm; slamnav plan --grid)"),
                   ("dead_reckoning.csv", "true path of the dead-reckoning run")):
        if (out / f).is_file():
            extras.append((f, cap))
    write_text(out / "index.md", index_markdown(summary, figures, extras))
    write_text(out / "index.html", index_html(summary, figures, extras))
    written += ["index.md", "index.html"]
    return written
