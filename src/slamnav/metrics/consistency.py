"""Consistency: NEES of the pose and of the map, NIS, and their χ² acceptance bands.

A filter is consistent when its errors match its covariance: then NEES ~ χ²(d) and
NIS ~ χ²(dim z); the mean over N independent runs times N is χ²(N d).
"""

from __future__ import annotations

import numpy as np

from ..geometry import wrap_angle
from .trajectory import interpolate_poses

__all__ = ["mahalanobis2", "pose_nees", "invariant_pose_nees", "map_nees", "nis",
           "chi2_band", "chi2_interval"]


def mahalanobis2(e, covs):
    """eᵢᵀ Cᵢ⁻¹ eᵢ for every row: the quadratic form behind NEES and NIS.

    Parameters
    ----------
    e : ndarray, shape (m, d)
    covs : ndarray, shape (m, d, d)
        A row whose matrix is singular or not finite (a filter that diverged) gives
        NaN, not an error: a score of a valid run never ends in a traceback.

    Returns
    -------
    ndarray, shape (m,)
    """
    e = np.asarray(e, float)
    covs = np.asarray(covs, float)
    try:
        with np.errstate(all="ignore"):
            return np.einsum("ij,ij->i", e, np.linalg.solve(covs, e[..., None])[..., 0])
    except np.linalg.LinAlgError:
        out = np.full(e.shape[0], np.nan)
        for i in range(e.shape[0]):
            try:
                with np.errstate(all="ignore"):
                    out[i] = e[i] @ np.linalg.solve(covs[i], e[i])
            except np.linalg.LinAlgError:
                pass
        return out


def pose_nees(t_est, poses_est, covs_est, t_ref, poses_ref, min_det: float = 1e-30):
    """NEES eᵀ P⁻¹ e of the pose at each estimate time (heading error wrapped).

    Parameters
    ----------
    t_est : ndarray, shape (T,)
    poses_est : ndarray, shape (T, 3)
    covs_est : ndarray, shape (T, 3, 3)
    t_ref, poses_ref : ndarray, shapes (R,), (R, 3)
        Ground truth, interpolated at ``t_est``.
    min_det : float
        Rows whose covariance determinant is below this (e.g. the exact start pose)
        are left out.

    Returns
    -------
    t : ndarray, shape (m,)
    nees : ndarray, shape (m,)
        χ²(3) under a consistent filter.
    """
    t_est = np.asarray(t_est, float)
    poses_est = np.asarray(poses_est, float).reshape(-1, 3)
    covs = np.asarray(covs_est, float).reshape(-1, 3, 3)
    t_ref = np.asarray(t_ref, float)
    ok = (t_est >= t_ref[0] - 1e-9) & (t_est <= t_ref[-1] + 1e-9)
    ok &= np.linalg.det(covs) > min_det
    ref = interpolate_poses(t_ref, poses_ref, t_est[ok])
    e = poses_est[ok] - ref
    e[:, 2] = wrap_angle(e[:, 2])
    return t_est[ok], mahalanobis2(e, covs[ok])


def invariant_pose_nees(poses_est, covs_est, poses_true):
    """Pose NEES in the right-invariant error's coordinates, one per row.

    The error is ξ = log(X X̂⁻¹) on SE(2) (true = exp(ξ) · estimate) and its
    covariance P_ξ = T⁻¹ P T⁻ᵀ, where δ = T ξ maps it to the x, y, θ error to first
    order (T = I plus the heading column (−ŷ, x̂)). That is where the invariant EKF's
    Gaussian lives (``SlamSettings.invariant``): for a heading uncertain by tens of
    degrees a consistent filter's x, y, θ NEES is bent upwards by the rotation, this
    one is not. For a small heading error the two agree.

    Parameters
    ----------
    poses_est : ndarray, shape (m, 3)
    covs_est : ndarray, shape (m, 3, 3)
        x, y, θ covariances (what the filters write).
    poses_true : ndarray, shape (m, 3)

    Returns
    -------
    ndarray, shape (m,)
        χ²(3) under a consistent filter; NaN for a singular covariance.
    """
    est = np.asarray(poses_est, float).reshape(-1, 3)
    covs = np.asarray(covs_est, float).reshape(-1, 3, 3)
    ref = np.asarray(poses_true, float).reshape(-1, 3)
    th = wrap_angle(ref[:, 2] - est[:, 2])
    c, s = np.cos(th), np.sin(th)
    small = np.abs(th) < 1e-9
    safe = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th * th / 6.0, s / safe)      # V(θ) = [[a, −b], [b, a]]
    b = np.where(small, 0.5 * th, (1.0 - c) / safe)
    # ρ = V⁻¹ (p − R(θ) p̂)
    qx = ref[:, 0] - (c * est[:, 0] - s * est[:, 1])
    qy = ref[:, 1] - (s * est[:, 0] + c * est[:, 1])
    det = a * a + b * b
    xi = np.column_stack([(a * qx + b * qy) / det, (a * qy - b * qx) / det, th])
    Tinv = np.repeat(np.eye(3)[None], len(est), axis=0)
    Tinv[:, 0, 2] = est[:, 1]                               # T⁻¹: minus the column
    Tinv[:, 1, 2] = -est[:, 0]
    Pxi = Tinv @ covs @ Tinv.transpose(0, 2, 1)
    return mahalanobis2(xi, Pxi)


