"""Scores of a trajectory and map against a dataset's ground truth.

The estimate is interpolated at the ground-truth times (never the reverse), so GPS
gaps are simply times without a score rather than straight lines through them.
"""

from __future__ import annotations

import numpy as np

from ..geometry import wrap_angle
from .base import GroundTruth


def interp_poses(t, poses, tq):
    """Poses at times ``tq`` by linear interpolation (heading unwrapped first).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Increasing times, s.
    poses : ndarray, shape (T, 3)
    tq : ndarray, shape (Q,)
        Query times within ``[t[0], t[-1]]``.

    Returns
    -------
    ndarray, shape (Q, 3)
    """
    poses = np.asarray(poses, float)
    th = np.unwrap(poses[:, 2])
    return np.stack([np.interp(tq, t, poses[:, 0]), np.interp(tq, t, poses[:, 1]),
                     wrap_angle(np.interp(tq, t, th))], axis=1)


def trajectory_errors(t, poses, truth: GroundTruth):
    """Position (and heading) errors at the ground-truth times inside the estimate.

    Returns
    -------
    tq : ndarray, shape (Q,)
    pos_err : ndarray, shape (Q,)
        m.
    head_err : ndarray, shape (Q,) or None
        rad, wrapped (None when the truth has no heading).
    """
    t = np.asarray(t, float)
    sel = (truth.t >= t[0]) & (truth.t <= t[-1])
    tq = truth.t[sel]
    est = interp_poses(t, poses, tq)
    pos = np.hypot(est[:, 0] - truth.xy[sel, 0], est[:, 1] - truth.xy[sel, 1])
    head = None if truth.th is None else wrap_angle(est[:, 2] - truth.th[sel])
    return tq, pos, head


def _stats(e):
    e = np.asarray(e, float)
    if len(e) == 0:
        return {"n": 0}
    return {"n": int(len(e)), "rmse_m": float(np.sqrt(np.mean(e * e))),
            "median_m": float(np.median(e)), "mean_m": float(np.mean(e)),
            "p90_m": float(np.percentile(e, 90)), "max_m": float(np.max(e)),
            "final_m": float(e[-1])}


def map_errors(ids, means, truth: GroundTruth, known_ids: bool, match_radius_m: float):
    """Map scores: by id when known, else each estimate to its nearest true landmark.

    Returns
    -------
    dict
        n_mapped, n_true, n_matched, rmse_m/median_m of matched landmarks, spurious
        (estimates matching no true landmark), missed (true landmarks with no estimate),
        duplicates (extra estimates matched to an already matched landmark).
    """
    ids = np.asarray(ids, int).reshape(-1)
    means = np.asarray(means, float).reshape(-1, 2)
    out = {"n_mapped": int(len(ids)), "n_true": int(len(truth.landmark_ids))}
    if len(truth.landmark_ids) == 0:
        return out
    L = truth.landmarks
    if known_ids:
        pos = {int(i): k for k, i in enumerate(truth.landmark_ids)}
        pairs = [(k, pos[int(i)]) for k, i in enumerate(ids) if int(i) in pos]
        err = np.array([np.hypot(*(means[k] - L[j])) for k, j in pairs])
        matched = {j for _, j in pairs}
        out.update(n_matched=len(pairs), spurious=int(len(ids) - len(pairs)),
                   missed=int(len(L) - len(matched)), duplicates=0)
    else:
        if len(means):
            d = np.hypot(*(means[:, None, :] - L[None]).transpose(2, 0, 1))
            j = np.argmin(d, axis=1)
            dmin = d[np.arange(len(means)), j]
            ok = dmin <= match_radius_m
        else:
            j = np.zeros(0, int)
            dmin = np.zeros(0)
            ok = np.zeros(0, bool)
        # the closest estimate per true landmark is its match; other close ones duplicate it
        err, matched, dup = [], set(), 0
        for k in np.argsort(dmin):
            if not ok[k]:
                continue
            if int(j[k]) in matched:
                dup += 1
                continue
            matched.add(int(j[k]))
            err.append(dmin[k])
        err = np.asarray(err)
        out.update(n_matched=len(matched), spurious=int(np.sum(~ok)), duplicates=dup,
                   missed=int(len(L) - len(matched)), match_radius_m=match_radius_m)
    if len(err):
        out.update(rmse_m=float(np.sqrt(np.mean(err ** 2))), median_m=float(np.median(err)),
                   max_m=float(np.max(err)))
    return out


def score(t, poses, truth: GroundTruth, *, map_ids=None, map_means=None,
          known_ids: bool = False, dr_t=None, dr_poses=None, match_radius_m: float = 1.0,
          final_pose_ref=None):
    """All scores of a run, JSON-ready.

    Parameters
    ----------
    t : ndarray, shape (T,)
    poses : ndarray, shape (T, 3)
        The estimate.
    truth : GroundTruth
    map_ids, map_means : ndarray, shape (n,), (n, 2), optional
    known_ids : bool
        Match landmarks by id.
    dr_t, dr_poses : optional
        Dead reckoning, scored the same way for comparison.
    match_radius_m : float
        Unknown ids: an estimate within this distance of a true landmark matches it.

    Returns
    -------
    dict
    """
    out: dict = {"truth_kind": truth.kind}
    if len(truth.t):
        _, pos, head = trajectory_errors(t, poses, truth)
        out["position"] = _stats(pos)
        if head is not None and len(head):
            out["heading_rmse_rad"] = float(np.sqrt(np.mean(head ** 2)))
        if dr_t is not None:
            _, dpos, dhead = trajectory_errors(dr_t, dr_poses, truth)
            out["dead_reckoning"] = _stats(dpos)
            if dhead is not None and len(dhead):
                out["dead_reckoning"]["heading_rmse_rad"] = float(np.sqrt(np.mean(dhead ** 2)))
    out["final_pose"] = [float(v) for v in np.asarray(poses)[-1]]
    if map_ids is not None:
        out["map"] = map_errors(map_ids, map_means, truth, known_ids, match_radius_m)
    return out
