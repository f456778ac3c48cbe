"""GPS as ground truth: outlier rejection against odometry, and the start heading.

A failing GPS gives gaps (no fixes) and jumps (fixes far from the track). A jump is
recognised without any dataset-specific threshold on position: between two fixes the
vehicle cannot have moved farther than odometry says it drove, plus the GPS noise.
"""

from __future__ import annotations

import numpy as np


def reject_jumps(t, xy, odo_t, odo_dist, tol_m=3.0, slack=0.2, reanchor=10):
    """Flag GPS fixes that are inconsistent with the distance driven.

    A fix is kept when its distance to the last kept fix is at most
    ``(1 + slack) * driven + tol_m``, ``driven`` being the odometry path length
    between the two times. When ``reanchor`` fixes in a row are rejected but agree
    with each other, the GPS (not the earlier fix) is trusted again from there, so a
    single bad fix cannot reject the rest of the log.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Fix times, s.
    xy : ndarray, shape (T, 2)
        Fixes, m.
    odo_t : ndarray, shape (K,)
        Times of the cumulative odometry distance, s (increasing).
    odo_dist : ndarray, shape (K,)
        Cumulative |path length|, m.
    tol_m : float
        GPS noise allowance, m.
    slack : float
        Relative allowance for odometry scale error.
    reanchor : int
        Consecutive mutually consistent rejections that re-anchor the check.

    Returns
    -------
    ndarray, shape (T,), bool
        True for a fix to keep.
    """
    t = np.asarray(t, float)
    xy = np.asarray(xy, float)
    dist = np.interp(t, odo_t, odo_dist)
    keep = np.zeros(len(t), bool)
    if len(t) == 0:
        return keep
    last = 0
    keep[0] = True
    run: list[int] = []
    for k in range(1, len(t)):
        allowed = (1.0 + slack) * (dist[k] - dist[last]) + tol_m
        if np.hypot(*(xy[k] - xy[last])) <= allowed:
            keep[k] = True
            last = k
            run = []
            continue
        # a rejected run consistent with itself re-anchors the check
        if run:
            j = run[-1]
            ok = np.hypot(*(xy[k] - xy[j])) <= (1.0 + slack) * (dist[k] - dist[j]) + tol_m
            run = run + [k] if ok else [k]
        else:
            run = [k]
        if len(run) >= reanchor:
            keep[run] = True
            last = run[-1]
            run = []
    return keep


def fit_heading(gps_xy, gps_t, start_xy, odo_t, odo_xy, max_dist_m=30.0, min_dist_m=5.0):
    """Initial heading that best aligns the dead-reckoned track with the GPS track.

    Solves min_θ Σ ‖g_k − g₀ − R(θ) d_k‖² in closed form over the fixes while the
    vehicle is within ``max_dist_m`` of its start (odometry path length), ``d_k`` the
    dead-reckoned position (started at heading 0) at the fix time. Using the shape of
    the track, not two points, keeps it right when the start is a curve.

    Parameters
    ----------
    gps_xy : ndarray, shape (T, 2)
    gps_t : ndarray, shape (T,)
    start_xy : ndarray, shape (2,)
        g₀, m.
    odo_t : ndarray, shape (K,)
    odo_xy : ndarray, shape (K, 2)
        Dead-reckoned positions from (0, 0, 0) at ``odo_t``.
    max_dist_m, min_dist_m : float
        Use fixes whose dead-reckoned distance from the start is in this range, m.

    Returns
    -------
    float
        Heading, rad (0 if the vehicle never moves ``min_dist_m``).
    """
    d = np.stack([np.interp(gps_t, odo_t, odo_xy[:, 0]),
                  np.interp(gps_t, odo_t, odo_xy[:, 1])], axis=1)
    r = np.hypot(d[:, 0], d[:, 1])
    sel = (r >= min_dist_m) & (r <= max_dist_m) & (gps_t >= odo_t[0])
    # stop at the first time the vehicle is farther than max_dist_m
    far = np.flatnonzero(r > max_dist_m)
    if len(far):
        sel &= np.arange(len(r)) < far[0]
    if not np.any(sel):
        return 0.0
    g = gps_xy[sel] - np.asarray(start_xy, float)
    dd = d[sel]
    num = np.sum(dd[:, 0] * g[:, 1] - dd[:, 1] * g[:, 0])
    den = np.sum(dd[:, 0] * g[:, 0] + dd[:, 1] * g[:, 1])
    return float(np.arctan2(num, den))
