"""One self-contained HTML page to explore a result directory (C9) in a browser.

Python reads the run's files, decimates them into a compact JSON payload (at most
``max_frames`` slider frames, rays and map snapshots capped, numbers rounded to
mm / mrad / ms) and embeds it with the hand-written JS/CSS from ``viz/assets/`` in one
HTML file: no network, no external JS library. The page draws on a Canvas 2D with a
time slider, play/pause, layer toggles, wheel zoom, drag pan and time plots linked to
the slider; it exposes ``window.slamnavViewer`` (``setFrame(i)``, ``state()``,
``setLayer(name, on)``) for tests.

Files read (all optional but ``poses.csv``; unknown files are ignored):
``poses.csv``, ``map.csv``, ``map_history.npz``, ``summary.json``, ``metrics.json``,
``simulation.json``,
``log.txt`` (OBS → rays), ``truth.txt`` (TRUTH, LANDMARK), ``truth.csv`` / ``gps.csv``
(header with ``t,x,y`` and optionally ``theta``/``th``), ``path_to_goal.csv``,
``route_home.csv``, ``path_home.csv``, ``path.csv`` (``x,y``), ``dead_reckoning.csv``
(``t,x,y,theta``), ``field.npz`` (xs, ys, U),
``plan.npz`` (xs, ys, value, dead), ``map.yaml`` + its image (an occupancy grid, e.g. the
one a mission planned home on). Without ``poses.csv`` the robot shown is the ground
truth (a simulation before SLAM) or follows ``path.csv`` (a fixed-map field run).
"""

from __future__ import annotations

import base64
import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry import cov_ellipse, wrap_angle
from ..metrics import chi2_band, evaluate
from .frames import frame_indices
from ..io.atomic import write_text
from ..io.results import (has_no_heading_mark, read_grid_npz, read_json, read_map_csv, read_map_history,
                          read_map_yaml, read_path_csv, read_poses_csv, read_track_csv,
                          read_truth_csv)

PATH_FILES = ("path_to_goal.csv", "route_home.csv", "path_home.csv", "path.csv")
TRUTH_CSV_FILES = ("truth.csv", "gps.csv")
TRACK_FILES = ("dead_reckoning.csv",)  # other timed trajectories (header t,x,y,theta[,...])
SCHEMA_VERSION = 1
PLOT_RES = 1e5  # time-plot values in 10 µm / 10 µrad steps (errors are often mm-small)


# ------------------------------------------------------------------ readers

def _read_events(path: Path, want_obs: bool):
    """OBS (t, r, b), TRUTH (t, x, y, th), LANDMARK (id, x, y) from an event log."""
    from ..io.eventlog import iter_log
    from ..types import Landmark, Obs, Truth
    obs, truth, lms = [], [], []
    for rec in iter_log(path, skip_unknown=True):
        if isinstance(rec, Obs):
            if want_obs:
                obs.append((rec.t, rec.range, rec.bearing))
        elif isinstance(rec, Truth):
            truth.append((rec.t, rec.x, rec.y, rec.th))
        elif isinstance(rec, Landmark):
            lms.append((rec.id, rec.x, rec.y))
    return (np.asarray(obs, float).reshape(-1, 3), np.asarray(truth, float).reshape(-1, 4),
            np.asarray(lms, float).reshape(-1, 3))


# ------------------------------------------------------------------ run data

