"""Animation of a mission: the true and estimated robot, the map growing, the route.

GIF through Pillow (a dependency of matplotlib) from frames blitted on an Agg canvas:
the static layers (world, axes, legend) are drawn once and each frame redraws only the
moving artists, which is many times faster than ``PillowWriter``'s full redraw per
frame. MP4 through matplotlib's ``FFMpegWriter`` only when ``ffmpeg`` is on the PATH.
Object API only (no pyplot, no backend switching); files are written atomically.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_open, write_bytes

__all__ = ["frame_indices", "ellipse_polylines", "write_animation", "have_ffmpeg"]


def have_ffmpeg() -> bool:
    """``ffmpeg`` is on the PATH (MP4 output possible)."""
    return shutil.which("ffmpeg") is not None


def frame_indices(n: int, frames: int) -> np.ndarray:
    """At most ``frames`` indices evenly spread over ``0..n-1``, last one included.

    Examples
    --------
    >>> frame_indices(10, 4).tolist()
    [0, 3, 6, 9]
    """
    if n <= 0:
        return np.zeros(0, int)
    k = min(int(frames), n)
    return np.unique(np.round(np.linspace(0, n - 1, k)).astype(int))


def ellipse_polylines(means, covs, k: float = 2.0, n: int = 20) -> np.ndarray:
    """k-σ ellipses as closed polylines, shape (m, n + 1, 2), metres."""
    means = np.asarray(means, float).reshape(-1, 2)
    covs = np.asarray(covs, float).reshape(-1, 2, 2)
    a = np.linspace(0.0, 2 * np.pi, n + 1)
    circ = np.stack([np.cos(a), np.sin(a)], axis=1)
    out = np.empty((len(means), n + 1, 2))
    for i, (m, c) in enumerate(zip(means, covs)):
        w, v = np.linalg.eigh(0.5 * (c + c.T))
        L = v * np.sqrt(np.clip(w, 0.0, None))
        out[i] = m + k * circ @ L.T
    return out


def _snapshot_at(snapshots, t):
    """The last snapshot at or before t (or the first)."""
    best = snapshots[0] if snapshots else None
    for s in snapshots:
        if s[0] <= t + 1e-9:
            best = s
        else:
            break
    return best


def write_animation(path, *, world, times, true_poses, est_poses, snapshots=(),
                    route=None, dr_true=None, start=None, goal=None, frames: int = 60,
                    fps: int = 8, dpi: int = 60, title: str = "", mp4: bool | None = None):
    """Write the mission animation (GIF, and MP4 next to it when ffmpeg is present).

    Parameters
    ----------
    path : str or Path
        The ``.gif`` file.
    world : slamnav.world.World
        The true world (drawn faintly).
    times : ndarray, shape (T,)
    true_poses, est_poses : ndarray, shape (T, 3)
    snapshots : sequence of (t, ids (n,), means (n, 2), covs (n, 2, 2))
        The estimated map over time.
    route : ndarray, shape (m, 2), optional
        The route home (drawn once the robot is on it).
    dr_true : (times (S,), poses (S, 3)), optional
        The true path of the dead-reckoning run.
    start, goal : ndarray, shape (2,), optional
    frames, fps, dpi : int
    title : str
    mp4 : bool, optional
        Also write ``path.with_suffix('.mp4')``; default: when ffmpeg is present.

    Returns
    -------
    list of Path
        The files written.
    """
    from matplotlib.animation import FFMpegWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from PIL import Image

    from ..viz.world import plot_world

    path = Path(path)
    times = np.asarray(times, float)
    tp = np.asarray(true_poses, float).reshape(-1, 3)
    ep = np.asarray(est_poses, float).reshape(-1, 3)
    idx = frame_indices(len(times), frames)
    snaps = list(snapshots)
    extra = [np.asarray(route, float).reshape(-1, 2)] if route is not None and len(route) \
        else []
    if snaps and len(snaps[-1][2]):
        extra.append(np.asarray(snaps[-1][2], float).reshape(-1, 2))
    pts = np.vstack([tp[:, :2], ep[:, :2]] + extra)
    lo, hi = pts.min(axis=0) - 1.5, pts.max(axis=0) + 1.5
    xmin, ymin, xmax, ymax = world.bounds
    lo = np.maximum(lo, (xmin, ymin))
    hi = np.minimum(hi, (xmax, ymax))
    # the figure's shape follows the scene's, so the map fills the frame
    h_in = float(np.clip(6.4 * (hi[1] - lo[1]) / max(hi[0] - lo[0], 1e-9) + 0.9, 3.0, 7.0))
    fig = Figure(figsize=(7.0, h_in), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    plot_world(ax, world, show_posts=False, obstacle_color="0.85", wall_color="0.6",
               label=False)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    if start is not None:
        ax.plot(*np.asarray(start, float)[:2], "s", color="k", ms=6, label="start / home")
    if goal is not None:
        ax.plot(*np.asarray(goal, float)[:2], "*", color="gold", mec="k", ms=11, label="goal")
    if dr_true is not None and len(dr_true[0]):
        d = np.asarray(dr_true[1], float)
        ax.plot(d[:, 0], d[:, 1], ":", color="tab:purple", lw=1.0,
                label="dead reckoning only (true)")
    (true_line,) = ax.plot([], [], "-", color="tab:red", lw=1.4, label="true path")
    (est_line,) = ax.plot([], [], "--", color="tab:blue", lw=1.0, label="EKF estimate")
    (route_line,) = ax.plot([], [], "-", color="tab:green", lw=1.2, alpha=0.8,
                            label="DP route home")
    (lm_pts,) = ax.plot([], [], "+", color="tab:orange", ms=5, label="map (2σ)")
    ell = LineCollection([], colors="tab:orange", linewidths=0.6)
    ax.add_collection(ell)
    (robot,) = ax.plot([], [], "o", color="tab:red", ms=6)
    ax.legend(loc="upper left", fontsize=6, framealpha=0.7, ncols=2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title, fontsize=8)
    clock = ax.text(0.99, 0.02, "", transform=ax.transAxes, ha="right", va="bottom",
                    fontsize=7)
    fig.tight_layout()
    dynamic = (ell, lm_pts, route_line, true_line, est_line, robot, clock)
    route_arr = None if route is None or not len(route) else np.asarray(route, float)
    route_from = None
    if route_arr is not None:
        # the route is drawn once the robot has left the goal
        d = np.hypot(*(ep[:, :2] - route_arr[0]).T)
        route_from = int(np.argmin(d))

    def draw(k):
        true_line.set_data(tp[:k + 1, 0], tp[:k + 1, 1])
        est_line.set_data(ep[:k + 1, 0], ep[:k + 1, 1])
        robot.set_data([tp[k, 0]], [tp[k, 1]])
        s = _snapshot_at(snaps, times[k])
        if s is not None and len(s[2]):
            m = np.asarray(s[2], float).reshape(-1, 2)
            lm_pts.set_data(m[:, 0], m[:, 1])
            ell.set_segments(list(ellipse_polylines(m, s[3])))
        if route_arr is not None and route_from is not None and k >= route_from:
            route_line.set_data(route_arr[:, 0], route_arr[:, 1])
        clock.set_text(f"t = {times[k]:.1f} s")

    # the static layers are drawn once; each frame redraws only the moving artists
    for a in dynamic:
        a.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in idx:
        canvas.restore_region(background)
        draw(int(k))
        for a in dynamic:
            ax.draw_artist(a)
        rgb = np.asarray(canvas.buffer_rgba())[..., :3].copy()
        images.append(Image.fromarray(rgb).quantize(colors=64, method=Image.Quantize.MEDIANCUT,
                                                    dither=Image.Dither.NONE))
    written = []
    with atomic_open(path, "wb") as fh:
        images[0].save(fh, format="GIF", save_all=True, append_images=images[1:],
                       duration=max(1, round(1000 / fps)), loop=0)
    written.append(path)
    if mp4 if mp4 is not None else have_ffmpeg():
        for a in dynamic:
            a.set_animated(False)
        with tempfile.TemporaryDirectory(prefix=".anim-", dir=path.parent) as tmp:
            mp = Path(tmp) / "a.mp4"
            mw = FFMpegWriter(fps=fps, metadata={"title": title})
            with mw.saving(fig, str(mp), dpi):
                for k in idx:
                    draw(int(k))
                    mw.grab_frame()
            write_bytes(path.with_suffix(".mp4"), mp.read_bytes())
        written.append(path.with_suffix(".mp4"))
    return written
