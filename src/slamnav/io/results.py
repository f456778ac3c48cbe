"""The result folder (docs/results.md): the one writer and the one reader of each file.

Every command, the viewer, ``eval``, the report and the sweep read and write result
files through this module; each file has one header constant, one writer, one reader.
Writers write what they are given (they compute nothing); readers check the header,
the field count, finiteness and stamp order, naming the file and line of a bad value.

==========================  =====================================================
file                        content
==========================  =====================================================
``poses.csv``               :data:`POSES_HEADER`; the start pose then one row per
                            ODOM time, stamps strictly increasing
``map.csv``                 :data:`MAP_HEADER` (:mod:`slamnav.io.mapfile`)
``trajectory.tum``          ``t x y 0 qx qy qz qw`` (TUM), stamps strictly increasing
``truth.tum``               the ground truth in the same TUM format (world frame)
``summary.json``            ``format_version`` (:data:`FORMAT_VERSION`), counts, the
                            resolved settings, the seed where one applies
``timing.json``             wall-clock timings (kept apart: the other files are
                            byte-identical for the same input)
``metrics.json``            the scores of :mod:`slamnav.metrics.scores` (§4.3)
``map_history.npz``         ``t (S,)``, ``offsets (S+1,)``, ``ids (N,)``,
                            ``means (N, 2)``, ``covs (N, 2, 2)``; snapshot s is rows
                            ``offsets[s]:offsets[s+1]``
``dead_reckoning.csv`` …    a track: :data:`TRACK_HEADER` ``t,x,y,theta``
``path*.csv``, ``route*``   a path: :data:`PATH_HEADER` ``x,y``
``field.npz``, ``plan.npz`` grids ``xs (W,)``, ``ys (H,)`` and ``(H, W)`` layers
``map.yaml``, ``map.pgm``   an occupancy grid, ROS map_server's pair (DESIGN.md
                            §4.4; :func:`write_occupancy`, :func:`read_map_yaml` of
                            :mod:`slamnav.io.occmap`)
``grid.npz``                its ``logodds (H, W)``, ``origin``, ``resolution``,
                            ``frame``, thresholds
==========================  =====================================================
"""

from __future__ import annotations

import csv
import io as _io
import math
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .atomic import write_json, write_text
from .atomic import write_npz as _write_npz
from .files import MAX_MAGNITUDE, check_npz, read_text_file
from .mapfile import MAP_HEADER, read_map_csv, write_map_csv
from .occmap import read_map_yaml, write_occupancy

__all__ = ["FORMAT_VERSION", "POSES_HEADER", "TRACK_HEADER", "PATH_HEADER", "MAP_HEADER",
           "write_poses_csv", "read_poses_csv", "write_track_csv", "read_track_csv",
           "write_path_csv", "read_path_csv", "TRUTH_NO_HEADING", "has_no_heading_mark", "read_truth_csv", "csv_rows", "finite_floats", "write_tum", "read_tum", "write_summary",
           "read_summary", "write_metrics", "read_metrics", "write_timing", "read_json",
           "write_npz", "write_map_history", "read_map_history", "MapHistory",
           "write_grid_npz", "read_grid_npz", "write_map_csv", "read_map_csv",
           "write_slam_result", "ResultFiles", "read_result", "jsonable", "add_files",
           "write_occupancy", "read_map_yaml"]

FORMAT_VERSION = 1
POSES_HEADER = ["t", "x", "y", "theta", "var_x", "cov_xy", "cov_xtheta", "var_y",
                "cov_ytheta", "var_theta"]
TRACK_HEADER = POSES_HEADER[:4]
PATH_HEADER = ["x", "y"]
_TRIU = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
_FMT = "%.12g"  # every float of the CSV/TUM files: same input, same bytes
#: Comment marking truth whose headings are placeholders (GPS), in truth.txt / truth.tum.
TRUTH_NO_HEADING = "truth-heading none"


# ------------------------------------------------------------------ CSV cells