@dataclass
class RunData:
    """Everything the viewer shows, as read from a result directory."""
    name: str                           # the page title (:func:`run_title`)
    t: np.ndarray                       # (T,)
    poses: np.ndarray                   # (T, 3)
    covs: np.ndarray                    # (T, 3, 3)
    map_ids: np.ndarray | None = None   # final map
    map_means: np.ndarray | None = None
    map_covs: np.ndarray | None = None
    history: object | None = None       # MapHistory (io.results)
    obs: np.ndarray | None = None       # (k, 3) t, range, bearing
    truth_t: np.ndarray | None = None
    truth_xy: np.ndarray | None = None
    truth_th: np.ndarray | None = None
    truth_source: str | None = None
    true_landmarks: np.ndarray | None = None  # (n, 3) id, x, y
    paths: dict = field(default_factory=dict)
    tracks: dict = field(default_factory=dict)  # name -> (t (m,), poses (m,3))
    field_grid: dict | None = None
    plan_grid: dict | None = None
    occupancy: object | None = None     # MapImage of map.yaml (io.occmap)
    info: dict = field(default_factory=dict)   # summary / metrics / simulation JSON
    files_used: list = field(default_factory=list)
    robot_source: str = "poses.csv"     # or "truth" / "path" when there is no poses.csv
    notes: list = field(default_factory=list)


def run_title(result_dir: str | Path, info: dict) -> str:
    """A page title that says what the run is, from its own files (not the folder name).

    Parameters
    ----------
    result_dir : str or Path
        Used only when the files say nothing (then the folder's name).
    info : dict
        ``summary`` / ``metrics`` / ``simulation`` JSON of the run (:attr:`RunData.info`).

    Returns
    -------
    str
        E.g. ``"default-mission seed 0: mission (done)"``, ``"mrclam: EKF-SLAM (nn)"``,
        ``"small-loop seed 1: simulation"``.
    """
    s = info.get("summary") or {}
    sim = info.get("simulation") or {}

    def seed(d):
        return f" seed {d['seed']}" if d.get("seed") is not None else ""

    settings = s.get("settings") if isinstance(s.get("settings"), dict) else {}
    assoc = settings.get("association")
    if s.get("scenario"):
        kind = "mission" if "returned_home" in s else "navigation"
        status = s.get("state") or s.get("status")
        return f"{s['scenario']}{seed(s)}: {kind}" + (f" ({status})" if status else "")
    ds = s.get("dataset")
    if isinstance(ds, dict) and ds.get("dataset"):
        return f"{ds['dataset']}: EKF-SLAM" + (f" ({assoc})" if assoc else "")
    if sim.get("scenario"):
        return f"{sim['scenario']}{seed(sim)}: simulation"
    if "counts" in s and settings:
        log = f" of {s['log']}" if s.get("log") else ""
        return "EKF-SLAM" + (f" ({assoc})" if assoc else "") + log
    if s.get("status") and "escapes" in s:
        return f"potential field: {s['status']}"
    if s.get("status") and "grid_shape" in s:
        return f"DP plan: {s['status']}"
    return Path(result_dir).resolve().name


