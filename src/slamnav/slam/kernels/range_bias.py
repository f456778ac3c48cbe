"""Kernels for range-calibration states: a bias b and a scale error s of the ranges.

The measurement model is z = ((1 + s)·|m − s_xy| + b, atan2(m − s_xy) − s_θ): the
range sensor reads every distance 1 + s times too long plus b (a camera whose range
comes from an object's apparent size, f·H/h, reads a focal length or an object size
that is off as a scale; a laser's zero offset, or a sensor mounted ahead of the
frame the truth is of, as a bias). Each is one more state, kept **last** (from index
``jb`` = 3 + 2n: b first when it is estimated, then s), so the landmark slots keep
their layout and every kernel that does not care about them (flush, mirror,
symmetrise, downdate) runs on the active block unchanged. The range row of H is
(1 + s) times the distance's and gains the columns ∂z_r/∂b = 1, ∂z_r/∂s = distance.

``cal`` = (jb, has_b, has_s) names the states. These functions wrap a backend's
kernels (:class:`slamnav.slam.kernels.Backend`): the backend computes the distance's
prediction and S, and the calibration's terms are added in numpy. Same storage
convention: only the upper triangle of P (plus the robot block) is read.
"""

from __future__ import annotations

import numpy as np

from ...geometry import wrap_angle as _wrap
from ...models.range_bearing import h, h_jac
from .numpy_backend import _s_of_pht, _stacked_h, cols_of, gather_upper, joint_cov_of

__all__ = ["predict_obs_rb", "gate_all_rb", "correct_prep_rb", "fused_update_rb",
           "joint_cov_rb", "stacked_h_rb", "measurement_rb", "measurement_cal",
           "cal_cols", "cal_coeffs", "distance_of"]


def measurement_rb(pose, m, b, off=(0.0, 0.0, 0.0)):
    """z = h(x_r, m) + (b, 0) and its Jacobians, explicit (for tests and the docs):
    :func:`slamnav.models.range_bearing.h` / ``h_jac`` with ∂z/∂b = (1, 0).

    Parameters
    ----------
    pose : (3,) robot pose; m : (2,) landmark; b : float range bias, m;
    off : (3,) sensor pose in the robot frame.

    Returns
    -------
    z : (2,) (range m, bearing rad); Hx : (2, 3); Hm : (2, 2); Hb : (2,)
    """
    z, Hx, Hm, Hc = measurement_cal(pose, m, b, 0.0, off)
    return z, Hx, Hm, Hc[:, 0]


def measurement_cal(pose, m, b, s, off=(0.0, 0.0, 0.0)):
    """z = ((1 + s)·d + b, bearing) and its Jacobians, explicit (tests, docs).

    Returns
    -------
    z : (2,); Hx : (2, 3); Hm : (2, 2); Hc : (2, 2) columns ∂z/∂b = (1, 0) and
    ∂z/∂s = (d, 0), d the distance.
    """
    pose, m, off = np.asarray(pose, float), np.asarray(m, float), np.asarray(off, float)
    z = h(pose, m, off)
    d = float(z[0])
    z[0] = (1.0 + s) * d + b
    Hx, Hm = h_jac(pose, m, off)
    Hx, Hm = Hx.copy(), Hm.copy()
    Hx[0] *= 1.0 + s
    Hm[0] *= 1.0 + s
    return z, Hx, Hm, np.array([[1.0, d], [0.0, 0.0]])


def cal_cols(cal) -> np.ndarray:
    """Indices of the calibration states, ascending."""
    jb, hb, hs = cal
    return jb + np.arange(int(hb) + int(hs))


def _bs(x, cal):
    jb, hb, hs = cal
    b = float(x[jb]) if hb else 0.0
    s = float(x[jb + int(hb)]) if hs else 0.0
    return b, s


def distance_of(x, cal, zr):
    """The distance of a range ``zr`` (scalar or array) with the calibration taken
    out, (zr − b)/(1 + s)."""
    b, s = _bs(x, cal)
    return (np.asarray(zr, float) - b) / (1.0 + s)


def _coeffs(d, hb, hs):
    """(m, nc) columns ∂z_r/∂b = 1, ∂z_r/∂s = d for distances ``d`` (m,)."""
    return np.column_stack(([np.ones_like(d)] if hb else []) + ([d] if hs else [])) \
        if (hb or hs) else np.zeros((d.size, 0))


def cal_coeffs(x, cal, zr_pred):
    """∂z_r/∂(calibration) per landmark, shape (m, nc): 1 for b, the predicted
    distance for s (from the predicted ranges ``zr_pred``, calibration included)."""
    jb, hb, hs = cal
    zr_pred = np.asarray(zr_pred, float).reshape(-1)
    return _coeffs(distance_of(x, cal, zr_pred) if hs else zr_pred, hb, hs)


def _cross_terms(P, idx, Hx, Hm, col):
    """H_(x,m) P[:, col] per landmark, shape (m, 2) (upper triangle: col is after
    every landmark)."""
    j = 3 + 2 * idx
    c = Hx @ P[:3, col]
    c += Hm[:, :, 0] * P[j, col][:, None] + Hm[:, :, 1] * P[j + 1, col][:, None]
    return c


