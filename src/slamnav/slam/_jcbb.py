"""Compiled JCBB search: the numba twin of :func:`.association.jcbb`.

The same branch and bound as the Python reference (``association._jcbb_python``), as
an explicit stack instead of a recursion: the same observation order, the same
candidate order per observation, the same node count and budget, the same record
rule (most pairings, then the lowest joint NIS, the first found winning exact ties).

The joint innovation covariance S of the current hypothesis is kept as one Cholesky
factor L (2k × 2k) and the whitened innovation y = L⁻¹ν (2k,): pairing q owns rows
2q, 2q + 1 and depends only on pairings 0..q, so a child appends two rows and a
sibling overwrites them — no allocation per node. One extension costs O(p²) (a
forward substitution of the 2p × 2 cross block).

Candidate order per observation is a stable sort by d²; numpy's default argsort (the
reference's) is not stable on ties, so when a row has equal d² among its compatible
candidates, :func:`jcbb_nb` reports it and the caller builds the options with numpy
and calls :func:`jcbb_opts_nb`.

:func:`jcbb_scan_nb` fuses the filter's per-scan glue (candidate selection, gathers,
C = H P Hᵀ by :func:`joint_cov_nb`) with the search: one call instead of ~20 µs of
numpy and three dispatches. ``joint_cov_nb`` lives here, not in ``_kernels`` (which
re-exports it): numba's on-disk cache does not see edits to a compiled callee in
another file, so compiled functions here call only compiled functions from here.

Without numba (or with ``SLAMNAV_NO_NUMBA=1``) ``HAVE_NUMBA`` is False and the
functions here are plain (slow) Python; ``association`` then uses its own search.
"""

from __future__ import annotations

import math
import os

import numpy as np

__all__ = ["HAVE_NUMBA", "jcbb_nb", "jcbb_opts_nb", "options_nb", "joint_cov_nb",
           "jcbb_scan_nb"]

try:  # numba is optional (extra "fast"), as in _kernels
    if os.environ.get("SLAMNAV_NO_NUMBA", "") not in ("", "0"):
        raise ImportError("SLAMNAV_NO_NUMBA set")
    import numba
    _jit = numba.njit(cache=True, nogil=True, boundscheck=False)
    HAVE_NUMBA = True
except Exception:  # numba missing or broken: association's Python search is used
    HAVE_NUMBA = False

    def _jit(f):
        return f


@_jit
def options_nb(d2, gate):  # pragma: no cover - compiled
    """Compatible candidates per observation, by d² ascending (stable).

    Returns opts (k, max(c, 1)) int64 (row i valid up to ``nopt[i]``), nopt (k,) int64,
    tied (k,) bool: row i has two compatible candidates with exactly equal d².
    """
    k, c = d2.shape
    opts = np.empty((k, max(c, 1)), dtype=np.int64)
    nopt = np.zeros(k, dtype=np.int64)
    tied = np.zeros(k, dtype=np.bool_)
    for i in range(k):
        m = 0
        for j in range(c):
            v = d2[i, j]
            if v < gate:
                q = m
                while q > 0 and d2[i, opts[i, q - 1]] > v:
                    opts[i, q] = opts[i, q - 1]
                    q -= 1
                # the left neighbour is the largest d² <= v: equal means a tie
                if q > 0 and d2[i, opts[i, q - 1]] == v:
                    tied[i] = True
                opts[i, q] = j
                m += 1
        nopt[i] = m
    return opts, nopt, tied


@_jit
def _wrap(a):  # pragma: no cover - compiled
    return (a + np.pi) % (2.0 * np.pi) - np.pi


@_jit
def _extend(C, R, L, y, lt, pc, p, j, nu0, nu1):  # pragma: no cover - compiled
    # Append pairing (·, j) to the p of the hypothesis (candidates pc[:p]): writes rows
    # 2p, 2p + 1 of L and y, returns the joint NIS, NaN when S is not positive definite
    m = 2 * p
    j0 = 2 * j
    for r in range(m):                       # lt = (L⁻¹ B)ᵀ, B = C[rows of pc, j0:j0 + 2]
        row = 2 * pc[r >> 1] + (r & 1)
        s0 = C[row, j0]
        s1 = C[row, j0 + 1]
        for t in range(r):                   # both columns in one pass: two chains
            lrt = L[r, t]
            s0 -= lrt * lt[0, t]
            s1 -= lrt * lt[1, t]
        lrr = L[r, r]
        lt[0, r] = s0 / lrr
        lt[1, r] = s1 / lrr
    # Schur complement M = D − lᵀl (its lower triangle, as LAPACK's potrf reads it)
    M00 = C[j0, j0] + R[0, 0]
    M10 = C[j0 + 1, j0] + R[1, 0]
    M11 = C[j0 + 1, j0 + 1] + R[1, 1]
    v0, v1 = nu0, nu1
    for t in range(m):
        a, b = lt[0, t], lt[1, t]
        M00 -= a * a
        M10 -= b * a
        M11 -= b * b
        v0 -= a * y[t]
        v1 -= b * y[t]
    if not M00 > 0.0:                        # also NaN
        return np.nan
    l00 = math.sqrt(M00)
    l10 = M10 / l00
    d = M11 - l10 * l10
    if not d > 0.0:
        return np.nan
    l11 = math.sqrt(d)
    for t in range(m):
        L[m, t] = lt[0, t]
        L[m + 1, t] = lt[1, t]
    L[m, m] = l00
    L[m + 1, m] = l10
    L[m + 1, m + 1] = l11
    y0 = v0 / l00
    y[m] = y0
    y[m + 1] = (v1 - l10 * y0) / l11
    nis = 0.0
    for t in range(m + 2):
        nis += y[t] * y[t]
    return nis