def load_run(result_dir: str | Path, *, rays: bool = True) -> RunData:
    """Read a result directory (C9) for the viewer.

    Parameters
    ----------
    result_dir : str or Path
    rays : bool
        Read OBS records from ``log.txt`` (they can be many).

    Raises
    ------
    InputError
        Not a directory, missing ``poses.csv``, or a malformed file (file:line / key).
    """
    d = Path(result_dir)
    if not d.is_dir():
        raise InputError("not a result directory", path=str(d))
    empty = np.zeros(0)
    run = RunData(name=d.resolve().name, t=empty, poses=empty.reshape(0, 3),
                  covs=empty.reshape(0, 3, 3))
    if (d / "map.csv").is_file():
        run.map_ids, run.map_means, run.map_covs = read_map_csv(d / "map.csv")
        run.files_used.append("map.csv")
    if (d / "map_history.npz").is_file():
        run.history = read_map_history(d / "map_history.npz")
        run.files_used.append("map_history.npz")
    for name in ("summary.json", "metrics.json", "simulation.json"):
        if (d / name).is_file():
            run.info[name.split(".")[0]] = read_json(d / name)
            run.files_used.append(name)
    run.name = run_title(d, run.info)
    if (d / "log.txt").is_file():
        obs, tr, lm = _read_events(d / "log.txt", want_obs=rays)
        run.files_used.append("log.txt")
        run.obs = obs if rays else None
        if len(tr):  # a log may carry truth inline
            run.truth_t, run.truth_xy, run.truth_th = tr[:, 0], tr[:, 1:3], tr[:, 3]
            run.truth_source = "log.txt"
        if len(lm):
            run.true_landmarks = lm
    if (d / "truth.txt").is_file():
        _, tr, lm = _read_events(d / "truth.txt", want_obs=False)
        run.files_used.append("truth.txt")
        if len(tr):
            run.truth_t, run.truth_xy, run.truth_th = tr[:, 0], tr[:, 1:3], tr[:, 3]
            run.truth_source = "truth.txt"
            if has_no_heading_mark(d / "truth.txt") or not np.any(tr[:, 3]):
                run.truth_th = None  # GPS truth: TRUTH th is a placeholder 0
        if len(lm):
            run.true_landmarks = lm
    if run.truth_t is None:
        for name in TRUTH_CSV_FILES:
            if (d / name).is_file():
                tt, xy, th = read_truth_csv(d / name)
                if len(tt):
                    run.truth_t, run.truth_xy, run.truth_th = tt, xy, th
                    run.truth_source = name
                    run.files_used.append(name)
                    break
    for name in TRACK_FILES:
        if (d / name).is_file():
            tt, pp = read_track_csv(d / name)
            run.tracks[name.removesuffix(".csv")] = (tt, pp)
            run.files_used.append(name)
    for name in PATH_FILES:
        if (d / name).is_file():
            run.paths[name.removesuffix(".csv")] = read_path_csv(d / name)
            run.files_used.append(name)
    if (d / "field.npz").is_file():
        run.field_grid = read_grid_npz(d / "field.npz", ("U",))
        run.files_used.append("field.npz")
    if (d / "plan.npz").is_file():
        run.plan_grid = read_grid_npz(d / "plan.npz", ("value", "dead"))
        run.files_used.append("plan.npz")
    if (d / "map.yaml").is_file():
        run.occupancy = read_map_yaml(d / "map.yaml")
        run.files_used.append("map.yaml")
    _robot_track(d, run)
    return run


def _robot_track(d: Path, run: RunData) -> None:
    """The slider's poses: poses.csv; without it the true path (a simulation before
    SLAM) or path.csv (a fixed-map field run); with none of them, poses.csv is missing."""
    if (d / "poses.csv").exists() or (run.truth_t is None and "path" not in run.paths):
        run.t, run.poses, run.covs = read_poses_csv(d / "poses.csv")
        if len(run.t) == 0:
            raise InputError("no pose rows", path=str(d / "poses.csv"), line=2)
        run.files_used.insert(0, "poses.csv")
    elif run.truth_t is not None and len(run.truth_t):
        th = run.truth_th if run.truth_th is not None else np.zeros(len(run.truth_t))
        run.t = run.truth_t
        run.poses = np.column_stack([run.truth_xy, th])
        run.covs = np.zeros((len(run.t), 3, 3))
        run.robot_source = "truth"
        run.truth_t = run.truth_xy = run.truth_th = None  # drawn once, as the robot
        run.notes.append("no poses.csv: the robot shown is the ground truth")
    else:
        p = run.paths["path"]
        if len(p) < 1:
            raise InputError("no points", path=str(d / "path.csv"), line=2)
        head = np.arctan2(np.diff(p[:, 1]), np.diff(p[:, 0]))
        head = np.append(head, head[-1:]) if len(head) else np.zeros(1)
        run.t = np.arange(len(p), dtype=float)
        run.poses = np.column_stack([p, head])
        run.covs = np.zeros((len(p), 3, 3))
        run.robot_source = "path"
        run.notes.append("no poses.csv: the robot follows path.csv; t is the step index")


# ------------------------------------------------------------------ payload

