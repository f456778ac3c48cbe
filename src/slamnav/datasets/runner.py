"""Run EKF-SLAM on a loaded dataset, score it, and write a result directory.

The library function behind ``slamnav dataset``: the CLI only parses options.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config.base import load_settings
from ..config.slam import SlamSettings
from ..io.results import TRUTH_NO_HEADING as _NO_HEADING
from ..types import Obs, Odom
from .base import Dataset, merge_slam_defaults
from .odometry import dead_reckoning

#: Map-matching radius per dataset (unknown association), m: about half the smallest
#: spacing of the true landmarks, so one estimate cannot match two.
#: Comment marking a truth log whose TRUTH headings are placeholders (GPS).
TRUTH_NO_HEADING = f"{_NO_HEADING} (GPS): TRUTH th is 0"

MATCH_RADIUS_M = {"car-park": 1.5, "mrclam": 0.5, "freiburg": 1.0, "victoria-park": 1.0,
                  "rosbag": 0.5}


def dataset_settings(ds: Dataset, overrides: dict[str, Any] | None = None, *,
                     known_ids: bool = False) -> SlamSettings:
    """Filter settings for ``ds``: its documented defaults, the start pose, then overrides.

    The association is ``"known"`` with ``known_ids``, else the dataset's own default
    (``slam_defaults["association"]``), else ``"nn"``; with ``"known"`` the dataset's
    ``slam_defaults_known`` replace its defaults (see
    :func:`~slamnav.datasets.base.merge_slam_defaults`).
    Overrides are ``SlamSettings`` keys (validated; a bad key raises ConfigError).
    """
    over = {k: v for k, v in (overrides or {}).items() if v is not None}
    base = {**ds.slam_defaults, "initial_pose": tuple(float(v) for v in ds.start_pose)}
    base["association"] = "known" if known_ids else base.get("association", "nn")
    known = over.get("association", base["association"]) == "known"
    data: dict[str, Any] = merge_slam_defaults(
        base, dict(getattr(ds, "slam_defaults_known", None) or {}), over, known)
    return load_settings(SlamSettings, data, source=f"{ds.name} settings")


def dead_reckoning_track(ds: Dataset):
    """Dead reckoning of ``ds`` from its start pose: ``(t (T,), poses (T, 3))``."""
    t, p = dead_reckoning(ds.start_pose, [r for r in ds.records if isinstance(r, Odom)])
    return np.r_[ds.start_t, t], np.vstack([ds.start_pose, p])


@dataclass
class DatasetRun:
    """A SLAM run on a dataset with its scores.

    Attributes
    ----------
    dataset : Dataset
    settings : SlamSettings
    run : slamnav.slam.SlamRun
    metrics : dict
        JSON-ready scores (:func:`slamnav.metrics.evaluate`; ``dead_reckoning``: the
        trajectory scores of dead reckoning) plus timing.
    dr_t : ndarray, shape (T,)
    dr_poses : ndarray, shape (T, 3)
        Dead reckoning from the same start.
    """
    dataset: Dataset
    settings: SlamSettings
    run: Any
    metrics: dict
    dr_t: np.ndarray
    dr_poses: np.ndarray

    def __repr__(self) -> str:  # short: a notebook cell showing a run must not print MBs
        ate = self.metrics.get("ate_rmse_m")
        rms = f", ATE {ate:.3f} m" if ate is not None else ""
        return (f"DatasetRun({self.dataset.name!r}, association "
                f"{self.settings.association!r}{rms}, {len(self.run.map_ids)} landmarks)")


def run_dataset(ds: Dataset, settings: SlamSettings, *, progress=None,
                score_start=None) -> DatasetRun:
    """EKF-SLAM on ``ds`` and its scores against the dataset's ground truth.

    The map is kept about 300 times over the run (for the landmarks-over-time figure
    and ``map_history.npz``).

    Parameters
    ----------
    ds : Dataset
    settings : SlamSettings
    progress : callable, optional
    score_start : ndarray, shape (3,), optional
        The pose, in the truth's frame, the robot really started from: the scores
        anchor the truth there. Default: where the filter (``settings.initial_pose``)
        and dead reckoning (``ds.start_pose``) start. Give the true start when they
        start from a deliberately wrong pose
        (:func:`slamnav.datasets.validation.with_heading_error`), so that anchoring
        does not rotate the truth onto the error.
    """
    from ..smoothing import run_backend

    t0, c0 = time.perf_counter(), time.process_time()
    n_scans = len({r.t for r in ds.records if isinstance(r, Obs)})
    snap = max(1, n_scans // 300)
    run = run_backend(ds.records, settings, progress=progress, snapshot_every=snap,
                      start_t=ds.start_t)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    dr_t, dr_p = dead_reckoning_track(ds)
    from ..metrics import trajectory_scores

    known = settings.association == "known"
    ref = ds.truth.reference()
    metrics = dict(ref.evaluate(run.times, run.poses, covs=run.pose_covs,
                                initial_pose=(settings.initial_pose if score_start is None
                                              else score_start), map_ids=run.map_ids,
                                map_means=run.map_means, map_covs=run.map_covs,
                                match_by_id=known, nis=run.nis,
                                match_dist_m=MATCH_RADIUS_M.get(ds.name, 1.0)).scores)
    metrics["truth_kind"] = ds.truth.kind
    metrics["final_pose"] = [float(v) for v in run.poses[-1]]
    metrics["dead_reckoning"] = trajectory_scores(ref.evaluate(
        dr_t, dr_p, initial_pose=ds.start_pose if score_start is None else score_start))
    metrics.update(dataset=ds.name, association=settings.association, backend=settings.backend,
                   landmarks_mapped=int(len(run.map_ids)), slam_wall_s=wall,
                   slam_cpu_s=cpu,
                   duration_s=ds.duration_s, distance_m=ds.distance_m,
                   real_time_factor=(ds.duration_s / wall) if wall > 0 else None,
                   filter_counts={k: (int(v) if isinstance(v, (int, np.integer)) else v)
                                  for k, v in run.counts.items()},
                   loader=ds.report())
    if ds.obs_ids is not None and getattr(run, "assignments", None) is not None \
            and len(run.assignments) == len(ds.obs_ids):
        # how right the association was, against the dataset's own ids (not the filter's)
        from ..metrics import association_scores
        t_obs = np.array([r.t for r in ds.records if isinstance(r, Obs)])
        metrics["association_scores"] = association_scores(ds.obs_ids, run.assignments, t_obs)
    rb = run.summary.get("range_bias") if run.summary else None
    if rb is not None:      # the range bias estimated from the log (range_bias_std_m)
        metrics["range_bias_m"] = float(rb["estimate_m"])
        metrics["range_bias_std_m"] = float(rb["std_m"])
        metrics["range_bias_beyond_prior"] = bool(rb["beyond_prior"])
    ts = run.summary.get("turn_scale") if run.summary else None
    if ts is not None:      # the turn scale estimated as a state (turn_scale_std)
        metrics["turn_scale"] = float(ts["estimate"])
        metrics["turn_scale_std"] = float(ts["std"])
    for key in ("range_scale", "speed_scale"):      # range_scale_std, speed_scale_std
        est = run.summary.get(key) if run.summary else None
        if est is not None:
            metrics[key] = float(est["estimate"])
            metrics[key + "_std"] = float(est["std"])
    return DatasetRun(ds, settings, run, metrics, dr_t, dr_p)


def write_run(out_dir, res: DatasetRun, *, write_log: bool = False) -> list[str]:
    """Write a result directory (figures are drawn by :mod:`slamnav.viz.datasets`).

    Files: the docs/formats.md set through :func:`slamnav.io.results.write_slam_result`
    (poses.csv, map.csv, summary.json, trajectory.tum, map_history.npz),
    ``metrics.json``, ``truth.txt`` (TRUTH/LANDMARK event log), ``dead_reckoning.csv``,
    ``scans.npz`` (raw scans, for ``slamnav grid``) when the dataset has them and, with ``write_log``, ``log.txt`` (the records the filter read).

    Returns
    -------
    list of str
        Names written.
    """
    from ..io.eventlog import write_log as _write_log
    from ..io.results import write_metrics, write_slam_result, write_track_csv
    from ..metrics import unique_stamps

    ds = res.dataset
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_slam_result(out, res.run, res.settings, extra={"dataset": ds.report()},
                      truth=(*unique_stamps(ds.truth.t, ds.truth.poses()),
                             ds.truth.th is not None) if len(ds.truth.t) else None)
    write_metrics(out / "metrics.json", res.metrics)
    comments = [f"ground truth of {ds.name} ({ds.truth.kind})"]
    if ds.truth.th is None and len(ds.truth.t):
        comments.append(TRUTH_NO_HEADING)
    _write_log(out / "truth.txt", ds.truth.records(), comments=comments)
    write_track_csv(out / "dead_reckoning.csv", res.dr_t, res.dr_poses)
    names = ["poses.csv", "map.csv", "summary.json", "trajectory.tum", "metrics.json",
             "truth.txt", "dead_reckoning.csv"] + (["truth.tum"] if len(ds.truth.t) else [])
    if ds.scans is not None:
        from ..io.atomic import write_npz
        write_npz(out / "scans.npz", ds.scans)
        names.append("scans.npz")
    if write_log:
        from . import export_log
        export_log(ds, out / "log.txt", with_truth=False)
        names.append("log.txt")
    return names