@_jit
def jcbb_opts_nb(z, zp, C, R, opts, nopt, chi2, cand, max_nodes):  # pragma: no cover
    """The search, given the candidate options (see :func:`options_nb`).

    ``chi2[p]`` is the joint gate χ²(2p, α) (index 0 unused); C symmetric. Returns the
    landmark index ``cand[j]`` per observation, −1 when unpaired.
    """
    k = z.shape[0]
    c = zp.shape[0]
    out = np.full(k, -1, dtype=np.int64)
    if k == 0 or c == 0:
        return out
    L = np.empty((2 * k, 2 * k))             # only its lower triangle is read
    y = np.empty(2 * k)
    lt = np.empty((2, 2 * k))
    pc = np.empty(k, dtype=np.int64)         # candidate of pairing q
    po = np.empty(k, dtype=np.int64)         # observation of pairing q
    # innovation of every compatible (observation, option) pair
    nu = np.empty((k, opts.shape[1], 2))
    for i in range(k):
        for q in range(nopt[i]):
            j = opts[i, q]
            nu[i, q, 0] = z[i, 0] - zp[j, 0]
            nu[i, q, 1] = _wrap(z[i, 1] - zp[j, 1])

    # unambiguous: every row and column with at most one compatible entry
    colcnt = np.zeros(c, dtype=np.int64)
    unamb = True
    for i in range(k):
        if nopt[i] > 1:
            unamb = False
        for q in range(nopt[i]):
            colcnt[opts[i, q]] += 1
    for j in range(c):
        if colcnt[j] > 1:
            unamb = False
    if unamb:
        p = 0
        nis = 0.0
        for i in range(k):                   # row-major, as np.nonzero
            if nopt[i] == 1:
                j = opts[i, 0]
                nis = _extend(C, R, L, y, lt, pc, p, j, nu[i, 0, 0], nu[i, 0, 1])
                if nis != nis:
                    break
                pc[p] = j
                po[p] = i
                p += 1
        if p == 0 and nis == 0.0:
            return out
        if nis == nis and nis < chi2[p]:
            for q in range(p):
                out[po[q]] = cand[pc[q]]
            return out

    # observations with candidates first, the most constrained first (stable)
    order = np.empty(k, dtype=np.int64)
    key = np.empty(k, dtype=np.int64)
    for i in range(k):
        kk = nopt[i] if nopt[i] > 0 else c + 1
        q = i
        while q > 0 and key[q - 1] > kk:
            key[q] = key[q - 1]
            order[q] = order[q - 1]
            q -= 1
        key[q] = kk
        order[q] = i

    used = np.zeros(c, dtype=np.bool_)
    pos = np.zeros(k + 1, dtype=np.int64)    # next option to try, per depth
    star = np.zeros(k + 1, dtype=np.bool_)   # the frame's star child was entered
    pj = np.zeros(k + 1, dtype=np.int64)     # candidate of the frame's pairing child
    pat = np.zeros(k + 1, dtype=np.int64)    # pairings at entry, per depth
    nat = np.zeros(k + 1)                    # joint NIS at entry, per depth
    best_c = np.empty(k, dtype=np.int64)
    best_o = np.empty(k, dtype=np.int64)
    best_count = 0
    best_nis = np.inf
    nodes = 0
    d = 0
    fresh = True
    while d >= 0:
        if fresh:
            nodes += 1
            if d == k or nodes > max_nodes:
                p = pat[d]
                nis = nat[d]
                if p > best_count or (p == best_count and p > 0 and nis < best_nis):
                    for q in range(p):
                        best_c[q] = pc[q]
                        best_o[q] = po[q]
                    best_count = p
                    best_nis = nis
                d -= 1
                fresh = False
                continue
            pos[d] = 0
            star[d] = False
        else:                                # back from a child of frame d
            if star[d]:
                d -= 1
                continue
            used[pj[d]] = False
            if nodes > max_nodes:
                d -= 1
                continue
        i = order[d]
        p = pat[d]
        went = False
        while pos[d] < nopt[i]:
            q = pos[d]
            pos[d] = q + 1
            j = opts[i, q]
            if used[j]:
                continue
            nis2 = _extend(C, R, L, y, lt, pc, p, j, nu[i, q, 0], nu[i, q, 1])
            if nis2 < chi2[p + 1]:           # NaN (not positive definite) fails too
                pc[p] = j
                po[p] = i
                used[j] = True
                pj[d] = j
                pat[d + 1] = p + 1
                nat[d + 1] = nis2
                d += 1
                fresh = True
                went = True
                break
        if went:
            continue
        # the star node: leave observation i unpaired, if that can still win
        if p + (k - d - 1) >= best_count:
            star[d] = True
            pat[d + 1] = p
            nat[d + 1] = nat[d]
            d += 1
            fresh = True
            continue
        d -= 1
        fresh = False
    for q in range(best_count):
        out[best_o[q]] = cand[best_c[q]]
    return out


