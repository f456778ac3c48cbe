"""The numpy kernel backend: vectorised, no compile step, always available.

The same numbers as :mod:`.numba_backend` (to rounding; the parity tests hold every
pair to 1e-12 or better). Functions take the preallocated buffers of
:class:`slamnav.slam.EkfSlam`: x (cap,), P (cap, cap) with only the upper triangle
(plus the robot block P[:3, :3]) kept exact; see :mod:`slamnav.slam.kernels`.
"""

from __future__ import annotations

import numpy as np

from ...geometry import wrap_angle as _wrap

__all__ = ["FEJ_MIN_RANGE2", "sensor_params", "sub_outer_numpy", "predict_obs_numpy",
           "mahal_matrix_numpy", "correct_prep_numpy", "gain_factor_numpy",
           "sub_outer_upper_numpy", "correct_prep_upper_numpy", "fused_update_upper_numpy",
           "mirror_upper_numpy", "flush_cross_numpy", "gate_all_numpy", "symmetrize_numpy",
           "joint_cov_numpy", "cols_of", "gather_upper", "joint_cov_of"]

def sub_outer_numpy(P, n, WT):
    """Reference/fallback: ``P[:n, :n] -= WT.T @ WT`` with numpy.

    Parameters
    ----------
    P : ndarray, shape (cap, cap)
        Covariance buffer, modified in place.
    n : int
        Size of the active block.
    WT : ndarray, shape (m, n)
        Rank-m factor.
    """
    W = WT.T
    P[:n, :n] -= W @ W.T


#: FEJ linearises a landmark at its first estimate only while that lies at least
#: √FEJ_MIN_RANGE2 = 1 % of the current range from the sensor (the Jacobian's size
#: then at most 100× the one at the current estimate); closer, at the current
#: estimate. Only the singularity is cut: 10 % already moved MRCLAM robot 5's heading
#: NEES from 1.2 to 3.3 (tests/test_datasets_quality.py)
FEJ_MIN_RANGE2 = 1e-4


def predict_obs_numpy(x, P, idx, R, sp, xl=None):
    """Predicted measurements and innovation covariances of landmarks ``idx``.

    Parameters
    ----------
    x : ndarray, shape (cap,)
        State buffer (robot pose first).
    P : ndarray, shape (cap, cap)
        Covariance buffer.
    idx : ndarray, shape (m,) int
        Landmark slots.
    R : ndarray, shape (2, 2)
    sp : ndarray, shape (5,)
        Sensor world pose and d(sensor xy)/dθ: (sx, sy, sθ, dsx, dsy).
    xl : ndarray, shape (cap,), optional
        Landmark positions the Jacobians are taken at (first estimates, for FEJ);
        default ``x``. The predicted measurements always use ``x``.

    Returns
    -------
    zp : (m, 2), S : (m, 2, 2), Hx : (m, 2, 3), Hm : (m, 2, 2)

    Notes
    -----
    H = [A(−I₂) | e | A] with A = H_m and e = ∂z/∂θ; with Σ = Cov(m − r_xy) and
    c = Cov(m − r_xy, θ): S = AΣAᵀ + A c eᵀ + e cᵀAᵀ + e eᵀ P_θθ + R — O(1) per landmark.
    """
    m = idx.size
    sx, sy, sth, dsx, dsy = (float(v) for v in sp)
    j = 3 + 2 * idx
    dx = x[j] - sx
    dy = x[j + 1] - sy
    q = dx * dx + dy * dy
    d = np.sqrt(q)
    zp = np.empty((m, 2))
    zp[:, 0] = d
    zp[:, 1] = _wrap(np.arctan2(dy, dx) - sth)
    if xl is not None and xl is not x:
        # FEJ, but only where the first estimate is not on top of the sensor: else the Jacobian there can be unbounded (the robot's
        # estimate on top of a stale first estimate gave 1/d → inf, issue 13)
        fx, fy = xl[j] - sx, xl[j + 1] - sy
        near = fx * fx + fy * fy < FEJ_MIN_RANGE2 * q
        dx = np.where(near, dx, fx)
        dy = np.where(near, dy, fy)
        q = dx * dx + dy * dy
        d = np.sqrt(q)
    a00, a01, a10, a11 = dx / d, dy / d, -dy / q, dx / q
    Hm = np.empty((m, 2, 2))
    Hm[:, 0, 0], Hm[:, 0, 1], Hm[:, 1, 0], Hm[:, 1, 1] = a00, a01, a10, a11
    e0 = -(dx * dsx + dy * dsy) / d
    e1 = (dy * dsx - dx * dsy) / q - 1.0
    Hx = np.empty((m, 2, 3))
    Hx[:, :, :2] = -Hm
    Hx[:, 0, 2] = e0
    Hx[:, 1, 2] = e1
    Pf = P.ravel()
    cap = P.shape[1]
    jj = j * cap + j
    s00 = Pf[jj] - 2.0 * Pf[j] + P[0, 0]
    s11 = Pf[jj + cap + 1] - 2.0 * Pf[cap + j + 1] + P[1, 1]
    s01 = Pf[jj + 1] - Pf[j + 1] - Pf[cap + j] + P[0, 1]
    c0 = Pf[2 * cap + j] - P[0, 2]
    c1 = Pf[2 * cap + j + 1] - P[1, 2]
    t00 = a00 * s00 + a01 * s01
    t01 = a00 * s01 + a01 * s11
    t10 = a10 * s00 + a11 * s01
    t11 = a10 * s01 + a11 * s11
    g0 = a00 * c0 + a01 * c1
    g1 = a10 * c0 + a11 * c1
    ptt = P[2, 2]
    S = np.empty((m, 2, 2))
    S[:, 0, 0] = t00 * a00 + t01 * a01 + 2.0 * g0 * e0 + e0 * e0 * ptt + R[0, 0]
    S[:, 1, 1] = t10 * a10 + t11 * a11 + 2.0 * g1 * e1 + e1 * e1 * ptt + R[1, 1]
    S[:, 0, 1] = t00 * a10 + t01 * a11 + g0 * e1 + e0 * g1 + e0 * e1 * ptt + R[0, 1]
    S[:, 1, 0] = S[:, 0, 1]
    return zp, S, Hx, Hm


