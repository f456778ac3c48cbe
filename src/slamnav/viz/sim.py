"""Figure of a simulated run: the world, the true path, start, goal, landmarks seen."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..io.atomic import save_figure


def plot_simulation(world, poses, start_pose=None, goal=None, seen_ids=None,
                    title: str = "", ax=None, scan=None, sensor_offset=None):
    """Draw a world with the true path.

    Parameters
    ----------
    world : slamnav.world.World
    poses : ndarray, shape (T, 3)
        True poses, metres and radians.
    start_pose : ndarray, shape (3,), optional
    goal : ndarray, shape (2,), optional
    seen_ids : ndarray, shape (k,), int, optional
        Ids of the landmarks observed at least once (ringed).
    title : str
    ax : matplotlib Axes, optional
        Draw into it; otherwise a new figure is made.
    scan : (angles (B,), ranges (B,)), optional
        A raw laser scan to draw from the last pose.
    sensor_offset : ndarray, shape (3,), optional
        Sensor pose in the robot frame (for ``scan``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .world import plot_scan, plot_world
    if ax is None:
        fig = Figure(figsize=(7, 6), dpi=100)
        ax = fig.add_subplot(1, 1, 1)
    else:
        fig = ax.figure
    plot_world(ax, world)
    poses = np.asarray(poses, float).reshape(-1, 3)
    if len(poses):
        ax.plot(poses[:, 0], poses[:, 1], "-", color="tab:blue", lw=1.2, label="true path")
    if scan is not None and len(poses):
        plot_scan(ax, poses[-1], scan[0], scan[1], offset=sensor_offset)
    if seen_ids is not None and len(world.landmarks):
        seen = np.isin(np.asarray(world.landmark_ids), np.asarray(seen_ids, int))
        if np.any(seen):
            lm = np.asarray(world.landmarks)[seen]
            ax.plot(lm[:, 0], lm[:, 1], "o", mfc="none", mec="tab:green", ms=7, mew=1.0,
                    label=f"seen ({int(seen.sum())}/{len(seen)})")
    if start_pose is not None:
        x, y, th = (float(v) for v in np.asarray(start_pose, float)[:3])
        ax.plot([x], [y], "s", color="tab:blue", ms=7, label="start")
        ax.annotate("", xy=(x + np.cos(th), y + np.sin(th)), xytext=(x, y),
                    arrowprops=dict(arrowstyle="->", color="tab:blue"))
    if goal is not None:
        ax.plot([goal[0]], [goal[1]], "*", color="tab:red", ms=12, label="goal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    return fig


def save_simulation_figure(path, run) -> None:
    """Write the figure of a :class:`slamnav.simulation.SimRun` atomically (PNG/SVG/PDF)."""
    sc = run.scenario
    seen = np.unique(run.obs_true_ids[run.obs_true_ids >= 0])
    last = (run.scans[-1].angles, run.scans[-1].ranges) if run.scans else None
    fig = plot_simulation(run.world, run.poses, start_pose=sc.start_pose, goal=sc.goal,
                          seen_ids=seen, title=f"{sc.name} (seed {sc.seed})", scan=last,
                          sensor_offset=getattr(sc.sensor, "offset", None))
    save_figure(fig, path)


__all__ = ["plot_simulation", "save_simulation_figure"]
