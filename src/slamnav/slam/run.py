"""Run EKF-SLAM over a sequence of records (an event log, a simulation, a dataset)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, Iterator, NamedTuple

import numpy as np

from ..config.slam import SlamSettings
from ..errors import InputError
from ..types import Obs, Odom, Param
from .ekf import DEFAULT_SIGMA_BEARING_RAD, DEFAULT_SIGMA_RANGE_M, EkfSlam, decision_ids

__all__ = ["SlamRun", "run_slam", "resolve_settings", "PARAM_KEYS", "iter_steps",
           "drive", "PredictStep", "ScanStep", "PoseRow"]

# PARAM name in a log -> SlamSettings field it sets (when the settings leave it None)
PARAM_KEYS = {"sigma_range": "sigma_range_m", "sigma_bearing": "sigma_bearing_rad"}


@dataclass
class SlamRun:
    """Everything a SLAM run produced.

    Attributes
    ----------
    times : ndarray, shape (T,)
        Start time, then one per ODOM time, s.
    poses : ndarray, shape (T, 3)
        Pose estimate after all records at that time.
    pose_covs : ndarray, shape (T, 3, 3)
    map_ids : ndarray, shape (n,) int
    map_means : ndarray, shape (n, 2)
    map_covs : ndarray, shape (n, 2, 2)
    nis : ndarray, shape (M,)
        NIS (χ²(2) under a consistent filter) of every fused observation.
    nis_t : ndarray, shape (M,)
        Their times.
    counts : dict
        predict, scans, obs, matched, new, ambiguous, dropped, removed, ...
    settings : SlamSettings
        The settings used, with the noise resolved from PARAM records.
    snapshots : list of (t, ids (n,), means (n, 2), covs (n, 2, 2))
        The map every ``snapshot_every`` scans and at the end (empty when off).
    summary : dict
        JSON-ready: counts, timing, resolved settings.
    full_state, full_cov : ndarray
        Final x_a and P_a (for NEES of the whole state).
    assignments : ndarray, shape (M,) int, optional
        Unknown association: the landmark id each OBS (in record order) was fused
        into, −1 for none (tentative, clutter, dropped); the best hypothesis' with a
        bank. None with known ids. Scored by :func:`slamnav.metrics.association_scores`.
    """
    times: np.ndarray
    poses: np.ndarray
    pose_covs: np.ndarray
    map_ids: np.ndarray
    map_means: np.ndarray
    map_covs: np.ndarray
    nis: np.ndarray
    nis_t: np.ndarray
    counts: dict
    settings: SlamSettings
    snapshots: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)
    full_state: np.ndarray | None = None
    full_cov: np.ndarray | None = None
    full_ids: np.ndarray | None = None
    assignments: np.ndarray | None = None

    def __repr__(self) -> str:  # short: a notebook cell showing a run must not print MBs
        t = f"{self.times[0]:g}..{self.times[-1]:g} s" if len(self.times) else "empty"
        return (f"SlamRun({len(self.times)} poses, {t}, {len(self.map_ids)} landmarks, "
                f"association {self.settings.association!r}, {len(self.snapshots)} snapshots)")


def resolve_settings(records, settings: SlamSettings | None = None) -> tuple[SlamSettings, dict]:
    """Fill the noise the settings leave unset from the log's PARAM records.

    Returns
    -------
    settings : SlamSettings
        With ``sigma_range_m`` and ``sigma_bearing_rad`` set.
    used : dict
        Where each came from: ``"settings"``, ``"PARAM"`` or ``"default"``.
    """
    s = settings if settings is not None else SlamSettings()
    params = {r.name: r.value for r in records if isinstance(r, Param)}
    upd, used = {}, {}
    defaults = {"sigma_range_m": DEFAULT_SIGMA_RANGE_M,
                "sigma_bearing_rad": DEFAULT_SIGMA_BEARING_RAD}
    for pname, key in PARAM_KEYS.items():
        if getattr(s, key) is not None:
            used[key] = "settings"
        elif pname in params:
            v = float(params[pname])
            if not (v > 0 and math.isfinite(v)):
                raise InputError(f"PARAM {pname} must be > 0 (got {v!r})", key=pname)
            upd[key] = v
            used[key] = "PARAM"
        else:
            upd[key] = defaults[key]
            used[key] = "default"
    return (s.model_copy(update=upd) if upd else s), used


def start_stamp(records, start_t: float | None = None) -> float:
    """The start pose's stamp: ``start_t`` when given and before the first ODOM; else 0
    when the log starts at or after 0 and its first ODOM is after 0; else 1 s before
    its first record. Never the stamp of an ODOM row, so the stamps of ``poses.csv``
    strictly increase (docs/results.md; evo's ``--full_check``)."""
    first = first_odom = None
    for r in records:
        t = getattr(r, "t", None)
        if t is None:
            continue
        first = float(t) if first is None else first
        if isinstance(r, Odom):
            first_odom = float(t)
            break
    if start_t is not None and (first_odom is None or float(start_t) < first_odom):
        return float(start_t)
    if first is None or (first >= 0.0 and (first_odom is None or first_odom > 0.0)):
        return 0.0
    return first - 1.0
class PredictStep(NamedTuple):
    """Predict with this ODOM."""
    odom: Odom


class ScanStep(NamedTuple):
    """Update with every OBS of one time: z (k, 2) range/bearing, ids (k,) (−1: none)."""
    t: float
    z: np.ndarray
    ids: list


class PoseRow(NamedTuple):
    """Record the pose now: the estimate after all records at ODOM time ``t``."""
    t: float


def iter_steps(records, progress: Callable[[int, int], None] | None = None,
               total: int | None = None) -> Iterator[PredictStep | ScanStep | PoseRow]:
    """The filter's steps from records in time order (no estimation here).

    OBS records with the same time form one :class:`ScanStep`; each ODOM gives a
    :class:`PredictStep`, and its pose row (:class:`PoseRow`) follows once every
    record at its time has been seen. TRUTH, LANDMARK and PARAM are skipped (truth is
    never read).

    Parameters
    ----------
    records : iterable of Record
    progress : callable(done, total), optional
        Called every 5,000 records and at the end.
    total : int, optional
        Number of records, for ``progress``.

    Raises
    ------
    InputError
        If time goes backwards (the record is named by its 1-based position).
    """
    pend_t = None     # ODOM time whose row waits for the OBS at the same time
    scan_t = None
    scan_z: list = []
    scan_id: list = []
    last_t = -math.inf
    k = -1
    for k, r in enumerate(records):
        if progress is not None and k % 5000 == 0:
            progress(k, total)
        if isinstance(r, Odom):
            t = float(r.t)
            if t < last_t:
                raise InputError(f"record {k + 1}: time goes backwards ({t!r} after {last_t!r})")
            last_t = t
            if scan_t is not None:
                yield ScanStep(scan_t, np.array(scan_z, dtype=float).reshape(-1, 2), scan_id)
                scan_t, scan_z, scan_id = None, [], []
            if pend_t is not None:
                yield PoseRow(pend_t)
            yield PredictStep(r)
            pend_t = t
        elif isinstance(r, Obs):
            t = float(r.t)
            if t < last_t:
                raise InputError(f"record {k + 1}: time goes backwards ({t!r} after {last_t!r})")
            last_t = t
            if scan_t is not None and t != scan_t:
                yield ScanStep(scan_t, np.array(scan_z, dtype=float).reshape(-1, 2), scan_id)
                scan_t, scan_z, scan_id = None, [], []
            if pend_t is not None and t != pend_t:
                yield PoseRow(pend_t)
                pend_t = None
            scan_t = t
            scan_z.append((r.range, r.bearing))
            scan_id.append(-1 if r.id is None else int(r.id))
        else:
            t = getattr(r, "t", None)
            if t is not None:
                last_t = max(last_t, float(t))
    if scan_t is not None:
        yield ScanStep(scan_t, np.array(scan_z, dtype=float).reshape(-1, 2), scan_id)
    if pend_t is not None:
        yield PoseRow(pend_t)
    if progress is not None:
        progress(total if total is not None else k + 1, total if total is not None else k + 1)


def drive(ekf: EkfSlam, steps: Iterable, rows: int, t0: float,
          snapshot_every: int | None = None, assign: list | None = None):
    """Run ``ekf`` over :func:`iter_steps` output; the pose track and map snapshots.

    Parameters
    ----------
    ekf : EkfSlam
    steps : iterable of PredictStep, ScanStep, PoseRow
    rows : int
        Upper bound on the pose rows (1 + number of ODOM).
    t0 : float
        Stamp of the start row, s.
    snapshot_every : int, optional
        Keep the map every this many scans.

    Returns
    -------
    times (T,), poses (T, 3), covs (T, 3, 3), snapshots : list
        T ≤ ``rows``: the start row, then one per :class:`PoseRow`. With ``assign``
        (a list) and unknown association, each scan's landmark id per observation
        (−1 none) is appended to it.
    """
    known = ekf.settings.association == "known"
    times = np.empty(rows)
    poses = np.empty((rows, 3))
    covs = np.empty((rows, 3, 3))
    times[0] = t0
    poses[0] = ekf.pose_view
    covs[0] = ekf.pose_cov_view
    row = 0
    snaps = []
    for st in steps:
        if type(st) is PredictStep:
            ekf.predict(st.odom)
        elif type(st) is ScanStep:
            dec = ekf.update(st.t, st.z, st.ids if known else None)
            if assign is not None and not known:
                assign.append(decision_ids(dec, len(st.z)))
            if snapshot_every and ekf.counts["scans"] % snapshot_every == 0:
                snaps.append((st.t, *ekf.landmarks()))
        else:
            if times[row] != st.t:  # two ODOM at one time: one row, the later estimate
                row += 1
            times[row] = st.t
            poses[row] = ekf.pose_view
            covs[row] = ekf.pose_cov_view
    return times[:row + 1].copy(), poses[:row + 1].copy(), covs[:row + 1].copy(), snaps


def _concat_ids(parts) -> np.ndarray:
    return np.concatenate(parts).astype(np.int64) if parts else np.zeros(0, np.int64)


def range_bias_summary(b: float, std: float, prior_std: float) -> dict:
    """``summary.json``'s ``range_bias``: the estimate, its σ, the prior σ, and
    ``beyond_prior``: the estimate lies beyond 2 prior σ from 0 — a calibration that
    ran away (measured on a perturbed MRCLAM copy with known ids: −0.85 m), not a
    plausible camera; the run's covariances should not be trusted then."""
    return {"estimate_m": float(b), "std_m": float(std), "prior_std_m": float(prior_std),
            "beyond_prior": bool(abs(b) > 2.0 * prior_std)}


def scale_summary(k: float, std: float, prior_std: float) -> dict:
    """``summary.json``'s ``range_scale`` and ``speed_scale``: the estimate of 1 + s,
    its σ, the prior σ of s, and ``beyond_prior`` (|s| beyond 2 prior σ, as for the
    bias)."""
    return {"estimate": float(k), "std": float(std), "prior_std": float(prior_std),
            "beyond_prior": bool(abs(k - 1.0) > 2.0 * prior_std)}


def run_slam(records: Iterable, settings: SlamSettings | None = None,
             progress: Callable[[int, int], None] | None = None,
             snapshot_every: int | None = None, start_t: float | None = None) -> SlamRun:
    """EKF-SLAM over records in time order: :func:`iter_steps` driven by :func:`drive`.

    Parameters
    ----------
    records : iterable of Record
        PARAM, ODOM and OBS are used; TRUTH and LANDMARK are ignored (never read).
        OBS records with the same time form one scan (one update).
    settings : SlamSettings, optional
    progress : callable(done, total), optional
        Called every few thousand records and at the end.
    snapshot_every : int, optional
        Keep the map every this many scans (and at the end).
    start_t : float, optional
        Stamp of the start pose (e.g. a dataset's start time), used when it is before
        the first ODOM; see :func:`start_stamp`.

    Returns
    -------
    SlamRun

    Raises
    ------
    InputError
        No ODOM or OBS record; time going backwards; or ``association="known"`` and an OBS has no id field
        at all in the whole log.
    """
    records = list(records)
    if not any(isinstance(r, (Odom, Obs)) for r in records):
        # an empty run would score a perfect ATE of 0
        raise InputError("no ODOM or OBS records to run on")
    s, used = resolve_settings(records, settings)
    if s.association == "known" and not any(
            isinstance(r, Obs) and r.id is not None for r in records) and any(
            isinstance(r, Obs) for r in records):
        raise InputError("association 'known' but the log's OBS records carry no ids; "
                         "use --association nn or jcbb", key="slam.association")
    n_odom = sum(1 for r in records if isinstance(r, Odom))
    n_scans = len({r.t for r in records if isinstance(r, Obs)})
    ekf = EkfSlam(s, expected_steps=n_odom + n_scans)
    t_start = time.perf_counter()
    t0 = start_stamp(records, start_t)
    bank = None
    if s.hypotheses > 1 and s.association != "known":
        from .hypotheses import drive_bank
        times, poses, covs, snaps, bank = drive_bank(
            ekf, iter_steps(records, progress, len(records)), t0, snapshot_every)
        ekf = bank.best
        assignments = _concat_ids([ids for ids, _ in bank.hyps[0].seg.scan_history()])
    else:
        parts: list = []
        times, poses, covs, snaps = drive(
            ekf, iter_steps(records, progress, len(records)), n_odom + 1, t0, snapshot_every,
            assign=parts)
        assignments = None if s.association == "known" else _concat_ids(parts)
    ids, means, mcovs = ekf.landmarks()
    if snapshot_every:
        snaps.append((ekf.t, ids, means, mcovs))
    wall = time.perf_counter() - t_start
    counts = dict(ekf.counts)
    counts["landmarks"] = int(ids.size)
    counts["odom"] = n_odom
    summary = {
        "counts": counts,
        "wall_s": wall,
        "kernel": ekf.kernels,
        "noise_source": used,
        "settings": s.model_dump(mode="json"),
        "mean_nis": (float(np.nanmean(ekf.nis) if ekf.skipped else np.mean(ekf.nis))
                     if ekf.nis else None),
        "skipped_updates": [m for _, m in ekf.skipped[:100]],
    }
    rb = ekf.range_bias
    if rb is not None:
        summary["range_bias"] = range_bias_summary(rb[0], rb[1], s.range_bias_std_m)
    rs = ekf.range_scale
    if rs is not None:
        summary["range_scale"] = scale_summary(rs[0], rs[1], s.range_scale_std)
    ts = ekf.turn_scales
    if ts:                  # the odometry's turn scale(s) estimated as a state
        summary["turn_scale"] = {"estimate": ts[0][0], "std": ts[0][1],
                                 "prior_std": float(s.turn_scale_std),
                                 "walk_per_sqrt_s": float(s.turn_scale_walk)}
        if len(ts) == 2:    # turn_scale_split: "estimate" and "std" are the left turns'
            summary["turn_scale"]["per_direction"] = {
                side: {"estimate": k, "std": sd} for side, (k, sd) in zip(("left", "right"), ts)}
    vs = ekf.speed_scale
    if vs is not None:      # the odometry's speed scale estimated as a state
        summary["speed_scale"] = scale_summary(vs[0], vs[1], s.speed_scale_std)
    if bank is not None:
        summary["hypotheses"] = {**bank.stats, "final": len(bank.hyps),
                                 "log_likelihood": [h.score for h in bank.hyps]}
    keep = ekf.confirmed_mask()
    cols = np.concatenate([[0, 1, 2], (3 + 2 * np.flatnonzero(keep)[:, None]
                                       + np.arange(2)).ravel()]).astype(int)
    b = ekf.belief()
    return SlamRun(times=times, poses=poses, pose_covs=covs, map_ids=ids, map_means=means,
                   map_covs=mcovs, nis=np.asarray(ekf.nis), nis_t=np.asarray(ekf.nis_t),
                   counts=counts, settings=s, snapshots=snaps, summary=summary,
                   full_state=b.state[cols].copy(), full_cov=b.cov[np.ix_(cols, cols)].copy(),
                   full_ids=b.ids[keep].copy(), assignments=assignments)