def mahal_matrix_numpy(z, zp, S):
    """d²[i, j] = νᵀ S_j⁻¹ ν with ν = z_i − zp_j (bearing wrapped): shape (k, n)."""
    nu0 = z[:, None, 0] - zp[None, :, 0]
    nu1 = _wrap(z[:, None, 1] - zp[None, :, 1])
    det = S[:, 0, 0] * S[:, 1, 1] - S[:, 0, 1] * S[:, 1, 0]
    return (nu0 * nu0 * S[:, 1, 1] - 2.0 * nu0 * nu1 * S[:, 0, 1]
            + nu1 * nu1 * S[:, 0, 0]) / det


def correct_prep_numpy(P, N, slots, Hx, Hm, R):
    """P Hᵀ (N, 2k) and S = H P Hᵀ + R (2k, 2k) for observations of landmarks ``slots``.

    H has five nonzero columns per observation (robot and its landmark), so P Hᵀ is
    read from those columns only.
    """
    cols = cols_of(slots)
    Hs = _stacked_h(Hx, Hm)
    PHt = P[:N, cols] @ Hs.T
    return PHt, _s_of_pht(Hs, PHt, cols, R)


def _stacked_h(Hx, Hm):
    """H restricted to its nonzero columns (robot, then each landmark), (2k, 3 + 2k)."""
    k = Hx.shape[0]
    Hs = np.zeros((2 * k, 3 + 2 * k))
    Hs[:, :3] = Hx.reshape(2 * k, 3)
    q = np.arange(k)
    r0, c0 = 2 * q, 3 + 2 * q
    Hs[r0, c0] = Hm[:, 0, 0]
    Hs[r0, c0 + 1] = Hm[:, 0, 1]
    Hs[r0 + 1, c0] = Hm[:, 1, 0]
    Hs[r0 + 1, c0 + 1] = Hm[:, 1, 1]
    return Hs