def csv_rows(path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """(header, [(line number, fields)]) of a small CSV file; blank lines skipped.

    Raises
    ------
    InputError
        Missing or unreadable file, or no header line.
    """
    path = Path(path)
    rows = list(csv.reader(_io.StringIO(read_text_file(path))))
    if not rows:
        raise InputError("empty file (no header)", path=str(path), line=1)
    header = [h.strip() for h in rows[0]]
    body = [(k, r) for k, r in enumerate(rows[1:], start=2) if r and any(f.strip() for f in r)]
    return header, body


def finite_floats(fields, path, lineno: int, n: int) -> list[float]:
    """``n`` finite floats from one CSV row, or an InputError naming file and line."""
    if len(fields) != n:
        raise InputError(f"expected {n} fields, got {len(fields)}", path=str(path), line=lineno)
    try:
        vals = [float(f) for f in fields]
    except ValueError:
        raise InputError("non-numeric field", path=str(path), line=lineno) from None
    if not all(math.isfinite(v) for v in vals):
        raise InputError("non-finite value", path=str(path), line=lineno)
    if any(abs(v) > MAX_MAGNITUDE for v in vals):
        raise InputError(f"value out of range (|value| > {MAX_MAGNITUDE:g})", path=str(path),
                         line=lineno)
    return vals


def _table(path, headers, increasing_col: int | None = None) -> np.ndarray:
    """The numeric body of a CSV file whose header must be one of ``headers``,
    shape (m, len(header)).

    A fast numpy parse first; on any doubt the slow path finds the bad line.
    """
    path = Path(path)
    data = _table_fast(path, headers)
    if data is not None and (increasing_col is None or not np.any(np.diff(data[:, increasing_col]) < 0)):
        return data
    head, body = csv_rows(path)
    if head not in headers:
        raise InputError(f"header must be '{','.join(headers[0])}'", path=str(path), line=1)
    out = np.empty((len(body), len(head)))
    last = -math.inf
    for k, (lineno, row) in enumerate(body):
        out[k] = finite_floats(row, path, lineno, len(head))
        if increasing_col is not None:
            if out[k, increasing_col] < last:
                raise InputError("time goes backwards", path=str(path), line=lineno)
            last = out[k, increasing_col]
    return out


def _table_fast(path: Path, headers):
    try:
        with open(path, encoding="utf-8") as fh:
            header = [h.strip() for h in fh.readline().strip().split(",")]
            if header not in headers:
                return None
            data = np.loadtxt(fh, delimiter=",", ndmin=2)
    except (OSError, ValueError, UnicodeDecodeError):
        return None  # the slow path names the file and line
    if data.size == 0:
        return np.zeros((0, len(header)))
    if (data.shape[1] != len(header) or not np.all(np.isfinite(data))
            or np.any(np.abs(data) > MAX_MAGNITUDE)):
        return None
    return data


def _csv_text(header, data) -> str:
    buf = _io.StringIO()
    buf.write(",".join(header) + "\n")
    if len(data):
        np.savetxt(buf, data, fmt=_FMT, delimiter=",")
    return buf.getvalue()


# ------------------------------------------------------------------ poses.csv

def write_poses_csv(path, t, poses, covs) -> None:
    """Write ``poses.csv`` atomically.

    Parameters
    ----------
    t : ndarray, shape (T,)
        s.
    poses : ndarray, shape (T, 3)
        m, m, rad.
    covs : ndarray, shape (T, 3, 3)
    """
    t = np.asarray(t, float).reshape(-1)
    poses = np.asarray(poses, float).reshape(-1, 3)
    covs = np.asarray(covs, float).reshape(-1, 3, 3)
    tri = np.stack([covs[:, i, j] for i, j in _TRIU], axis=1)
    write_text(path, _csv_text(POSES_HEADER, np.column_stack([t, poses, tri])))


def read_poses_csv(path):
    """Read a ``poses.csv``: header :data:`POSES_HEADER`, or :data:`TRACK_HEADER` for a
    trajectory without covariance (from another tool; then ``covs`` are zero).

    Returns
    -------
    t : ndarray, shape (T,)
        s, non-decreasing.
    poses : ndarray, shape (T, 3)
    covs : ndarray, shape (T, 3, 3)
        Zero when the file has no covariance columns.

    Raises
    ------
    InputError
        Missing file, wrong header, wrong field count, non-numeric or non-finite
        value, time going backwards — with file and line.
    """
    a = _table(path, (POSES_HEADER, TRACK_HEADER), increasing_col=0)
    covs = np.zeros((a.shape[0], 3, 3))
    for k, (i, j) in enumerate(_TRIU if a.shape[1] == len(POSES_HEADER) else ()):
        covs[:, i, j] = a[:, 4 + k]
        covs[:, j, i] = a[:, 4 + k]
    return a[:, 0].copy(), a[:, 1:4].copy(), covs


# ------------------------------------------------------------------ tracks and paths

def write_track_csv(path, t, poses) -> None:
    """Write a timed track without covariance (``t,x,y,theta``), e.g. ``dead_reckoning.csv``.

    Parameters
    ----------
    t : ndarray, shape (T,)
    poses : ndarray, shape (T, 3)
    """
    data = np.column_stack([np.asarray(t, float).reshape(-1), np.asarray(poses, float).reshape(-1, 3)])
    write_text(path, _csv_text(TRACK_HEADER, data))


def read_track_csv(path):
    """Read a track written by :func:`write_track_csv`.

    Returns
    -------
    t : ndarray, shape (T,)
    poses : ndarray, shape (T, 3)
    """
    a = _table(path, (TRACK_HEADER,), increasing_col=0)
    return a[:, 0].copy(), a[:, 1:4].copy()


def write_path_csv(path, xy) -> None:
    """A path as CSV with header ``x,y`` (metres), atomically."""
    buf = _io.StringIO()
    buf.write("x,y\n")
    for x, y in np.asarray(xy, float).reshape(-1, 2):
        buf.write(f"{x:.9g},{y:.9g}\n")
    write_text(path, buf.getvalue())


def read_path_csv(path) -> np.ndarray:
    """Read a path file with header ``x,y``.

    Returns
    -------
    ndarray, shape (m, 2)
        Metres.
    """
    return _table(path, (PATH_HEADER,))


def read_truth_csv(path):
    """Read a ground-truth CSV whose header names ``t``, ``x``, ``y`` (and optionally
    ``theta`` or ``th``) among other columns (e.g. a dataset's GPS file).

    Returns
    -------
    t : ndarray, shape (m,)
        Sorted.
    xy : ndarray, shape (m, 2)
    th : ndarray, shape (m,) or None
    """
    path = Path(path)
    header, body = csv_rows(path)
    low = [h.lower() for h in header]
    for need in ("t", "x", "y"):
        if need not in low:
            raise InputError(f"header has no '{need}' column", path=str(path), line=1)
    it, ix, iy = low.index("t"), low.index("x"), low.index("y")
    ith = low.index("theta") if "theta" in low else (low.index("th") if "th" in low else None)
    cols = [it, ix, iy] + ([ith] if ith is not None else [])
    out = np.empty((len(body), len(cols)))
    for k, (lineno, row) in enumerate(body):
        if len(row) != len(header):
            raise InputError(f"expected {len(header)} fields, got {len(row)}",
                             path=str(path), line=lineno)
        out[k] = finite_floats([row[c] for c in cols], path, lineno, len(cols))
    out = out[np.argsort(out[:, 0], kind="stable")]
    return out[:, 0], out[:, 1:3], (out[:, 3] if ith is not None else None)


# ------------------------------------------------------------------ TUM

def has_no_heading_mark(path) -> bool:
    """A ``# truth-heading none`` comment in the first 200 lines of ``path``."""
    try:
        with open(path, "rb") as fh:
            for _, line in zip(range(200), fh):
                if line.startswith(b"#") and TRUTH_NO_HEADING.encode() in line:
                    return True
    except OSError:
        return False
    return False


def write_tum(path, t, poses, comments=()) -> None:
    """Write a TUM trajectory ``t x y z qx qy qz qw`` (z = 0, rotation about z).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Strictly increasing, s (evo's ``--full_check``).
    poses : ndarray, shape (T, 3)
    comments : sequence of str
        ``#`` lines written first (evo skips them).

    Raises
    ------
    ValueError
        Stamps that do not strictly increase (a bug of the caller).
    """
    t = np.asarray(t, float).reshape(-1)
    poses = np.asarray(poses, float).reshape(-1, 3)
    if np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise ValueError(f"TUM stamps must strictly increase: row {k + 1} t={t[k + 1]!r} "
                         f"after {t[k]!r}")
    half = poses[:, 2] / 2
    z = np.zeros_like(t)
    data = np.column_stack([t, poses[:, 0], poses[:, 1], z, z, z, np.sin(half), np.cos(half)])
    buf = _io.StringIO()
    for c in comments:
        buf.write(f"# {c}\n")
    if len(data):
        np.savetxt(buf, data, fmt=_FMT, delimiter=" ")
    write_text(path, buf.getvalue())


def read_tum(path):
    """Read a TUM trajectory (``t x y z qx qy qz qw``; ``#`` comments) as planar poses.

    The heading is the yaw of the quaternion (rotation about z).

    Returns
    -------
    t : ndarray, shape (T,)
        Strictly increasing, s.
    poses : ndarray, shape (T, 3)
        x, y (m), yaw (rad).

    Raises
    ------
    InputError
        Missing file, a line without 8 finite numbers, a zero quaternion, or stamps that
        do not strictly increase — with file and line.
    """
    path = Path(path)
    rows = []
    last = -math.inf
    for lineno, line in enumerate(read_text_file(path).splitlines(), start=1):
        s = line.split("#", 1)[0].strip()
        if not s:
            continue
        v = finite_floats(s.replace(",", " ").split(), path, lineno, 8)
        if v[0] <= last:
            raise InputError(f"stamps must strictly increase ({v[0]!r} after {last!r})",
                             path=str(path), line=lineno)
        qx, qy, qz, qw = v[4:]
        if qx * qx + qy * qy + qz * qz + qw * qw < 1e-24:
            raise InputError("zero quaternion", path=str(path), line=lineno)
        last = v[0]
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        rows.append((v[0], v[1], v[2], yaw))
    a = np.asarray(rows, float).reshape(-1, 4)
    return a[:, 0].copy(), a[:, 1:4].copy()


# ------------------------------------------------------------------ JSON

def jsonable(v):
    """``v`` with numpy scalars and arrays as Python numbers and lists; non-finite → None."""
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, (np.bool_,)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, np.ndarray):
        return jsonable(v.tolist())
    return v