@_jit
def jcbb_nb(z, zp, C, R, d2, gate, chi2, cand, max_nodes):  # pragma: no cover
    """Options from d² and the search in one call; ``(out, True)``, or ``(·, False)``
    when a row has tied d² (the caller then orders those rows as numpy does)."""
    opts, nopt, tied = options_nb(d2, gate)
    for i in range(tied.size):
        if tied[i]:
            return np.empty(0, dtype=np.int64), False
    return jcbb_opts_nb(z, zp, C, R, opts, nopt, chi2, cand, max_nodes), True


@_jit
def joint_cov_nb(P, cand, Hx, Hm):  # pragma: no cover - compiled
    """C = H P Hᵀ (2c, 2c) over landmarks ``cand`` (ascending), from P's upper triangle;
    the compiled twin of ``_kernels.joint_cov_numpy`` (re-exported there)."""
    c = cand.size
    nc = 3 + 2 * c
    cols = np.empty(nc, dtype=np.int64)
    cols[0], cols[1], cols[2] = 0, 1, 2
    for q in range(c):
        cols[3 + 2 * q] = 3 + 2 * cand[q]
        cols[4 + 2 * q] = 4 + 2 * cand[q]
    Ps = np.empty((nc, nc))
    for a in range(nc):
        for b in range(a, nc):
            v = P[cols[a], cols[b]]
            Ps[a, b] = v
            Ps[b, a] = v
    T = np.empty((nc, 2 * c))                   # Psub Hᵀ, five columns per row
    for r in range(nc):
        r0, r1, r2 = Ps[r, 0], Ps[r, 1], Ps[r, 2]
        for q in range(c):
            m0, m1 = Ps[r, 3 + 2 * q], Ps[r, 4 + 2 * q]
            for u in range(2):
                T[r, 2 * q + u] = (r0 * Hx[q, u, 0] + r1 * Hx[q, u, 1] + r2 * Hx[q, u, 2]
                                   + m0 * Hm[q, u, 0] + m1 * Hm[q, u, 1])
    C = np.empty((2 * c, 2 * c))
    for q in range(c):
        for u in range(2):
            for b in range(2 * c):
                C[2 * q + u, b] = (Hx[q, u, 0] * T[0, b] + Hx[q, u, 1] * T[1, b]
                                   + Hx[q, u, 2] * T[2, b] + Hm[q, u, 0] * T[3 + 2 * q, b]
                                   + Hm[q, u, 1] * T[4 + 2 * q, b])
    for a in range(2 * c):
        for b in range(a):
            v = 0.5 * (C[a, b] + C[b, a])
            C[a, b] = v
            C[b, a] = v
    return C


@_jit
def jcbb_scan_nb(z, zp, d2, Hx, Hm, P, R, gate, chi2, max_nodes):  # pragma: no cover
    """One scan's JCBB from the filter's per-landmark arrays, in one call.

    z (k, 2), zp (n, 2), d2 (k, n), Hx (n, 2, 3), Hm (n, 2, 2) over all n landmarks, P
    the covariance buffer (upper triangle read). The candidates are the landmarks
    individually compatible with some observation (ascending); their gathers, C (by
    :func:`joint_cov_nb`) and :func:`jcbb_nb` follow. Returns ``(out, True)`` with the
    landmark index per observation (−1 unpaired), or ``(·, False)`` on tied d² (the
    caller then takes the two-step path, which orders those rows as numpy does).
    """
    k, n = d2.shape
    keep = np.zeros(n, dtype=np.bool_)
    c = 0
    for j in range(n):
        for i in range(k):
            if d2[i, j] < gate:              # NaN is never compatible, as in numpy
                keep[j] = True
                c += 1
                break
    if c == 0:
        return np.full(k, -1, dtype=np.int64), True
    cand = np.empty(c, dtype=np.int64)
    zpc = np.empty((c, 2))
    d2c = np.empty((k, c))
    Hxc = np.empty((c, 2, 3))
    Hmc = np.empty((c, 2, 2))
    q = 0
    for j in range(n):
        if keep[j]:
            cand[q] = j
            zpc[q, 0] = zp[j, 0]
            zpc[q, 1] = zp[j, 1]
            for i in range(k):
                d2c[i, q] = d2[i, j]
            for u in range(2):
                for t in range(3):
                    Hxc[q, u, t] = Hx[j, u, t]
                for t in range(2):
                    Hmc[q, u, t] = Hm[j, u, t]
            q += 1
    C = joint_cov_nb(P, cand, Hxc, Hmc)
    return jcbb_nb(z, zpc, C, R, d2c, gate, chi2, cand, max_nodes)