def map_nees(means, covs, true_means):
    """NEES of landmark estimates.

    Parameters
    ----------
    means : ndarray, shape (n, 2)
    covs : ndarray, shape (n, 2, 2) or (2n, 2n)
        Per-landmark blocks (gives one χ²(2) value each) or the joint map covariance
        P_m (gives one χ²(2n) value).
    true_means : ndarray, shape (n, 2)
        Matched true positions, same order.

    Returns
    -------
    ndarray, shape (n,) or float
    """
    e = np.asarray(means, float).reshape(-1, 2) - np.asarray(true_means, float).reshape(-1, 2)
    covs = np.asarray(covs, float)
    if covs.ndim == 3:
        return mahalanobis2(e, covs)
    v = e.ravel()
    try:
        with np.errstate(all="ignore"):
            return float(v @ np.linalg.solve(covs, v))
    except np.linalg.LinAlgError:
        return float("nan")


def nis(nu, S, angle_index: int | None = 1):
    """Normalised innovation squared νᵀ S⁻¹ ν (not its square root).

    Parameters
    ----------
    nu : ndarray, shape (m, d) or (d,)
        Innovations; component ``angle_index`` is wrapped (None: no angle).
    S : ndarray, shape (m, d, d) or (d, d)

    Returns
    -------
    ndarray, shape (m,) or float
    """
    nu = np.array(nu, float)
    single = nu.ndim == 1
    nu = nu.reshape(-1, nu.shape[-1])
    S = np.asarray(S, float).reshape(-1, nu.shape[1], nu.shape[1])
    if angle_index is not None:
        nu[:, angle_index] = wrap_angle(nu[:, angle_index])
    out = mahalanobis2(nu, S)
    return float(out[0]) if single else out


def chi2_interval(dof: int, prob: float = 0.95):
    """Two-sided interval of χ²(dof) holding ``prob`` of the mass: (lo, hi)."""
    from ..stats import chi2_ppf
    a = (1.0 - prob) / 2.0
    return chi2_ppf(a, dof), chi2_ppf(1.0 - a, dof)


def chi2_band(dof: int, n_runs=1, prob: float = 0.95):
    """Acceptance band of the MEAN of ``n_runs`` independent χ²(dof) values.

    Parameters
    ----------
    dof : int
        Degrees of freedom of one value (3 for the pose NEES, 2 for the NIS).
    n_runs : int or ndarray of int
        How many values are averaged; entries < 1 give NaN.
    prob : float
        Two-sided probability.

    Returns
    -------
    (lo, hi) : floats, or ndarrays shaped like ``n_runs``
        ``chi2.ppf((1 -/+ prob)/2, dof*n) / n``.

    Examples
    --------
    >>> lo, hi = chi2_band(3, 50)
    >>> round(lo, 3), round(hi, 3)
    (2.36, 3.716)
    """
    from ..stats import chi2_ppf
    n = np.asarray(n_runs, float)
    a = (1.0 - prob) / 2.0
    with np.errstate(invalid="ignore", divide="ignore"):
        safe = np.where(n >= 1, n, np.nan)
        lo = chi2_ppf(a, dof * safe) / safe
        hi = chi2_ppf(1.0 - a, dof * safe) / safe
    if np.ndim(n_runs) == 0:
        return float(lo), float(hi)
    return lo, hi