def read_json(path) -> dict:
    """A JSON object from ``path`` (InputError naming file and line when it is not one)."""
    from .files import read_json_file  # refuses NaN / 1e999 too
    obj = read_json_file(Path(path))
    if not isinstance(obj, dict):
        raise InputError("expected a JSON object", path=str(path), line=1)
    return obj


def write_summary(path, summary: dict) -> None:
    """Write ``summary.json`` with ``format_version`` = :data:`FORMAT_VERSION`."""
    write_json(path, jsonable({**summary, "format_version": FORMAT_VERSION}))


def read_summary(path) -> dict:
    """Read ``summary.json``; a folder written before format versions reads as version 0.

    Raises
    ------
    InputError
        Not JSON, or a ``format_version`` newer than this slamnav reads.
    """
    s = read_json(path)
    v = s.get("format_version", 0)
    if not isinstance(v, int) or v > FORMAT_VERSION:
        raise InputError(f"format_version {v!r}: this slamnav reads up to {FORMAT_VERSION}",
                         path=str(path), key="format_version")
    return s


def add_files(out_dir, names) -> None:
    """Add ``names`` to the ``files`` list of ``out_dir/summary.json``."""
    sp = Path(out_dir) / "summary.json"
    s = read_summary(sp)
    s["files"] = sorted(set(s.get("files", [])) | set(names))
    write_summary(sp, s)


