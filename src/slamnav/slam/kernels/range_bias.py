"""Kernels for a range-bias state b (self-calibration of a sensor's range offset).

The measurement model with the bias is z = (|m − s| + b, atan2(m − s) − s_θ): the
range sensor reads every distance b too long (a camera whose range comes from an
object's apparent size, a laser's zero offset). b is one more state, kept **last**
(index ``jb`` = 3 + 2n), so the landmark slots keep their layout and every kernel
that does not care about b (flush, mirror, symmetrise, downdate) runs on the
active block 0..jb unchanged. H gains one column, ∂z/∂b = (1, 0)ᵀ.

These functions wrap a backend's kernels (:class:`slamnav.slam.kernels.Backend`):
they add the bias terms in numpy, whichever backend computes the rest. Same storage
convention: only the upper triangle of P (plus the robot block) is read.
"""

from __future__ import annotations

import numpy as np

from ...geometry import wrap_angle as _wrap
from ...models.range_bearing import h, h_jac
from .numpy_backend import _s_of_pht, _stacked_h, cols_of, gather_upper, joint_cov_of

__all__ = ["predict_obs_rb", "gate_all_rb", "correct_prep_rb", "fused_update_rb",
           "joint_cov_rb", "stacked_h_rb", "measurement_rb"]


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
    pose, m, off = np.asarray(pose, float), np.asarray(m, float), np.asarray(off, float)
    z = h(pose, m, off)
    z[0] += b
    Hx, Hm = h_jac(pose, m, off)
    return z, Hx, Hm, np.array([1.0, 0.0])


def _bias_terms(P, idx, Hx, Hm, jb):
    """H_(x,m) P[:, jb] per landmark, shape (m, 2) (upper triangle: jb is last)."""
    j = 3 + 2 * idx
    c = Hx @ P[:3, jb]
    c += Hm[:, :, 0] * P[j, jb][:, None] + Hm[:, :, 1] * P[j + 1, jb][:, None]
    return c


def predict_obs_rb(kb, x, P, idx, R, sp, xl, jb):
    """``kb.predict_obs`` with the bias: zp_r += b, S += H p eᵀ + e pᵀHᵀ + P_bb e eᵀ
    (e = (1, 0), p = P[:, jb]); H_x and H_m unchanged, H_b = e."""
    zp, S, Hx, Hm = kb.predict_obs(x, P, idx, R, sp, xl)
    if idx.size:
        c = _bias_terms(P, idx, Hx, Hm, jb)
        S[:, 0, 0] += 2.0 * c[:, 0] + P[jb, jb]
        S[:, 0, 1] += c[:, 1]
        S[:, 1, 0] += c[:, 1]
        zp[:, 0] += x[jb]
    return zp, S, Hx, Hm


def gate_all_rb(kb, x, P, n, R, sp, z, xl, jb):
    """:func:`predict_obs_rb` of all n landmarks and the (k, n) Mahalanobis matrix."""
    zp, S, Hx, Hm = predict_obs_rb(kb, x, P, np.arange(n), R, sp, xl, jb)
    return zp, S, Hx, Hm, kb.mahal_matrix(z, zp, S)


def stacked_h_rb(Hx, Hm):
    """H on its nonzero columns (robot, each landmark, then b), (2k, 4 + 2k)."""
    k = Hx.shape[0]
    Hs = np.zeros((2 * k, 4 + 2 * k))
    Hs[:, :-1] = _stacked_h(Hx, Hm)
    Hs[0::2, -1] = 1.0
    return Hs


def _cols_rb(slots, jb):
    return np.append(cols_of(slots), jb)


def correct_prep_rb(P, N, slots, Hx, Hm, R, jb, upper=True):
    """P Hᵀ (N, 2k) and S = H P Hᵀ + R (2k, 2k) with the bias column.

    ``upper``: read P's upper triangle only (the filter's storage); else P is full.
    """
    cols = _cols_rb(slots, jb)
    Hs = stacked_h_rb(Hx, Hm)
    PHt = (gather_upper(P, N, cols) if upper else P[cols, :N]).T @ Hs.T
    return PHt, _s_of_pht(Hs, PHt, cols, R)


def fused_update_rb(kb, x, P, N, slots, z, R, sp, xl, jb):
    """One stacked EKF update of landmarks ``slots`` with the bias (upper storage);
    returns the individual NIS. ``LinAlgError`` before anything is written when S
    or the gain is unusable (as the plain kernels)."""
    zp, S1, Hx, Hm = predict_obs_rb(kb, x, P, slots, R, sp, xl, jb)
    d2 = np.diagonal(kb.mahal_matrix(z, zp, S1)).copy()
    nu = (z - zp).ravel()
    nu[1::2] = _wrap(nu[1::2])
    PHt, S = correct_prep_rb(P, N, slots, np.ascontiguousarray(Hx),
                             np.ascontiguousarray(Hm), R, jb)
    WT, y = kb.gain_factor(np.ascontiguousarray(PHt), S, nu)
    x[:N] += WT.T @ y
    x[2] = _wrap(x[2])
    kb.sub_outer_upper(P, N, np.ascontiguousarray(WT))
    return d2


def joint_cov_rb(P, cand, Hx, Hm, jb):
    """C = H P Hᵀ (2c, 2c) of landmarks ``cand`` (ascending) with the bias column."""
    return joint_cov_of(P, _cols_rb(np.asarray(cand, np.int64), jb), stacked_h_rb(Hx, Hm))
