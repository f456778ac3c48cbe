"""Score a SLAM estimate against ground truth: the numbers of ``metrics.json``."""

from __future__ import annotations

import numpy as np

from .consistency import chi2_band, pose_nees
from .mapping import match_landmarks
from .trajectory import align_to_start, interpolate_poses, position_errors

__all__ = ["evaluate_slam", "truth_arrays"]


def truth_arrays(records):
    """Split TRUTH/LANDMARK records into arrays.

    Returns
    -------
    t : ndarray, shape (R,)
    poses : ndarray, shape (R, 3)
    ids : ndarray, shape (m,) int
    points : ndarray, shape (m, 2)
    """
    from ..types import Landmark, Truth
    tr = [r for r in records if isinstance(r, Truth)]
    lm = [r for r in records if isinstance(r, Landmark)]
    t = np.array([r.t for r in tr], float)
    poses = np.array([[r.x, r.y, r.th] for r in tr], float).reshape(-1, 3)
    ids = np.array([r.id for r in lm], int)
    pts = np.array([[r.x, r.y] for r in lm], float).reshape(-1, 2)
    return t, poses, ids, pts


def evaluate_slam(times, poses, covs, map_ids, map_means, truth_t, truth_poses,
                  true_ids=None, true_points=None, initial_pose=(0.0, 0.0, 0.0),
                  match_by_id: bool = False, match_dist_m: float = 1.0,
                  map_covs=None):
    """ATE, final position error, pose NEES, map RMSE, spurious landmarks.

    The truth is first expressed in the estimator's frame (its pose at the estimate's
    start time maps to ``initial_pose``).

    Parameters
    ----------
    times, poses, covs : ndarray, shapes (T,), (T, 3), (T, 3, 3)
    map_ids, map_means : ndarray, shapes (n,), (n, 2)
    truth_t, truth_poses : ndarray, shapes (R,), (R, 3)
    true_ids, true_points : ndarray, shapes (m,), (m, 2), optional
    initial_pose : (3,)
    match_by_id : bool
        Pair landmarks by id (known association) instead of by position.
    match_dist_m : float
        Largest distance of a position match, m.
    map_covs : ndarray, shape (n, 2, 2), optional
        For the mean landmark NEES.

    Returns
    -------
    metrics : dict
        JSON-ready numbers.
    aligned : dict
        ``t``, ``err`` (m, 3), ``covs`` (m, 3, 3), ``nees_t``, ``nees``,
        ``truth_poses`` and ``true_points`` in the estimator's frame (for figures).
    """
    times = np.asarray(times, float)
    poses = np.asarray(poses, float).reshape(-1, 3)
    covs = np.asarray(covs, float).reshape(-1, 3, 3)
    truth_t = np.asarray(truth_t, float)
    out = {"n_poses": int(times.size), "n_truth": int(truth_t.size)}
    if truth_t.size == 0:
        return out, {}
    anchor = interpolate_poses(truth_t, truth_poses, [min(max(times[0], truth_t[0]), truth_t[-1])])[0]
    tp, tl = align_to_start(truth_poses, anchor, initial_pose,
                            None if true_points is None else true_points)
    t, err = position_errors(times, poses, truth_t, tp)
    ok = np.isin(times, t)
    pos = np.hypot(err[:, 0], err[:, 1])
    out["ate_rmse_m"] = float(np.sqrt(np.mean(pos ** 2))) if pos.size else None
    out["final_position_error_m"] = float(pos[-1]) if pos.size else None
    out["max_position_error_m"] = float(pos.max()) if pos.size else None
    out["heading_rmse_rad"] = float(np.sqrt(np.mean(err[:, 2] ** 2))) if pos.size else None
    nt, nees = pose_nees(times, poses, covs, truth_t, tp)
    out["mean_pose_nees"] = float(np.mean(nees)) if nees.size else None
    lo, hi = chi2_band(3, 1)
    out["pose_nees_frac_in_95"] = float(np.mean((nees > lo) & (nees < hi))) if nees.size else None
    aligned = {"t": t, "err": err, "covs": covs[ok], "nees_t": nt, "nees": nees,
               "truth_poses": tp, "true_points": tl}
    if tl is not None and len(tl):
        m = match_landmarks(map_means, tl, max_dist_m=match_dist_m,
                            est_ids=map_ids if match_by_id else None,
                            true_ids=true_ids if match_by_id else None)
        out["landmarks_estimated"] = int(np.asarray(map_means).reshape(-1, 2).shape[0])
        out["landmarks_true"] = int(len(tl))
        out["landmarks_matched"] = int(m.est_index.size)
        out["spurious_landmarks"] = int(m.spurious)
        out["map_rmse_m"] = float(np.sqrt(np.mean(m.errors ** 2))) if m.errors.size else None
        if map_covs is not None and m.est_index.size:
            from .consistency import map_nees
            mc = np.asarray(map_covs, float).reshape(-1, 2, 2)[m.est_index]
            v = map_nees(np.asarray(map_means).reshape(-1, 2)[m.est_index], mc, tl[m.true_index])
            out["mean_landmark_nees"] = float(np.mean(v))
        aligned["match"] = m
    return out, aligned