def write_metrics(path, metrics: dict) -> None:
    """Write ``metrics.json`` (the scores of :func:`slamnav.metrics.evaluate`)."""
    write_json(path, jsonable(metrics))


def read_metrics(path) -> dict:
    """Read ``metrics.json``."""
    return read_json(path)


def write_timing(path, timing: dict) -> None:
    """Write ``timing.json`` (wall-clock numbers, never byte-reproducible)."""
    write_json(path, jsonable(timing))


# ------------------------------------------------------------------ npz

def write_npz(path, **arrays) -> None:
    """``numpy.savez`` atomically with fixed zip timestamps (same arrays, same bytes);
    uncompressed."""
    _write_npz(path, arrays, compress=False)


def _load_npz(path, keys) -> dict:
    path = Path(path)
    if not path.is_file():
        raise InputError("file not found", path=str(path))
    check_npz(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in keys if k not in z.files]
            if missing:
                raise InputError(f"missing array {missing[0]!r}", path=str(path), key=missing[0])
            return {k: np.asarray(z[k]) for k in keys}
    except InputError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(f"not a readable .npz file: {exc}", path=str(path)) from None


def write_grid_npz(path, xs, ys, compress: bool = True, **layers) -> None:
    """A grid file (``field.npz``: ``U``; ``plan.npz``: ``value``, ``dead``).

    Parameters
    ----------
    xs : ndarray, shape (W,)
    ys : ndarray, shape (H,)
    compress : bool
        Deflate the arrays.
    **layers : ndarray, shape (H, W)
    """
    _write_npz(path, {"xs": np.asarray(xs), "ys": np.asarray(ys), **layers}, compress=compress)


