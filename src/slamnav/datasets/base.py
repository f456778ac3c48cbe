"""What every real-dataset loader returns, and the file helpers they share.

A loader turns a dataset folder into the project's records (``Param``, ``Odom`` with
its covariance, ``Obs``), keeps ground truth apart (``truth``), and counts everything
it dropped, so that a user sees exactly what reached the filter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, LogFormatError
from ..types import Landmark, Obs, Odom, Param, Record, Truth


@dataclass(frozen=True)
class GroundTruth:
    """Ground truth of a dataset (never for an estimator).

    Attributes
    ----------
    t : ndarray, shape (T,)
        Times, s, increasing.
    xy : ndarray, shape (T, 2)
        Reference positions, m (GPS or Vicon), in the estimate's frame.
    th : ndarray, shape (T,) or None
        Reference headings, rad (None when the reference has none, e.g. GPS).
    landmark_ids : ndarray, shape (n,), int
    landmarks : ndarray, shape (n, 2)
        Surveyed landmark/beacon positions, m (may be empty).
    kind : str
        "gps", "vicon" or "synthetic".
    """
    t: np.ndarray
    xy: np.ndarray
    th: np.ndarray | None
    landmark_ids: np.ndarray
    landmarks: np.ndarray
    kind: str

    def records(self) -> list[Record]:
        """Truth as event-log records: LANDMARKs then TRUTH (heading 0 when unknown)."""
        out: list[Record] = [Landmark(int(i), float(p[0]), float(p[1]))
                             for i, p in zip(self.landmark_ids, self.landmarks)]
        th = self.th if self.th is not None else np.zeros(len(self.t))
        out += [Truth(float(t), float(p[0]), float(p[1]), float(a))
                for t, p, a in zip(self.t, self.xy, th)]
        return out

    def poses(self) -> np.ndarray:
        """``(T, 3)`` reference poses (heading 0 when the reference has none)."""
        th = self.th if self.th is not None else np.zeros(len(self.t))
        return np.column_stack([np.asarray(self.xy, float).reshape(-1, 2), th])

    def reference(self):
        """As a :class:`slamnav.metrics.Reference` (the input of the one evaluation)."""
        from ..metrics.evaluate import Reference
        return Reference(np.asarray(self.t, float), self.poses(), self.th is not None,
                         np.asarray(self.landmark_ids, int),
                         np.asarray(self.landmarks, float).reshape(-1, 2), self.kind)


@dataclass(frozen=True)
class Dataset:
    """A real dataset as records for the filter, plus ground truth and a report.

    Attributes
    ----------
    name : str
        "victoria-park", "car-park", "mrclam" or "freiburg".
    path : str
        The folder (or file) it was read from.
    records : list of Record
        ``Param``, ``Odom`` (each with a covariance) and ``Obs`` in non-decreasing time;
        OBS carry ids only when the dataset knows the association.
    truth : GroundTruth
    start_t : float
        Time of the start pose, s.
    start_pose : ndarray, shape (3,)
        Start pose in the ground-truth frame (x, y m; theta rad).
    slam_defaults : dict
        Per-dataset filter defaults (``SlamSettings`` keys), documented in each loader;
        command-line options override them.
    slam_defaults_known : dict
        Defaults that replace those with known ids (``association = "known"``).
    counts : dict
        What was read and what was dropped, by reason (ints).
    notes : tuple of str
        Human-readable notes (e.g. a corrected erratum).
    duration_s : float
        Time span of the records, s.
    distance_m : float
        Distance driven according to odometry, m.
    signatures : ndarray, shape (n_obs,), optional
        Per-OBS signature in record order (Victoria Park: trunk diameter, m).
    obs_ids : ndarray, shape (n_obs,) int, optional
        The landmark each OBS really saw, in record order (−1: unknown), when the
        dataset knows it but the OBS do not carry it (unknown association): never
        given to the filter, only to score its decisions
        (:func:`slamnav.metrics.association_scores`).
    scans : dict, optional
        Raw laser scans for an occupancy grid (``scans.npz``): ``t`` (S,) s on the
        records' clock, ``angles`` (S, B) rad in the laser frame, ``ranges`` (S, B) m
        (inf = no return), ``offset`` (3,) the laser in the frame the filter
        estimates, ``max_range_m``.
    """
    name: str
    path: str
    records: list
    truth: GroundTruth
    start_t: float
    start_pose: np.ndarray
    slam_defaults: dict = field(default_factory=dict)
    slam_defaults_known: dict = field(default_factory=dict)
    counts: dict = field(default_factory=dict)
    notes: tuple = ()
    duration_s: float = 0.0
    distance_m: float = 0.0
    signatures: np.ndarray | None = None
    scans: dict | None = None
    obs_ids: np.ndarray | None = None

    @property
    def n_odom(self) -> int:
        return sum(isinstance(r, Odom) for r in self.records)

    @property
    def n_obs(self) -> int:
        return sum(isinstance(r, Obs) for r in self.records)

    def log_records(self, with_truth: bool = True) -> list[Record]:
        """Records for an event log: PARAMs, the LANDMARK survey, then the timed records
        (ODOM, OBS and, with ``with_truth``, TRUTH) merged in time order."""
        params = [r for r in self.records if isinstance(r, Param)]
        timed = [r for r in self.records if not isinstance(r, Param)]
        out: list[Record] = list(params)
        if with_truth:
            tr = self.truth.records()
            out += [r for r in tr if isinstance(r, Landmark)]
            truths = [r for r in tr if isinstance(r, Truth)]
            # stable merge: at equal times the estimator's records come first
            keyed = [(r.t, 0, k, r) for k, r in enumerate(timed)]
            keyed += [(r.t, 1, k, r) for k, r in enumerate(truths)]
            keyed.sort(key=lambda e: (e[0], e[1], e[2]))
            out += [e[3] for e in keyed]
        else:
            out += timed
        return out

    def report(self) -> dict[str, Any]:
        """A JSON-ready summary: counts, notes, start pose, span."""
        return {"dataset": self.name, "path": self.path, "counts": dict(self.counts),
                "notes": list(self.notes), "start_t": self.start_t,
                "start_pose": [float(v) for v in self.start_pose],
                "duration_s": self.duration_s, "distance_m": self.distance_m,
                "n_odom": self.n_odom, "n_obs": self.n_obs,
                "truth_kind": self.truth.kind, "n_truth": int(len(self.truth.t)),
                "n_true_landmarks": int(len(self.truth.landmarks)),
                "slam_defaults": dict(self.slam_defaults),
                "slam_defaults_known": dict(self.slam_defaults_known)}


# ---------------------------------------------------------------- file helpers

def need_file(folder: Path, name: str) -> Path:
    """``folder/name``, or an InputError naming the missing file."""
    p = Path(folder) / name
    if not p.is_file():
        raise InputError("file not found (is this the right dataset folder?)", path=str(p))
    return p


def need_folder(path) -> Path:
    p = Path(path)
    if not p.exists():
        raise InputError("dataset folder not found", path=str(p))
    if not p.is_dir():
        raise InputError("expected a dataset folder, got a file", path=str(p))
    return p


def load_mat(path: Path, keys: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Read variables from a MATLAB v4–v7.2 ``.mat`` file, each flattened where 1-D.

    Raises
    ------
    InputError
        Unreadable/truncated file, a v7.3 (HDF5) file, or a missing variable (as key).
    """
    import scipy.io

    try:
        data = scipy.io.loadmat(str(path))
    except NotImplementedError:
        raise InputError("MATLAB v7.3 (HDF5) files are not supported; re-save with "
                         "-v7 or install h5py", path=str(path)) from None
    except Exception as exc:  # scipy raises ValueError/TypeError/OSError on damage
        raise InputError(f"cannot read MATLAB file (truncated or corrupted?): "
                         f"{str(exc)[:120]}", path=str(path)) from None
    out = {}
    for k in keys:
        if k not in data:
            have = sorted(v for v in data if not v.startswith("__"))
            raise InputError(f"variable missing (file has: {', '.join(have)})",
                             path=str(path), key=k)
        out[k] = data[k]
    return out


