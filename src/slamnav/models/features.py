"""Point features from a 2-D laser scan (contract C3): segmentation + circle fit.

Works on simulated scans and on real ones (ACFR car park: 361 beams, 0.5°, 81.9 m = no
return, reflectors by intensity). Steps, all vectorised over beams and clusters:

1. valid beams: finite, within [min_range, max_range), and in ``mask``;
2. clusters: runs of valid beams whose consecutive points are closer than
   ``cluster_jump_m``;
3. reflectors (with ``intensity``): runs of reflective beams within
   ``reflector_max_range_m``; circles: clusters of non-reflective beams, at least
   ``min_cluster_beams`` wide, with no closer neighbour (not partly hidden), not at
   the scan edge and not cut short by the range limit. A pole closer than ``cluster_jump_m`` to what stands behind it merges
   with it and is lost;
4. fit each as a circle whose centre lies on the cluster's mid bearing: the radius is
   given (``radius_m``, ``feature_radius_m``; reflectors: ``reflector_radius_m``) or
   estimated from the angular width, and the centre distance d solves, in least
   squares, r_i = d·(cos δ_i − sqrt(sin²ψ − sin²δ_i)) with sin ψ = ρ/d;
5. drop circles wider than ``max_feature_diameter_m`` (walls) or whose range profile
   misses the circle by more than ``max_fit_rms_m`` (flat pieces of wall).
"""

from __future__ import annotations

import numpy as np

from ..config.sensor import LaserSettings

__all__ = ["extract_point_features", "segment_scan"]


def segment_scan(angles, ranges, valid, jump_m: float) -> np.ndarray:
    """Cluster label of each beam (−1 for invalid beams), labels 0..c−1 in beam order.

    Parameters
    ----------
    angles, ranges : ndarray, shape (B,)
        rad, m.
    valid : ndarray, shape (B,), bool
    jump_m : float
        Consecutive valid beams whose points are further apart start a new cluster.

    Returns
    -------
    ndarray, shape (B,), int
    """
    a = np.asarray(angles, float)
    r = np.where(valid, np.asarray(ranges, float), 0.0)
    x, y = r * np.cos(a), r * np.sin(a)
    gap = np.hypot(np.diff(x), np.diff(y))
    link = valid[1:] & valid[:-1] & (gap <= jump_m)
    start = valid.copy()
    start[1:] &= ~link
    label = np.cumsum(start) - 1
    return np.where(valid, label, -1)


def _fit(a, r, lab, n_cl, res, radius):
    """Centre distance, bearing and radius of each cluster (vectorised over clusters)."""
    idx = np.arange(len(a))
    first = np.full(n_cl, len(a))
    np.minimum.at(first, lab, idx)
    last = np.full(n_cl, -1)
    np.maximum.at(last, lab, idx)
    beta = 0.5 * (a[first] + a[last])
    psi = np.clip(0.5 * (a[last] - a[first] + res), 1e-9, 0.5 * np.pi - 1e-6)
    delta = a - beta[lab]
    sd2 = np.sin(delta) ** 2
    d = None
    for _ in range(4 if radius is not None else 1):
        k = np.cos(delta) - np.sqrt(np.maximum(np.sin(psi[lab]) ** 2 - sd2, 0.0))
        d = np.bincount(lab, r * k, n_cl) / np.maximum(np.bincount(lab, k * k, n_cl), 1e-300)
        if radius is not None:
            psi = np.arcsin(np.clip(radius / np.maximum(d, 1e-9), 0.0, 1.0 - 1e-12))
    rho = np.full(n_cl, float(radius)) if radius is not None else d * np.sin(psi)
    k = np.cos(delta) - np.sqrt(np.maximum(np.sin(psi[lab]) ** 2 - sd2, 0.0))
    res2 = np.bincount(lab, (r - d[lab] * k) ** 2, n_cl) / np.maximum(np.bincount(lab, None, n_cl), 1)
    return d, beta, rho, first, last, np.sqrt(res2)