def read_grid_npz(path, layers) -> dict:
    """Read a grid file: ``xs``, ``ys`` and the named ``(H, W)`` layers.

    Raises
    ------
    InputError
        Missing array, a layer of the wrong shape, fewer than 2 finite axis values.
    """
    d = _load_npz(path, ("xs", "ys") + tuple(layers))
    d["xs"] = d["xs"].astype(float).ravel()
    d["ys"] = d["ys"].astype(float).ravel()
    xs, ys = d["xs"], d["ys"]
    for k in layers:
        if d[k].shape != (ys.size, xs.size):
            raise InputError(f"{k} has shape {d[k].shape}, expected (len(ys), len(xs)) = "
                             f"{(ys.size, xs.size)}", path=str(path), key=k)
    if xs.size < 2 or ys.size < 2 or not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))):
        raise InputError("xs and ys need at least 2 finite values", path=str(path))
    return d


@dataclass(frozen=True)
class MapHistory:
    """Map snapshots of ``map_history.npz``; ``history[s]`` is ``(t, ids, means, covs)``.

    Attributes
    ----------
    t : ndarray, shape (S,)
    offsets : ndarray, shape (S+1,)
    ids : ndarray, shape (N,)
    means : ndarray, shape (N, 2)
    covs : ndarray, shape (N, 2, 2)
    """
    t: np.ndarray
    offsets: np.ndarray
    ids: np.ndarray
    means: np.ndarray
    covs: np.ndarray

    def __len__(self) -> int:
        return int(self.t.size)

    def __getitem__(self, s: int):
        s = range(len(self))[s]
        a, b = self.offsets[s], self.offsets[s + 1]
        return float(self.t[s]), self.ids[a:b], self.means[a:b], self.covs[a:b]


def write_map_history(path, snapshots) -> None:
    """Write map snapshots ``[(t, ids (n,), means (n, 2), covs (n, 2, 2)), ...]``."""
    t = np.array([sn[0] for sn in snapshots], float)
    sizes = [len(sn[1]) for sn in snapshots]
    off = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    ids = np.concatenate([np.asarray(sn[1], np.int64) for sn in snapshots] or [np.zeros(0, np.int64)])
    means = np.concatenate([np.asarray(sn[2], float).reshape(-1, 2) for sn in snapshots]
                           or [np.zeros((0, 2))])
    covs = np.concatenate([np.asarray(sn[3], float).reshape(-1, 2, 2) for sn in snapshots]
                          or [np.zeros((0, 2, 2))])
    write_npz(path, t=t, offsets=off, ids=ids, means=means, covs=covs)


def read_map_history(path) -> MapHistory:
    """Read ``map_history.npz``.

    Raises
    ------
    InputError
        Missing array, offsets not (S+1,) non-decreasing from 0 to N, wrong shapes.
    """
    d = _load_npz(path, ("t", "offsets", "ids", "means", "covs"))
    t = d["t"].astype(float).ravel()
    off = d["offsets"].astype(np.int64).ravel()
    n = d["ids"].size
    if off.size != t.size + 1 or (off.size and (off[0] != 0 or off[-1] != n
                                                or np.any(np.diff(off) < 0))):
        raise InputError("offsets must be (S+1,) non-decreasing from 0 to len(ids)",
                         path=str(path), key="offsets")
    if d["means"].shape != (n, 2) or d["covs"].shape != (n, 2, 2):
        raise InputError("means must be (N,2) and covs (N,2,2)", path=str(path), key="means")
    return MapHistory(t, off, d["ids"].astype(np.int64).ravel(), d["means"].astype(float),
                      d["covs"].astype(float))