def vector(arr, path: Path, key: str, n: int | None = None, finite: bool = True) -> np.ndarray:
    """A mat variable as a 1-D float vector, checked for length and finiteness."""
    a = np.asarray(arr)
    if a.ndim > 2 or (a.ndim == 2 and min(a.shape) > 1):
        raise InputError(f"expected a vector, got shape {a.shape}", path=str(path), key=key)
    a = a.astype(float).reshape(-1)
    if n is not None and len(a) != n:
        raise InputError(f"expected {n} values, got {len(a)}", path=str(path), key=key)
    if finite and not np.all(np.isfinite(a)):
        k = int(np.flatnonzero(~np.isfinite(a))[0])
        raise InputError(f"non-finite value at index {k + 1}", path=str(path), key=key)
    return a


def check_increasing(t: np.ndarray, path: Path, key: str, strict: bool = False) -> None:
    d = np.diff(t)
    bad = np.flatnonzero(d <= 0 if strict else d < 0)
    if len(bad):
        raise InputError(f"time goes backwards at index {int(bad[0]) + 2}",
                         path=str(path), key=key)


def read_table(path: Path, ncols: int, names: tuple[str, ...]) -> np.ndarray:
    """A whitespace table with ``#`` comments as an (N, ncols) float array.

    Every line must have exactly ``ncols`` finite numbers; otherwise a LogFormatError
    names the file and line (a truncated last line included).
    """
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", path=str(path)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise LogFormatError("not a text file", path=str(path)) from None
    # fast path: numpy parses the whole file; on failure find the bad line
    try:
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            arr = np.loadtxt(text.splitlines(), comments="#", ndmin=2, dtype=float)
        if arr.size == 0:
            arr = arr.reshape(0, ncols)
        if arr.shape[1] == ncols and np.all(np.isfinite(arr)):
            return arr
    except ValueError:
        pass
    for lineno, line in enumerate(text.split("\n"), start=1):
        body = line.split("#", 1)[0].split()
        if not body:
            continue
        if len(body) != ncols:
            raise LogFormatError(f"expected {ncols} fields ({' '.join(names)}), got "
                                 f"{len(body)}", path=str(path), line=lineno)
        for tok, nm in zip(body, names):
            try:
                v = float(tok)
            except ValueError:
                raise LogFormatError(f"{nm} is not a number: {tok[:30]!r}", path=str(path),
                                     line=lineno) from None
            if not math.isfinite(v):
                raise LogFormatError(f"{nm} is not finite: {tok[:30]!r}", path=str(path),
                                     line=lineno)
    raise LogFormatError("cannot parse the table", path=str(path))  # pragma: no cover