def extract_point_features(angles, ranges, laser: LaserSettings, intensity=None, mask=None,
                           radius_m: float | None = None, return_details: bool = False):
    """Range-bearing point features (pole / trunk centres, reflectors) in one scan.

    Parameters
    ----------
    angles : ndarray, shape (B,)
        Beam bearings in the sensor frame, rad, increasing.
    ranges : ndarray, shape (B,)
        m; non-finite or >= the maximum range means no return.
    laser : LaserSettings
        Range limits and the extractor's parameters.
    intensity : ndarray, shape (B,), optional
        Per-beam intensity; beams above ``laser.intensity_threshold`` are reflective.
    mask : ndarray, shape (B,), bool, optional
        Beams to use (False = ignore, e.g. the car's own body).
    radius_m : float, optional
        Known radius of every circle feature, m (overrides ``laser.feature_radius_m``).
    return_details : bool
        Also return a dict of per-feature arrays: ``radius`` (k,), ``n_beams`` (k,),
        ``first``/``last`` beam (k,), ``reflector`` (k,) bool.

    Returns
    -------
    z : ndarray, shape (k, 2)
        (range to the centre m, bearing rad) in beam order.
    details : dict, only with ``return_details``
    """
    a = np.asarray(angles, float).reshape(-1)
    r = np.asarray(ranges, float).reshape(-1)
    if a.shape != r.shape:
        raise ValueError("angles and ranges need the same shape")
    B = len(a)
    valid = np.isfinite(r) & (r >= laser.min_range_m) & (r < laser.range_max_m)
    if mask is not None:
        valid &= np.asarray(mask, bool).reshape(-1)
    res = float(np.median(np.abs(np.diff(a)))) if B > 1 else laser.resolution_rad
    refl = np.zeros(B, bool)
    if intensity is not None and laser.feature_kind in ("both", "reflectors"):
        refl = valid & (np.asarray(intensity, float).reshape(-1) > laser.intensity_threshold) \
            & (r < laser.reflector_max_range_m)
    out_z, out = [], {"radius": [], "n_beams": [], "first": [], "last": [], "reflector": []}

    def emit(d, beta, rho, first, last, is_refl):
        out_z.append(np.column_stack([d, beta]))
        out["radius"].append(rho)
        out["n_beams"].append(last - first + 1)
        out["first"].append(first)
        out["last"].append(last)
        out["reflector"].append(np.full(len(d), is_refl))

    if np.any(refl):
        lab = segment_scan(a, r, refl, laser.cluster_jump_m)
        n_cl = int(lab.max()) + 1
        keep = lab >= 0
        rad = laser.reflector_radius_m if laser.reflector_radius_m > 0 else None
        d, beta, rho, first, last, _ = _fit(a[keep], r[keep], lab[keep], n_cl, res, rad)
        if rad is None:  # a reflector of unknown size: its centroid
            d = np.bincount(lab[keep], r[keep], n_cl) / np.bincount(lab[keep], None, n_cl)
            rho = np.zeros(n_cl)
        idx = np.flatnonzero(keep)
        emit(d, beta, rho, idx[first], idx[last], True)

    if laser.feature_kind in ("both", "circles"):
        # reflective beams are not part of a circle: they split clusters
        lab = segment_scan(a, r, valid & ~refl, laser.cluster_jump_m)
        n_cl = int(lab.max()) + 1 if B else 0
        if n_cl:
            keep = lab >= 0
            d, beta, rho, first, last, rms = _fit(a[keep], r[keep], lab[keep], n_cl, res,
                                             radius_m if radius_m is not None
                                             else laser.feature_radius_m)
            idx = np.flatnonzero(keep)
            first, last = idx[first], idx[last]
            n_b = last - first + 1
            rmin = np.full(n_cl, np.inf)
            np.minimum.at(rmin, lab[keep], r[keep])
            ok = (n_b >= laser.min_cluster_beams) & (rms <= laser.max_fit_rms_m) \
                & (2.0 * rho <= laser.max_feature_diameter_m) & (d > 0)
            if laser.reject_occluded:
                rr = np.where(valid, r, 0.0)
                px, py = rr * np.cos(a), rr * np.sin(a)
                full_circle = laser.fov_rad >= 2 * np.pi - 1e-9
                for side, nb in ((first, first - 1), (last, last + 1)):
                    inside = (nb >= 0) & (nb < B)
                    nbc = np.clip(nb, 0, B - 1)
                    # a valid neighbour closer than the cluster hides part of it; a masked
                    # neighbour might too
                    hidden = inside & ((valid[nbc] & (r[nbc] < rmin)) |
                                       (~valid[nbc] & np.isfinite(r[nbc]) &
                                        (r[nbc] < laser.min_range_m)) |
                                       (refl[nbc] & (np.hypot(px[nbc] - px[side], py[nbc] - py[side])
                                                     <= laser.cluster_jump_m)))
                    # (the last term: a piece of surface cut off by a reflector)
                    # no return next to an edge near the range limit: the pole's flank
                    # may lie beyond it, so the cluster is cut short
                    far = ~np.isfinite(r[nbc]) | (r[nbc] >= laser.range_max_m)
                    hidden |= inside & far & (r[side] + 0.5 * laser.max_feature_diameter_m
                                              >= laser.range_max_m)
                    if mask is not None:
                        hidden |= inside & ~np.asarray(mask, bool)[nbc]
                    if not full_circle:
                        hidden |= ~inside
                    ok &= ~hidden
            emit(d[ok], beta[ok], rho[ok], first[ok], last[ok], False)

    if out_z:
        z = np.vstack(out_z)
        det = {k: np.concatenate(v) for k, v in out.items()}
        order = np.argsort(det["first"], kind="stable")
        z = z[order]
        det = {k: v[order] for k, v in det.items()}
    else:
        z = np.zeros((0, 2))
        det = {"radius": np.zeros(0), "n_beams": np.zeros(0, int), "first": np.zeros(0, int),
               "last": np.zeros(0, int), "reflector": np.zeros(0, bool)}
    return (z, det) if return_details else z