def _mm(a, per_unit: float = 1000.0) -> list:
    """Metres → integer millimetres (or 1/per_unit steps; non-finite, or too large for
    a browser's exact integers (|v| > 2⁵³ steps) → None)."""
    a = np.asarray(a, float)
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.round(a * per_unit)
    ok = np.abs(out) <= 2.0 ** 53          # False for inf and NaN as well
    if np.all(ok):
        return out.astype(np.int64).tolist()
    return [int(v) if k else None for v, k in zip(out.tolist(), ok.tolist())]


def _quantise_grid(z: np.ndarray, *, log: bool = False, clip_pct: float = 98.0):
    """Grid values → bytes 0..254 (255 = no value), plus the value range shown."""
    z = np.asarray(z, float)
    ok = np.isfinite(z)
    q = np.full(z.shape, 255, np.uint8)
    if not ok.any():
        return q, (0.0, 0.0)
    v = z[ok]
    lo = float(v.min())
    hi = float(np.percentile(v, clip_pct))
    if hi <= lo:
        hi = float(v.max())
    if log:
        f = lambda u: np.log1p(np.clip(u, lo, hi) - lo)  # noqa: E731 - the potential spans decades
        s = f(z[ok]) / max(f(np.asarray(hi)), 1e-300)
    else:
        s = (np.clip(z[ok], lo, hi) - lo) / max(hi - lo, 1e-300)
    q[ok] = np.round(np.clip(s, 0.0, 1.0) * 254).astype(np.uint8)
    return q, (lo, hi)


def _grid_payload(xs, ys, q, label, kind, vrange, max_cells):
    """Decimate a grid to about max_cells cells and pack it as base64 bytes."""
    xs = np.asarray(xs, float)
    ys = np.asarray(ys, float)
    step = max(1, int(math.ceil(math.sqrt(q.size / max_cells))))
    q = q[::step, ::step]
    xs = xs[::step]
    ys = ys[::step]
    dx = float(xs[1] - xs[0]) if xs.size > 1 else step * 1.0
    dy = float(ys[1] - ys[0]) if ys.size > 1 else step * 1.0
    if dy < 0:  # rows stored top-down: flip to ys increasing
        q, ys, dy = q[::-1], ys[::-1], -dy
    if dx < 0:
        q, xs, dx = q[:, ::-1], xs[::-1], -dx
    return {"label": label, "kind": kind, "w": int(q.shape[1]), "h": int(q.shape[0]),
            "x0": round(float(xs[0]) - dx / 2, 3), "y0": round(float(ys[0]) - dy / 2, 3),
            "dx": round(dx, 6), "dy": round(dy, 6),
            "vmin": float(f"{vrange[0]:.6g}"), "vmax": float(f"{vrange[1]:.6g}"),
            "data": base64.b64encode(np.ascontiguousarray(q).tobytes()).decode("ascii")}


def _scalars(d: dict, prefix: str = "", out=None, depth: int = 0) -> dict:
    """Flatten the scalar entries of a JSON object (two levels) for the info panel."""
    out = {} if out is None else out
    for k in sorted(d):
        v = d[k]
        key = f"{prefix}{k}"
        if isinstance(v, bool) or v is None:
            out[key] = v
        elif isinstance(v, (int, float)):
            out[key] = float(f"{v:.6g}") if isinstance(v, float) else v
        elif isinstance(v, str) and len(v) <= 80:
            out[key] = v
        elif isinstance(v, dict) and depth < 1 and k not in ("settings", "config"):
            _scalars(v, key + ".", out, depth + 1)
        if len(out) >= 60:
            break
    return out


def _sensor_offset(run: RunData) -> list:
    """Sensor pose in the robot frame from summary.json's settings (rays start there)."""
    so = run.info.get("summary", {}).get("settings", {})
    so = so.get("sensor_offset") if isinstance(so, dict) else None
    try:
        v = [float(a) for a in so]
    except (TypeError, ValueError):
        return [0, 0, 0]
    if len(v) != 3 or not all(math.isfinite(a) for a in v):
        return [0, 0, 0]
    return _mm(v)