#: filter states only the EKF's standard and invariant forms take (a smoother or FEJ
#: refuses them when the user sets them)
EKF_ONLY_STATES = ("range_scale_std", "speed_scale_std")
#: settings of which at most one may be on: the EKF's linearisation forms
EXCLUSIVE_FORMS = ("fej", "invariant")


def merge_slam_defaults(defaults: dict, known_defaults: dict, overrides: dict,
                        known: bool) -> dict:
    """A dataset's filter defaults (then its ``known_defaults`` with known ids), then
    the user's ``overrides`` (nested tables merged). A form the user turns on
    (``fej`` or ``invariant``) turns the defaults' other one off unless the user set
    that too, so ``--set fej=true`` works whichever form the dataset defaults to.
    With a smoothing back-end, or ``fej`` turned on by the user, the defaults' scale
    states (:data:`EKF_ONLY_STATES`) are left out: the graph has no such variable, and
    FEJ does not take them (the user's own are kept, and then refused naming the key)."""
    data = dict(defaults)
    if known:
        data.update(known_defaults)
    for k in EXCLUSIVE_FORMS:
        if overrides.get(k) is True:
            for other in EXCLUSIVE_FORMS:
                if other != k and other not in overrides:
                    data[other] = False
    if overrides.get("backend", data.get("backend", "ekf")) != "ekf" or \
            overrides.get("fej") is True:
        for k in EKF_ONLY_STATES:
            data.pop(k, None)
    return _deep_merge(data, overrides)


def _deep_merge(base: dict, over) -> dict:
    """``over`` on ``base``; a nested table keeps the base's other keys."""
    out = dict(base)
    for k, v in over.items():
        out[k] = (_deep_merge(out[k], v) if hasattr(v, "items")
                  and hasattr(out.get(k), "items") else v)
    return out


def params_from(defaults: dict) -> list[Param]:
    """PARAM records for the event log (sigma_range, sigma_bearing) from defaults."""
    out = []
    for key, name in (("sigma_range_m", "sigma_range"), ("sigma_bearing_rad", "sigma_bearing")):
        if key in defaults:
            out.append(Param(name, float(defaults[key])))
    return out


def merge_by_time(odoms, obs) -> list[Record]:
    """ODOMs and OBS in time order; at equal times the ODOM comes first (the
    observation is taken at the pose the ODOM ends at)."""
    keyed = [(o.t, 0, k, o) for k, o in enumerate(odoms)]
    keyed += [(o.t, 1, k, o) for k, o in enumerate(obs)]
    keyed.sort(key=lambda e: (e[0], e[1], e[2]))
    return [e[3] for e in keyed]