def predict_obs_rb(kb, x, P, idx, R, sp, xl, cal):
    """``kb.predict_obs`` with the calibration: the range row of H_x and H_m times
    (1 + s), zp_r = (1 + s)·d + b and S = T (S_d − R) T + R plus the terms of the
    calibration columns (T = diag(1 + s, 1), S_d the distance's)."""
    zp, S, Hx, Hm = kb.predict_obs(x, P, idx, R, sp, xl)
    if not idx.size:
        return zp, S, Hx, Hm
    jb, hb, hs = cal
    b, s = _bs(x, cal)
    d = zp[:, 0].copy()
    if hs:
        k = 1.0 + s
        S[:, 0, 0] = k * k * (S[:, 0, 0] - R[0, 0]) + R[0, 0]
        S[:, 0, 1] = k * (S[:, 0, 1] - R[0, 1]) + R[0, 1]
        S[:, 1, 0] = k * (S[:, 1, 0] - R[1, 0]) + R[1, 0]
        Hx[:, 0, :] *= k
        Hm[:, 0, :] *= k
        zp[:, 0] = k * d
    cols = cal_cols(cal)
    hc = _coeffs(d, hb, hs)
    # the increments summed first, then added: with the bias alone this is the
    # rounding the bias state always had
    i00, i01 = np.zeros(len(d)), np.zeros(len(d))
    for q, col in enumerate(cols):
        c = _cross_terms(P, idx, Hx, Hm, col)
        i00 += 2.0 * hc[:, q] * c[:, 0]
        i01 += hc[:, q] * c[:, 1]
    Pcc = P[np.ix_(cols, cols)]
    Pcc = np.triu(Pcc) + np.triu(Pcc, 1).T
    S[:, 0, 0] += i00 + np.einsum("mi,ij,mj->m", hc, Pcc, hc)
    S[:, 0, 1] += i01
    S[:, 1, 0] += i01
    zp[:, 0] += b
    return zp, S, Hx, Hm


def gate_all_rb(kb, x, P, n, R, sp, z, xl, cal):
    """:func:`predict_obs_rb` of all n landmarks and the (k, n) Mahalanobis matrix."""
    zp, S, Hx, Hm = predict_obs_rb(kb, x, P, np.arange(n), R, sp, xl, cal)
    return zp, S, Hx, Hm, kb.mahal_matrix(z, zp, S)


def stacked_h_rb(Hx, Hm, hc):
    """H on its nonzero columns (robot, each landmark, then the calibration states),
    (2k, 3 + 2k + nc); ``hc`` (k, nc) from :func:`cal_coeffs`."""
    k = Hx.shape[0]
    hc = np.asarray(hc, float).reshape(k, -1)
    nc = hc.shape[1]
    Hs = np.zeros((2 * k, 3 + 2 * k + nc))
    Hs[:, :3 + 2 * k] = _stacked_h(Hx, Hm)
    Hs[0::2, 3 + 2 * k:] = hc
    return Hs


def correct_prep_rb(P, N, slots, Hx, Hm, R, cal, hc, upper=True):
    """P Hᵀ (N, 2k) and S = H P Hᵀ + R (2k, 2k) with the calibration columns (H_x,
    H_m from :func:`predict_obs_rb`, ``hc`` from :func:`cal_coeffs`).

    ``upper``: read P's upper triangle only (the filter's storage); else P is full.
    """
    cols = np.append(cols_of(slots), cal_cols(cal))
    Hs = stacked_h_rb(Hx, Hm, hc)
    PHt = (gather_upper(P, N, cols) if upper else P[cols, :N]).T @ Hs.T
    return PHt, _s_of_pht(Hs, PHt, cols, R)


def fused_update_rb(kb, x, P, N, slots, z, R, sp, xl, cal):
    """One stacked EKF update of landmarks ``slots`` with the calibration (upper
    storage); returns the individual NIS. ``LinAlgError`` before anything is written
    when S or the gain is unusable (as the plain kernels)."""
    zp, S1, Hx, Hm = predict_obs_rb(kb, x, P, slots, R, sp, xl, cal)
    d2 = np.diagonal(kb.mahal_matrix(z, zp, S1)).copy()
    nu = (z - zp).ravel()
    nu[1::2] = _wrap(nu[1::2])
    PHt, S = correct_prep_rb(P, N, slots, np.ascontiguousarray(Hx),
                             np.ascontiguousarray(Hm), R, cal, cal_coeffs(x, cal, zp[:, 0]))
    WT, y = kb.gain_factor(np.ascontiguousarray(PHt), S, nu)
    x[:N] += WT.T @ y
    x[2] = _wrap(x[2])
    kb.sub_outer_upper(P, N, np.ascontiguousarray(WT))
    return d2


def joint_cov_rb(P, cand, Hx, Hm, cal, hc):
    """C = H P Hᵀ (2c, 2c) of landmarks ``cand`` (ascending) with the calibration."""
    cols = np.append(cols_of(np.asarray(cand, np.int64)), cal_cols(cal))
    return joint_cov_of(P, cols, stacked_h_rb(Hx, Hm, hc))