def build_payload(run: RunData, *, max_frames: int = 2000, max_rays: int = 64,
                  max_map_entries: int = 60_000, max_path_points: int = 5000,
                  max_grid_cells: int = 90_000) -> dict:
    """The JSON-able payload the page draws (decimated, rounded).

    Parameters
    ----------
    run : RunData
    max_frames : int
        Slider frames (pose rows kept, evenly spread over the run, ends kept).
    max_rays : int
        Observation rays per frame at most.
    max_map_entries : int
        Landmark rows summed over the map snapshots kept.
    max_path_points : int
        Points per planned path at most.
    max_grid_cells : int
        Cells per field/plan grid at most (decimated by striding).

    Returns
    -------
    dict
    """
    if max_frames < 2:
        raise InputError("max_frames must be at least 2", key="max_frames")
    T = len(run.t)
    if T == 0:
        raise InputError("no poses to show")
    fi = frame_indices(T, max_frames)
    ft = run.t[fi]
    fp = run.poses[fi]
    fc = run.covs[fi]
    F = len(fi)
    ell = cov_ellipse(fc[:, :2, :2])
    frames = {"t": np.round(ft * 1000).astype(np.int64).tolist(), "x": _mm(fp[:, 0]),
              "y": _mm(fp[:, 1]), "th": _mm(wrap_angle(fp[:, 2])),
              "ea": _mm(ell[:, 0]), "eb": _mm(ell[:, 1]), "eang": _mm(ell[:, 2]),
              "src": fi.tolist() if T > F else None}
    payload: dict = {"v": SCHEMA_VERSION, "title": run.name, "nPoses": T, "frames": frames,
                     "filesUsed": run.files_used}
    # full-resolution estimated trajectory would be too big for long runs: frames only
    xs_all = [fp[:, 0]]
    ys_all = [fp[:, 1]]

    # ---- truth
    plots = []
    truth = None
    err = None
    true_lm = run.true_landmarks
    if run.truth_t is not None and len(run.truth_t):
        tt = run.truth_t
        dt_med = float(np.median(np.diff(tt))) if len(tt) > 1 else 1.0
        heading = run.truth_th is not None
        tpose = np.column_stack([run.truth_xy, run.truth_th if heading else np.zeros(len(tt))])
        init = ((run.info.get("summary") or {}).get("settings") or {}).get("initial_pose")
        # the one evaluation (metrics.json's numbers), at the frames
        ev = evaluate(ft, fp, tt, tpose, covs=fc, truth_heading=heading, initial_pose=init,
                      true_points=None if true_lm is None else true_lm[:, 1:3],
                      max_gap_s=max(1.0, 5 * dt_med))
        tp = ev.truth_poses
        if true_lm is not None and ev.true_points is not None:
            true_lm = np.column_stack([true_lm[:, 0], ev.true_points])
        ok = np.isin(ft, ev.t)
        ex, ey, eth = (np.full(F, np.nan) for _ in range(3))
        ex[ok], ey[ok], eth[ok] = ev.err[:, 0], ev.err[:, 1], ev.err[:, 2]
        tx, ty = fp[:, 0] - ex, fp[:, 1] - ey
        tth = wrap_angle(fp[:, 2] - eth) if heading else None
        truth = {"x": _mm(tx), "y": _mm(ty), "th": _mm(tth) if tth is not None else None,
                 "source": run.truth_source}
        # truth trajectory: up to max_path_points samples
        ti = frame_indices(len(tt), max(max_path_points, 2))
        truth["trajT"] = np.round(tt[ti] * 1000).astype(np.int64).tolist()
        truth["trajX"] = _mm(tp[ti, 0])
        truth["trajY"] = _mm(tp[ti, 1])
        xs_all.append(tp[:, 0])
        ys_all.append(tp[:, 1])
        sx = np.sqrt(np.clip(fc[:, 0, 0], 0, None))
        sy = np.sqrt(np.clip(fc[:, 1, 1], 0, None))
        plots.append({"name": "x error", "unit": "m", "y": _mm(ex, PLOT_RES),
                      "band": _mm(2 * sx, PLOT_RES), "scale": 1 / PLOT_RES})
        plots.append({"name": "y error", "unit": "m", "y": _mm(ey, PLOT_RES),
                      "band": _mm(2 * sy, PLOT_RES), "scale": 1 / PLOT_RES})
        if heading:
            sth = np.sqrt(np.clip(fc[:, 2, 2], 0, None))
            plots.append({"name": "θ error", "unit": "rad", "y": _mm(eth, PLOT_RES),
                          "band": _mm(2 * sth, PLOT_RES), "scale": 1 / PLOT_RES})
        dof = ev.scores.get("pose_nees_dof", 3 if heading else 2)
        nees = np.full(F, np.nan)
        nees[np.isin(ft, ev.nees_t)] = ev.nees
        nees = np.where(nees > 1e6, 1e6, nees)  # keep the plot readable and JSON finite
        lo, hi = ev.scores.get("pose_nees_band") or chi2_band(dof, 1)
        plots.append({"name": f"pose NEES ({dof} dof)", "unit": "", "y": _mm(nees),
                      "lines": [_mm([lo])[0], _mm([hi])[0]], "log": True, "scale": 1e-3})
        err = np.hypot(ex, ey)
    payload["truth"] = truth

    # ---- true landmarks
    if true_lm is not None and len(true_lm):
        lm = true_lm
        payload["trueLandmarks"] = {"id": lm[:, 0].astype(np.int64).tolist(),
                                    "x": _mm(lm[:, 1]), "y": _mm(lm[:, 2])}
        xs_all.append(lm[:, 1])
        ys_all.append(lm[:, 2])
    else:
        payload["trueLandmarks"] = None

    # ---- map over time
    snaps = []
    snap_of_frame = np.full(F, -1, np.int64)
    counts = None
    if run.history is not None and len(run.history):
        h = run.history
        ht, off, hid, hmean, hcov = h.t, h.offsets, h.ids, h.means, h.covs
        sizes = np.diff(off)
        S = len(ht)
        # which snapshot each frame shows: the last one at or before its time
        per_frame = np.searchsorted(ht, ft + 1e-9, side="right") - 1
        used = np.unique(per_frame[per_frame >= 0])
        # keep a budget of landmark rows over the snapshots kept (last one always)
        if used.size and sizes[used].sum() > max_map_entries:
            keep_n = max(1, int(max_map_entries / max(sizes[used].mean(), 1)))
            keep = used[np.unique(np.round(np.linspace(0, used.size - 1, keep_n)).astype(int))]
            keep = np.union1d(keep, used[-1:])
            while keep.size > 1 and sizes[keep].sum() > max_map_entries:
                keep = np.union1d(keep[:-1][::2], keep[-1:])
        else:
            keep = used
        for s in keep:
            a, b = off[s], off[s + 1]
            e2 = cov_ellipse(hcov[a:b])
            snaps.append({"t": int(round(ht[s] * 1000)),
                          "x": _mm(hmean[a:b, 0]), "y": _mm(hmean[a:b, 1]),
                          "a": _mm(e2[:, 0]), "b": _mm(e2[:, 1]), "ang": _mm(e2[:, 2])})
            xs_all.append(hmean[a:b, 0])
            ys_all.append(hmean[a:b, 1])
        # frames map to the latest kept snapshot not after their own
        keep_arr = np.asarray(keep, np.int64)
        j = np.searchsorted(keep_arr, per_frame, side="right") - 1
        snap_of_frame = np.where((per_frame >= 0) & (j >= 0), j, -1)
        counts = np.where(per_frame >= 0, sizes[np.clip(per_frame, 0, S - 1)], 0)
        map_mode = "history"
    elif run.map_ids is not None:
        e2 = cov_ellipse(run.map_covs)
        snaps.append({"t": int(round(ft[-1] * 1000)),
                      "x": _mm(run.map_means[:, 0]), "y": _mm(run.map_means[:, 1]),
                      "a": _mm(e2[:, 0]), "b": _mm(e2[:, 1]), "ang": _mm(e2[:, 2])})
        snap_of_frame[:] = 0
        xs_all.append(run.map_means[:, 0])
        ys_all.append(run.map_means[:, 1])
        map_mode = "final"
    else:
        map_mode = "none"
    payload["map"] = {"mode": map_mode, "snaps": snaps, "ofFrame": snap_of_frame.tolist()}
    if counts is not None:
        plots.append({"name": "landmarks in map", "unit": "count", "y": counts.tolist(),
                      "scale": 1})
    if err is not None:
        plots.insert(0, {"name": "position error", "unit": "m", "y": _mm(err, PLOT_RES),
                         "scale": 1 / PLOT_RES})
    payload["plots"] = plots

    # ---- rays: the last scan in each frame's interval (t_{i-1}, t_i]
    rays_off = [0]
    rr: list = []
    rb: list = []
    if run.obs is not None and len(run.obs):
        ot = run.obs[:, 0]
        prev = np.concatenate([[-math.inf], ft[:-1]])
        lo_i = np.searchsorted(ot, prev, side="right")
        hi_i = np.searchsorted(ot, ft, side="right")
        for a, b in zip(lo_i, hi_i):
            if b > a:
                last_t = ot[b - 1]
                a = max(a, int(np.searchsorted(ot, last_t, side="left")))
                sel = run.obs[a:b]
                if len(sel) > max_rays:
                    sel = sel[np.round(np.linspace(0, len(sel) - 1, max_rays)).astype(int)]
                rr.extend(_mm(sel[:, 1]))
                rb.extend(_mm(wrap_angle(sel[:, 2])))
            rays_off.append(len(rr))
        payload["rays"] = {"off": rays_off, "r": rr, "b": rb, "nObs": int(len(run.obs)),
                           "sensor": _sensor_offset(run)}
    else:
        payload["rays"] = None

    # ---- planned paths
    paths = {}
    for name, p in run.paths.items():
        if len(p) > max_path_points:
            p = p[frame_indices(len(p), max_path_points)]
        paths[name] = {"x": _mm(p[:, 0]), "y": _mm(p[:, 1])}
        if len(p):
            xs_all.append(p[:, 0])
            ys_all.append(p[:, 1])
    payload["paths"] = paths
    tracks = {}
    for name, (tt, pp) in run.tracks.items():
        ti = frame_indices(len(tt), max(max_path_points, 2))
        tracks[name] = {"t": np.round(tt[ti] * 1000).astype(np.int64).tolist(),
                        "x": _mm(pp[ti, 0]), "y": _mm(pp[ti, 1])}
        xs_all.append(pp[:, 0])
        ys_all.append(pp[:, 1])
    payload["tracks"] = tracks

    # ---- grids
    grids = {}
    if run.occupancy is not None:
        m = run.occupancy
        H, W = m.shape
        # 254 occupied, 1 unknown, 255 (not drawn) free: the page's white is free space
        q = np.where(m.occupied, 254, np.where(m.free, 255, 1)).astype(np.uint8)
        xs = m.origin[0] + (np.arange(W) + 0.5) * m.resolution
        ys = m.origin[1] + (np.arange(H) + 0.5) * m.resolution
        grids["occupancy"] = _grid_payload(xs, ys, q, "occupancy grid", "occupancy", (0, 1),
                                           max_grid_cells)
    if run.field_grid is not None:
        g = run.field_grid
        q, vr = _quantise_grid(g["U"], log=True)
        grids["field"] = _grid_payload(g["xs"], g["ys"], q, "potential field U", "heat", vr,
                                       max_grid_cells)
    if run.plan_grid is not None:
        g = run.plan_grid
        q, vr = _quantise_grid(g["value"], clip_pct=100.0)
        grids["value"] = _grid_payload(g["xs"], g["ys"], q, "DP cost-to-go", "heat", vr,
                                       max_grid_cells)
        dq = np.where(np.asarray(g["dead"]).astype(bool), 254, 255).astype(np.uint8)
        grids["dead"] = _grid_payload(g["xs"], g["ys"], dq, "dead zones", "mask", (0, 1),
                                      max_grid_cells)
    payload["grids"] = grids

    # ---- view bounds
    allx = np.concatenate([np.asarray(a, float).ravel() for a in xs_all])
    ally = np.concatenate([np.asarray(a, float).ravel() for a in ys_all])
    allx, ally = allx[np.isfinite(allx)], ally[np.isfinite(ally)]
    for g in grids.values():
        allx = np.append(allx, [g["x0"], g["x0"] + g["w"] * g["dx"]])
        ally = np.append(ally, [g["y0"], g["y0"] + g["h"] * g["dy"]])
    xmin, xmax = float(allx.min()), float(allx.max())
    ymin, ymax = float(ally.min()), float(ally.max())
    pad = max(0.05 * max(xmax - xmin, ymax - ymin), 1.0)
    payload["bounds"] = [round(xmin - pad, 3), round(ymin - pad, 3), round(xmax + pad, 3),
                         round(ymax + pad, 3)]
    payload["info"] = {k: _scalars(v) for k, v in run.info.items() if v}
    notes = list(run.notes)
    if truth is not None and truth["x"][0] is not None:
        d0 = math.hypot(fp[0, 0] - tx[0], fp[0, 1] - ty[0])
        if d0 > 1.0:
            notes.append(f"the estimate starts {d0:.1f} m from the truth: the two may be in "
                         "different frames")
    if map_mode == "final":
        notes.append("map: the final map.csv at every frame (no map_history.npz)")
    payload["notes"] = notes
    payload["robotSource"] = run.robot_source
    return payload