# ------------------------------------------------------------------ the SLAM folder

def write_slam_result(out_dir, run, settings=None, extra: dict | None = None,
                      truth=None) -> Path:
    """Write the files of docs/results.md for a :class:`slamnav.slam.SlamRun`.

    Parameters
    ----------
    out_dir : path
        Created if missing.
    run : SlamRun
        Any back-end's run: ``times``, ``poses``, ``pose_covs``, ``map_ids``,
        ``map_means``, ``map_covs``, ``summary``, ``settings``, ``snapshots``.
    settings : SlamSettings, optional
        Recorded in ``summary.json`` (default: ``run.settings``).
    extra : dict, optional
        JSON-ready entries merged into ``summary.json`` (e.g. ``seed``, ``log``).
    truth : (t (R,), poses (R, 3), heading bool), optional
        Ground truth, written as ``truth.tum`` (world frame; marked
        ``# truth-heading none`` when ``heading`` is false).

    Returns
    -------
    Path
        ``out_dir``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_poses_csv(out / "poses.csv", run.times, run.poses, run.pose_covs)
    write_map_csv(out / "map.csv", run.map_ids, run.map_means, run.map_covs)
    write_tum(out / "trajectory.tum", run.times, run.poses)
    summary = {k: v for k, v in run.summary.items() if k != "wall_s"}
    s = settings if settings is not None else run.settings
    summary["settings"] = s.model_dump(mode="json")
    summary["files"] = ["poses.csv", "map.csv", "summary.json", "timing.json",
                        "trajectory.tum"]
    if run.snapshots:
        write_map_history(out / "map_history.npz", run.snapshots)
        summary["files"].append("map_history.npz")
    if truth is not None and len(truth[0]):
        write_tum(out / "truth.tum", truth[0], truth[1],
                  comments=() if truth[2] else (f"{TRUTH_NO_HEADING}: yaw is 0",))
        summary["files"].append("truth.tum")
    if extra:
        summary.update(extra)
    write_summary(out / "summary.json", summary)
    write_timing(out / "timing.json", {"wall_s": float(run.summary.get("wall_s", 0.0))})
    return out


@dataclass
class ResultFiles:
    """What :func:`read_result` found in a result folder (None: the file is absent).

    Attributes
    ----------
    path : Path
    t : ndarray, shape (T,)
    poses : ndarray, shape (T, 3)
    covs : ndarray, shape (T, 3, 3) or None
        None for a trajectory read from TUM.
    map_ids, map_means, map_covs : ndarray, shapes (n,), (n, 2), (n, 2, 2), or None
    summary : dict or None
    """
    path: Path
    t: np.ndarray
    poses: np.ndarray
    covs: np.ndarray | None = None
    map_ids: np.ndarray | None = None
    map_means: np.ndarray | None = None
    map_covs: np.ndarray | None = None
    summary: dict | None = None


def read_result(path) -> ResultFiles:
    """Read a result folder (``poses.csv`` or else ``trajectory.tum``; ``map.csv`` and
    ``summary.json`` when present) or a single ``.tum`` / ``poses.csv`` file.

    Raises
    ------
    InputError
        Neither a folder with poses nor a readable trajectory file.
    """
    p = Path(path)
    if p.is_file():
        if p.suffix == ".csv":
            t, poses, covs = read_poses_csv(p)
            return ResultFiles(p, t, poses, covs)
        t, poses = read_tum(p)
        return ResultFiles(p, t, poses)
    if not p.is_dir():
        raise InputError("result directory not found (nor a trajectory file)", path=str(p))
    if (p / "poses.csv").is_file():
        t, poses, covs = read_poses_csv(p / "poses.csv")
        r = ResultFiles(p, t, poses, covs)
    elif (p / "trajectory.tum").is_file():
        t, poses = read_tum(p / "trajectory.tum")
        r = ResultFiles(p, t, poses)
    else:
        raise InputError("no poses.csv or trajectory.tum", path=str(p))
    if (p / "map.csv").is_file():
        r.map_ids, r.map_means, r.map_covs = read_map_csv(p / "map.csv")
    if (p / "summary.json").is_file():
        r.summary = read_summary(p / "summary.json")
    return r