def _s_of_pht(Hs, PHt, cols, R):
    """S = H (P Hᵀ) + R, exactly symmetric, (2k, 2k)."""
    S = Hs @ PHt[cols]
    S = 0.5 * (S + S.T)
    r0 = 2 * np.arange(Hs.shape[0] // 2)
    S[r0, r0] += R[0, 0]
    S[r0 + 1, r0 + 1] += R[1, 1]
    S[r0, r0 + 1] += R[0, 1]
    S[r0 + 1, r0] += R[1, 0]
    return S


def gain_factor_numpy(PHt, S, nu):
    """With S = L Lᵀ: WT = L⁻¹ (P Hᵀ)ᵀ (2k, N) and y = L⁻¹ ν (2k,).

    Then x += WTᵀ y and P -= WTᵀ WT is the EKF update. Raises ``LinAlgError`` when S
    is not positive definite.
    """
    if not np.isfinite(S).all():        # LAPACK's potrf need not flag NaN
        raise np.linalg.LinAlgError("innovation covariance is not finite")
    Linv = np.linalg.inv(np.linalg.cholesky(S))
    WT, y = np.ascontiguousarray(Linv @ PHt.T), Linv @ nu
    if not (np.isfinite(WT).all() and np.isfinite(y).all()):
        raise np.linalg.LinAlgError("gain is not finite")
    return WT, y


def sensor_params(x, off):
    """Sensor world pose and d(sensor xy)/dθ, (sx, sy, sθ, dsx, dsy), shape (5,)."""
    c, s = np.cos(x[2]), np.sin(x[2])
    ox, oy, oth = off[0], off[1], off[2]
    return np.array([x[0] + c * ox - s * oy, x[1] + s * ox + c * oy, x[2] + oth,
                     -s * ox - c * oy, c * ox - s * oy])


def cols_of(slots):
    cols = np.empty(3 + 2 * slots.size, dtype=np.int64)
    cols[:3] = (0, 1, 2)
    cols[3::2] = 3 + 2 * slots
    cols[4::2] = 4 + 2 * slots
    return cols


def sub_outer_upper_numpy(P, n, WT):
    """Fallback of :func:`sub_outer_upper`: the full ``P[:n, :n] -= WT.T @ WT``.

    Its upper triangle is what the upper-storage filter reads; the robot block is
    mirrored so that P[:3, :3] stays full.
    """
    sub_outer_numpy(P, n, WT)
    _mirror3(P, n)


def _mirror3(P, n):
    for i in range(1, min(3, n)):
        for j in range(i):
            P[i, j] = P[j, i]


def correct_prep_upper_numpy(P, N, slots, Hx, Hm, R):
    """:func:`correct_prep_numpy` reading only the upper triangle of P (i ≤ j).

    Entry (i, c) of P for the five columns c of each observation is taken from row c
    where i ≥ c and from column c above the diagonal.
    """
    cols = cols_of(slots)
    Hs = _stacked_h(Hx, Hm)
    PHt = gather_upper(P, N, cols).T @ Hs.T
    return PHt, _s_of_pht(Hs, PHt, cols, R)


def gather_upper(P, N, cols):
    """Rows ``cols`` of P[:, :N] from the upper triangle only, shape (len(cols), N):
    entry (c, i) is read from row c where i ≥ c and from column c above the diagonal."""
    rows = P[cols, :N]                                   # P[c, i], valid for i >= c
    above = P[:N, cols].T                                # P[i, c], valid for i <= c
    return np.where(np.arange(N)[None, :] >= cols[:, None], rows, above)


def fused_update_upper_numpy(x, P, N, slots, z, R, off, xl=None):
    """:func:`fused_update_numpy` for upper-triangle storage of P.

    Reads P only where i ≤ j (and the full robot block P[:3, :3]), and leaves the
    upper triangle and the robot block exact; the rest of the lower triangle is not
    maintained (mirror with :func:`mirror_upper` before reading it).
    """
    zp, S1, Hx, Hm = predict_obs_numpy(x, P, slots, R, sensor_params(x, off), xl)
    d2 = np.diagonal(mahal_matrix_numpy(z, zp, S1)).copy()
    nu = (z - zp).ravel()
    nu[1::2] = _wrap(nu[1::2])
    PHt, S = correct_prep_upper_numpy(P, N, slots, Hx, Hm, R)
    WT, y = gain_factor_numpy(PHt, S, nu)
    x[:N] += WT.T @ y
    x[2] = _wrap(x[2])
    sub_outer_upper_numpy(P, N, WT)
    return d2


def rank2_upper_numpy(P, n, u, w):
    """``P[:n, :n] += u wᵀ + w uᵀ`` (symmetric rank 2; the invariant EKF's transport).
    Written in full here; the upper triangle and the robot block are what is read."""
    B = P[:n, :n]
    B += np.outer(u, w)
    B += np.outer(w, u)


def mirror_upper_numpy(P, n):
    """Copy the upper triangle of ``P[:n, :n]`` onto the lower one, in place."""
    B = P[:n, :n]
    il = np.tril_indices(n, -1)
    B[il] = B.T[il]


def flush_cross_numpy(P, N, a, b):
    """Rows 0, 1 of the cross block: P[0, 3:N] += a P[2, 3:N], P[1, 3:N] += b P[2, 3:N]
    (the deferred prediction Jacobian, upper triangle only)."""
    P[0, 3:N] += a * P[2, 3:N]
    P[1, 3:N] += b * P[2, 3:N]


def gate_all_numpy(x, P, n, R, off, z, xl=None):
    """Predicted z, S, H_x, H_m of all n landmarks and the (k, n) Mahalanobis matrix
    of observations ``z`` (k, 2) against them, in one call."""
    zp, S, Hx, Hm = predict_obs_numpy(x, P, np.arange(n), R, sensor_params(x, off), xl)
    return zp, S, Hx, Hm, mahal_matrix_numpy(z, zp, S)


def symmetrize_numpy(P, n):
    """Make ``P[:n, :n]`` exactly symmetric in place (mean of P and Pᵀ)."""
    B = P[:n, :n]
    B += B.T.copy()
    B *= 0.5


def joint_cov_numpy(P, cand, Hx, Hm):
    """C = H P Hᵀ (2c, 2c) of the predicted measurements of landmarks ``cand`` (c,),
    ascending, reading the upper triangle of P; Hx (c, 2, 3), Hm (c, 2, 2)."""
    cols = np.concatenate([[0, 1, 2], (3 + 2 * cand[:, None] + np.arange(2)).ravel()])
    return joint_cov_of(P, cols, _stacked_h(Hx, Hm))


def joint_cov_of(P, cols, H):
    """H P Hᵀ, exactly symmetric, for H on the ascending columns ``cols`` of P (read
    from the upper triangle)."""
    Psub = P[np.ix_(cols, cols)]
    Psub = np.triu(Psub) + np.triu(Psub, 1).T       # cols ascending: upper is exact
    C = H @ Psub @ H.T
    return 0.5 * (C + C.T)