# ------------------------------------------------------------------ HTML

def _asset(name: str) -> str:
    # next to this module (package-data "viz/assets/*")
    return (Path(__file__).resolve().parent / "assets" / name).read_text(encoding="utf-8")


def render_html(payload: dict) -> str:
    """Embed ``payload`` with the page's CSS and JS into one HTML document."""
    data = json.dumps(payload, separators=(",", ":"), allow_nan=False, sort_keys=True)
    # a JSON string may hold "</script>": escape so the script element cannot close early
    data = data.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
    page = _asset("viewer.html")
    page = page.replace("__TITLE__", html.escape(str(payload.get("title", "slamnav"))))
    page = page.replace("/*__CSS__*/", _asset("viewer.css"))
    page = page.replace("/*__JS__*/", _asset("viewer.js"))
    page = page.replace("__PAYLOAD__", data)
    return page


def write_viewer(result_dir: str | Path, out: str | Path | None = None, *,
                 max_frames: int = 2000, max_rays: int = 64,
                 max_map_entries: int = 60_000, rays: bool = True) -> Path:
    """Write the interactive viewer page for a result directory.

    Parameters
    ----------
    result_dir : str or Path
        A result directory (C9) with at least ``poses.csv``.
    out : str or Path, optional
        The HTML file; default ``RESULT_DIR/view.html``.
    max_frames, max_rays, max_map_entries : int
        Decimation caps (see :func:`build_payload`).
    rays : bool
        Include observation rays from ``log.txt``.

    Returns
    -------
    Path
        The file written (atomically).
    """
    run = load_run(result_dir, rays=rays)
    payload = build_payload(run, max_frames=max_frames, max_rays=max_rays,
                            max_map_entries=max_map_entries)
    out = Path(result_dir) / "view.html" if out is None else Path(out)
    try:
        write_text(out, render_html(payload))
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", path=str(out)) from None
    return out


__all__ = ["RunData", "build_payload", "load_run", "render_html", "write_viewer"]
