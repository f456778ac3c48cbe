"""Animation of a mission: the true and estimated robot, the map growing, the route.

GIF through Pillow (a dependency of matplotlib) from frames blitted on an Agg canvas:
the static layers (world, axes, legend) are drawn once and each frame redraws only the
moving artists, which is many times faster than ``PillowWriter``'s full redraw per
frame. MP4 (H.264, yuv420p, BT.709, ``+faststart``) from the same RGB frames piped to
``ffmpeg``/libx264: the one on the PATH, else the binary of the ``imageio-ffmpeg``
package (the ``[mp4]`` extra) so no system ffmpeg is needed; the frames are padded by one edge
pixel to even width and height (libx264 with 4:2:0 needs them even). The encode is
reproducible: one x264 thread, ``+bitexact``, no copied metadata, so the same frames and
the same ffmpeg give the same bytes. Object API only (no pyplot, no backend switching);
files are written atomically (a temporary name in the same folder, then ``os.replace``),
the MP4's too: ffmpeg writes a :class:`slamnav.io.atomic.HeldTemp` this process holds
locked, so a concurrent rerun's stale-file cleanup leaves it alone.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import numpy as np

from ..geometry import ellipse_points
from ..io.atomic import HeldTemp, atomic_open
from ..viz.frames import frame_indices

__all__ = ["frame_indices", "ellipse_polylines", "write_animation", "have_ffmpeg",
           "find_ffmpeg"]


def _bundled_ffmpeg() -> str | None:
    """The ffmpeg binary shipped by ``imageio-ffmpeg`` (the ``[mp4]`` extra), or None."""
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        exe = imageio_ffmpeg.get_ffmpeg_exe()
    except (RuntimeError, OSError):  # no binary for this platform in the wheel
        return None
    return exe if exe and os.path.isfile(exe) else None


def find_ffmpeg() -> str | None:
    """The ffmpeg to encode MP4 with: the one on the PATH, else imageio-ffmpeg's, else None.

    Returns
    -------
    str or None
        Path of the executable.
    """
    return shutil.which("ffmpeg") or _bundled_ffmpeg()


def have_ffmpeg() -> bool:
    """An ffmpeg is available (on the PATH or from imageio-ffmpeg): MP4 output possible."""
    return find_ffmpeg() is not None


def _ffmpeg_args(ffmpeg: str, out, width: int, height: int, fps: int, title: str) -> list:
    """The ffmpeg command line: raw RGB24 frames on stdin → H.264 MP4 at ``out``."""
    return [ffmpeg, "-hide_banner", "-loglevel", "error", "-y",
            "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}",
            "-framerate", str(int(fps)), "-i", "pipe:0", "-an",
            "-vf", "scale=out_color_matrix=bt709:out_range=tv,format=yuv420p",
            "-c:v", "libx264", "-preset", "medium", "-crf", "20", "-threads", "1",
            "-pix_fmt", "yuv420p", "-colorspace", "bt709", "-color_primaries", "bt709",
            "-color_trc", "bt709", "-color_range", "tv",
            "-map_metadata", "-1", "-metadata", f"title={title}",
            "-fflags", "+bitexact", "-flags:v", "+bitexact", "-movflags", "+faststart",
            "-f", "mp4", str(out)]


class _Mp4Pipe:
    """An ffmpeg process encoding RGB frames into a temporary file next to ``path``
    (a :class:`slamnav.io.atomic.HeldTemp`: locked by this process while ffmpeg writes
    it by name).

    :meth:`write` feeds one (h, w, 3) uint8 frame; :meth:`finish` waits for ffmpeg and
    renames the file into place, returning ``None`` or the reason it failed (the
    temporary file is then removed); :meth:`abort` stops everything.
    """

    def __init__(self, path: Path, width: int, height: int, fps: int, title: str):
        self.path = path
        self.pad = (height % 2, width % 2)
        self.error = None
        self.proc = None
        self._log = tempfile.TemporaryFile()
        self.temp = HeldTemp(path)
        self.tmp = self.temp.name
        ffmpeg = find_ffmpeg()
        if ffmpeg is None:
            self.error = ("ffmpeg not on PATH (install it, or the imageio-ffmpeg package: "
                          "pip install 'slamnav[mp4]')")
            return
        args = _ffmpeg_args(ffmpeg, self.tmp, width + self.pad[1], height + self.pad[0],
                            fps, title)
        try:
            self.proc = subprocess.Popen(args, stdin=subprocess.PIPE,
                                         stdout=subprocess.DEVNULL, stderr=self._log)
        except OSError as exc:
            self.error = f"ffmpeg could not be started: {exc}"

    def write(self, rgb: np.ndarray) -> None:
        if self.error is not None:
            return
        if any(self.pad):
            rgb = np.pad(rgb, ((0, self.pad[0]), (0, self.pad[1]), (0, 0)), mode="edge")
        try:
            self.proc.stdin.write(np.ascontiguousarray(rgb, np.uint8).tobytes())
        except OSError:  # BrokenPipeError: ffmpeg exited; finish() reports why
            self.error = "ffmpeg stopped reading frames"

    def _stderr(self) -> str:
        self._log.seek(0)
        text = self._log.read().decode("utf-8", "replace").strip()
        self._log.close()
        return text[-2000:]

    def finish(self) -> str | None:
        if self.proc is not None:
            with contextlib.suppress(OSError):
                self.proc.stdin.close()
            rc = self.proc.wait()
            if rc != 0:
                self.error = f"ffmpeg exited with status {rc}: {self._stderr() or '-'}"
        if self.error is None:
            try:
                self.temp.publish()
            except OSError as exc:
                self.error = f"the MP4 could not be moved into place: {exc}"
        if not self._log.closed:
            self._log.close()
        if self.temp.held:
            self.temp.discard()
        return self.error

    def abort(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        if not self._log.closed:
            self._log.close()
        if self.temp.held:
            self.temp.discard()


def ellipse_polylines(means, covs, k: float = 2.0, n: int = 20) -> np.ndarray:
    """k-σ ellipses as closed polylines, shape (m, n + 1, 2), metres
    (:func:`slamnav.geometry.ellipse_points`)."""
    return ellipse_points(means, covs, k, n)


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
        Also write ``path.with_suffix('.mp4')`` (H.264, yuv420p, the GIF's frames padded
        to even width and height); default: when an ffmpeg is found (PATH, else imageio-ffmpeg). When the encode
        fails, ``True`` raises and the default warns (the GIF is written either way).

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    RuntimeError
        ``mp4=True`` and ffmpeg is missing or failed.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    from PIL import Image

    from ..viz.world import plot_world

    path = Path(path)
    mp4_path = path.with_suffix(".mp4")
    want_mp4 = have_ffmpeg() if mp4 is None else bool(mp4)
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
    height, width = np.asarray(canvas.buffer_rgba()).shape[:2]  # the frames' pixels
    pipe = None
    if want_mp4:
        path.parent.mkdir(parents=True, exist_ok=True)
        pipe = _Mp4Pipe(mp4_path, width, height, fps, title)
    images = []
    try:
        for k in idx:
            canvas.restore_region(background)
            draw(int(k))
            for a in dynamic:
                ax.draw_artist(a)
            rgb = np.asarray(canvas.buffer_rgba())[..., :3].copy()
            if pipe is not None:
                pipe.write(rgb)
            images.append(Image.fromarray(rgb).quantize(
                colors=64, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE))
        written = []
        with atomic_open(path, "wb") as fh:
            images[0].save(fh, format="GIF", save_all=True, append_images=images[1:],
                           duration=max(1, round(1000 / fps)), loop=0)
        written.append(path)
    except BaseException:
        if pipe is not None:
            pipe.abort()
        raise
    if pipe is not None:
        error = pipe.finish()
        if error is None:
            written.append(mp4_path)
        elif mp4:
            raise RuntimeError(f"{mp4_path}: {error}")
        else:
            warnings.warn(f"{mp4_path} not written: {error}", RuntimeWarning, stacklevel=2)
    return written
