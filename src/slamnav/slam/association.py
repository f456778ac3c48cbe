"""Data association (thesis §2.4.3): nearest neighbour and JCBB over χ² gates.

Both work on a matrix of individual Mahalanobis distances² ``d2`` (k observations ×
n landmarks) and return, per observation, the landmark index matched or −1.
JCBB (Neira & Tardós 2001) searches the pairings jointly: it keeps the hypothesis
with the most pairings (ties: the lowest joint NIS) whose joint NIS passes
χ²(2p, α); a branch is cut when it cannot beat the best so far.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..geometry import wrap_angle

__all__ = ["nearest_neighbour", "jcbb", "chi2_quantile"]


@lru_cache(maxsize=512)
def chi2_quantile(prob: float, dof: int) -> float:
    """Quantile of χ²(dof) at ``prob``, for even ``dof`` (the joint gates: 2 per pairing).

    Closed-form CDF for even dof, 1 − e^(−x/2) Σ_{i<dof/2} (x/2)^i / i!, inverted by
    bisection — no scipy.stats import on the filter's path (it costs ~0.5 s).

    Examples
    --------
    >>> round(chi2_quantile(0.99, 2), 4), round(chi2_quantile(0.95, 4), 4)
    (9.2103, 9.4877)
    """
    if dof % 2:
        from ..stats import chi2_ppf
        return chi2_ppf(prob, dof)
    m = dof // 2

    def cdf(x):
        h = x / 2.0
        term, acc = 1.0, 1.0
        for i in range(1, m):
            term *= h / i
            acc += term
        return 1.0 - math.exp(-h) * acc

    lo, hi = 0.0, float(dof) + 10.0
    while cdf(hi) < prob:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if cdf(mid) < prob:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12 * hi:
            break
    return 0.5 * (lo + hi)


def nearest_neighbour(d2, gate: float):
    """Greedy global nearest neighbour: the smallest d² pairs first, each landmark once.

    Parameters
    ----------
    d2 : ndarray, shape (k, n)
        Individual Mahalanobis distances².
    gate : float
        χ²(2) gate; pairs at or beyond it are never made.

    Returns
    -------
    ndarray, shape (k,) int
        Landmark index per observation, −1 when unmatched.
    """
    k, n = d2.shape
    assign = np.full(k, -1, dtype=np.int64)
    if n == 0 or k == 0:
        return assign
    r, c = np.nonzero(d2 < gate)
    if r.size == 0:
        return assign
    order = np.argsort(d2[r, c], kind="stable")
    used = set()
    for o in order:
        i, j = int(r[o]), int(c[o])
        if assign[i] < 0 and j not in used:
            assign[i] = j
            used.add(j)
    return assign


def jcbb(z, zp, C, R, d2, gate: float, prob: float, cand, max_nodes: int = 5000):
    """Joint compatibility branch and bound.

    Parameters
    ----------
    z : ndarray, shape (k, 2)
        Observations (range, bearing).
    zp : ndarray, shape (c, 2)
        Predicted measurements of the candidate landmarks.
    C : ndarray, shape (2c, 2c)
        H P Hᵀ over the candidates (joint, with their cross-covariances).
    R : ndarray, shape (2, 2)
        Measurement noise of one observation.
    d2 : ndarray, shape (k, c)
        Individual d² of each observation to each candidate.
    gate : float
        Individual χ²(2) gate.
    prob : float
        Probability α of the joint gates χ²(2p, α).
    cand : ndarray, shape (c,) int
        Landmark index of each candidate (to translate the answer).
    max_nodes : int
        Search budget; when spent, the best hypothesis found so far is returned.

    Returns
    -------
    ndarray, shape (k,) int
        Landmark index per observation, −1 when unpaired.
    """
    k = z.shape[0]
    compat = d2 < gate
    if (compat.sum(axis=1) <= 1).all() and (compat.sum(axis=0) <= 1).all():
        # unambiguous: the only hypothesis pairing every compatible observation; when it
        # is jointly compatible no other one can have more pairings
        rows, cols = np.nonzero(compat)
        out = np.full(k, -1, dtype=np.int64)
        if rows.size == 0:
            return out
        if _joint_nis(z, zp, C, R, rows, cols) < chi2_quantile(prob, 2 * rows.size):
            out[rows] = np.asarray(cand)[cols]
            return out
    options = []
    for i in range(k):
        js = np.flatnonzero(d2[i] < gate)
        options.append(js[np.argsort(d2[i, js])].tolist())
    # observations with candidates first, the most constrained first
    order = sorted(range(k), key=lambda i: (len(options[i]) == 0, len(options[i])))
    best = {"pairs": [], "nis": np.inf, "count": 0}
    nodes = [0]

    def nu_of(i, j):
        v = z[i] - zp[j]
        return np.array([v[0], wrap_angle(v[1])])

    def rec(depth, pairs, L, y, nis, used):
        nodes[0] += 1
        if depth == k or nodes[0] > max_nodes:
            p = len(pairs)
            if p > best["count"] or (p == best["count"] and p > 0 and nis < best["nis"]):
                best.update(pairs=list(pairs), nis=nis, count=p)
            return
        i = order[depth]
        remaining = k - depth - 1
        for j in options[i]:
            if j in used:
                continue
            ext = _extend(L, y, pairs, j, nu_of(i, j), C, R)
            if ext is None:
                continue
            L2, y2, nis2 = ext
            if nis2 < chi2_quantile(prob, 2 * (len(pairs) + 1)):
                pairs.append((i, j))
                used.add(j)
                rec(depth + 1, pairs, L2, y2, nis2, used)
                used.discard(j)
                pairs.pop()
                if nodes[0] > max_nodes:
                    return
        # the star node: leave observation i unpaired, if that can still win
        if len(pairs) + remaining >= best["count"]:
            rec(depth + 1, pairs, L, y, nis, used)

    rec(0, [], np.zeros((0, 0)), np.zeros(0), 0.0, set())
    out = np.full(k, -1, dtype=np.int64)
    for i, j in best["pairs"]:
        out[i] = int(cand[j])
    return out


def _extend(L, y, pairs, j, nu, C, R):
    """Grow the Cholesky factor of the joint S by one pairing; return (L, y, NIS)."""
    p = len(pairs)
    jj = slice(2 * j, 2 * j + 2)
    D = C[jj, jj] + R
    if p == 0:
        try:
            Ln = np.linalg.cholesky(D)
        except np.linalg.LinAlgError:
            return None
        yn = np.linalg.solve(Ln, nu)
        return Ln, yn, float(yn @ yn)
    idx = np.array([[2 * b, 2 * b + 1] for _, b in pairs]).ravel()
    B = C[idx, jj]                                    # (2p, 2) cross block
    l = np.linalg.solve(L, B)                         # L⁻¹ B
    M = D - l.T @ l
    try:
        Lm = np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        return None
    ym = np.linalg.solve(Lm, nu - l.T @ y)
    Ln = np.zeros((2 * p + 2, 2 * p + 2))
    Ln[:2 * p, :2 * p] = L
    Ln[2 * p:, :2 * p] = l.T
    Ln[2 * p:, 2 * p:] = Lm
    yn = np.concatenate([y, ym])
    return Ln, yn, float(yn @ yn)


def _joint_nis(z, zp, C, R, rows, cols) -> float:
    """Joint NIS of the hypothesis pairing observations ``rows`` with candidates ``cols``."""
    nu = z[rows] - zp[cols]
    nu[:, 1] = wrap_angle(nu[:, 1])
    idx = (2 * cols[:, None] + np.arange(2)).ravel()
    S = C[np.ix_(idx, idx)]
    r = 2 * np.arange(rows.size)
    S[r, r] += R[0, 0]
    S[r + 1, r + 1] += R[1, 1]
    S[r, r + 1] += R[0, 1]
    S[r + 1, r] += R[1, 0]
    v = nu.ravel()
    try:
        y = np.linalg.solve(np.linalg.cholesky(S), v)
    except np.linalg.LinAlgError:
        return np.inf
    return float(y @ y)
