"""The numba kernel backend (optional extra ``fast``): compiled twins of the numpy kernels.

Imported only when a filter selects it (:func:`slamnav.slam.kernels.get`), so a run
on the numpy backend never imports numba nor compiles anything. Each kernel compiles
on its first call (numba's lazy dispatch) and is cached on disk (``cache=True``):
only the kernels a problem calls are compiled, once per install.

Every compiled function lives in this one file with its callees: numba's on-disk cache
does not see edits to a compiled callee in another file.
"""

from __future__ import annotations

import math
import os

import numpy as np

from . import cache_dir as _cache_dir

_cache_dir.configure()
import numba  # noqa: E402  (NUMBA_CACHE_DIR must be set before numba reads it)

# error_model="numpy": a division by zero gives inf/NaN (caught by the gain's checks)
# instead of raising ZeroDivisionError from inside a kernel
_jit = numba.njit(cache=True, nogil=True, boundscheck=False, error_model="numpy")

from .numpy_backend import FEJ_MIN_RANGE2  # noqa: E402  (frozen into the kernels at compile)

# compiled kernels: module-level functions, so numba's on-disk cache can find them

@_jit
def _cols_of_nb(slots):  # pragma: no cover - compiled
    # :func:`_cols_of`, compiled: the robot's 3 columns, then 2 per landmark slot
    cols = np.empty(3 + 2 * slots.size, dtype=np.int64)
    cols[0], cols[1], cols[2] = 0, 1, 2
    for q in range(slots.size):
        cols[3 + 2 * q] = 3 + 2 * slots[q]
        cols[4 + 2 * q] = 4 + 2 * slots[q]
    return cols

@_jit
def symmetrize_nb(P, n):  # pragma: no cover - compiled
    for i in range(n):
        for j in range(i):
            v = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = v
            P[j, i] = v

@_jit
def wrap1(a):  # pragma: no cover - compiled
    return (a + np.pi) % (2.0 * np.pi) - np.pi

@_jit
def predict_obs_nb(x, P, idx, R, sp, xl):  # pragma: no cover - compiled
    m = idx.size
    sx, sy, sth, dsx, dsy = sp[0], sp[1], sp[2], sp[3], sp[4]
    zp = np.empty((m, 2))
    S = np.empty((m, 2, 2))
    Hx = np.empty((m, 2, 3))
    Hm = np.empty((m, 2, 2))
    p00, p01, p02, p11, p12, ptt = P[0, 0], P[0, 1], P[0, 2], P[1, 1], P[1, 2], P[2, 2]
    for r in range(m):
        j = 3 + 2 * idx[r]
        dx = x[j] - sx
        dy = x[j + 1] - sy
        q = dx * dx + dy * dy
        d = np.sqrt(q)
        zp[r, 0] = d
        zp[r, 1] = wrap1(np.arctan2(dy, dx) - sth)
        fx, fy = xl[j] - sx, xl[j + 1] - sy
        if not fx * fx + fy * fy < FEJ_MIN_RANGE2 * q:   # Jacobians at xl (= x unless FEJ)
            dx = fx
            dy = fy
            q = dx * dx + dy * dy
            d = np.sqrt(q)
        a00, a01, a10, a11 = dx / d, dy / d, -dy / q, dx / q
        e0 = -(dx * dsx + dy * dsy) / d
        e1 = (dy * dsx - dx * dsy) / q - 1.0
        Hm[r, 0, 0], Hm[r, 0, 1], Hm[r, 1, 0], Hm[r, 1, 1] = a00, a01, a10, a11
        Hx[r, 0, 0], Hx[r, 0, 1], Hx[r, 0, 2] = -a00, -a01, e0
        Hx[r, 1, 0], Hx[r, 1, 1], Hx[r, 1, 2] = -a10, -a11, e1
        s00 = P[j, j] - 2.0 * P[0, j] + p00
        s11 = P[j + 1, j + 1] - 2.0 * P[1, j + 1] + p11
        s01 = P[j, j + 1] - P[0, j + 1] - P[1, j] + p01
        c0 = P[2, j] - p02
        c1 = P[2, j + 1] - p12
        t00 = a00 * s00 + a01 * s01
        t01 = a00 * s01 + a01 * s11
        t10 = a10 * s00 + a11 * s01
        t11 = a10 * s01 + a11 * s11
        g0 = a00 * c0 + a01 * c1
        g1 = a10 * c0 + a11 * c1
        S[r, 0, 0] = t00 * a00 + t01 * a01 + 2.0 * g0 * e0 + e0 * e0 * ptt + R[0, 0]
        S[r, 1, 1] = t10 * a10 + t11 * a11 + 2.0 * g1 * e1 + e1 * e1 * ptt + R[1, 1]
        s_01 = t00 * a10 + t01 * a11 + g0 * e1 + e0 * g1 + e0 * e1 * ptt + R[0, 1]
        S[r, 0, 1] = s_01
        S[r, 1, 0] = s_01
    return zp, S, Hx, Hm

@_jit
def mahal_matrix_nb(z, zp, S):  # pragma: no cover - compiled
    k, n = z.shape[0], zp.shape[0]
    out = np.empty((k, n))
    for j in range(n):
        s00, s01, s11 = S[j, 0, 0], S[j, 0, 1], S[j, 1, 1]
        det = s00 * s11 - s01 * S[j, 1, 0]
        for i in range(k):
            v0 = z[i, 0] - zp[j, 0]
            v1 = wrap1(z[i, 1] - zp[j, 1])
            out[i, j] = (v0 * v0 * s11 - 2.0 * v0 * v1 * s01 + v1 * v1 * s00) / det
    return out

@_jit
def _s_of_pht_nb(PHt, slots, Hx, Hm, R):  # pragma: no cover - compiled
    # S = H (P Hᵀ) + R from H's five columns per observation, exactly symmetric
    k = slots.size
    S = np.empty((2 * k, 2 * k))
    for q in range(k):
        j = 3 + 2 * slots[q]
        for a in range(2):
            for c in range(2 * k):
                S[2 * q + a, c] = (Hx[q, a, 0] * PHt[0, c] + Hx[q, a, 1] * PHt[1, c]
                                   + Hx[q, a, 2] * PHt[2, c] + Hm[q, a, 0] * PHt[j, c]
                                   + Hm[q, a, 1] * PHt[j + 1, c])
    for a in range(2 * k):
        for c in range(a):
            v = 0.5 * (S[a, c] + S[c, a])
            S[a, c] = v
            S[c, a] = v
    for q in range(k):
        S[2 * q, 2 * q] += R[0, 0]
        S[2 * q + 1, 2 * q + 1] += R[1, 1]
        S[2 * q, 2 * q + 1] += R[0, 1]
        S[2 * q + 1, 2 * q] += R[1, 0]
    return S


@_jit
def correct_prep_nb(P, N, slots, Hx, Hm, R):  # pragma: no cover - compiled
    k = slots.size
    PHt = np.empty((N, 2 * k))
    for i in range(N):
        r0, r1, r2 = P[i, 0], P[i, 1], P[i, 2]
        for q in range(k):
            j = 3 + 2 * slots[q]
            m0, m1 = P[i, j], P[i, j + 1]
            for a in range(2):
                PHt[i, 2 * q + a] = (r0 * Hx[q, a, 0] + r1 * Hx[q, a, 1] + r2 * Hx[q, a, 2]
                                     + m0 * Hm[q, a, 0] + m1 * Hm[q, a, 1])
    return PHt, _s_of_pht_nb(PHt, slots, Hx, Hm, R)

@_jit
def gain_factor_nb(PHt, S, nu):  # pragma: no cover - compiled
    m = S.shape[0]
    N = PHt.shape[0]
    L = np.zeros((m, m))
    for i in range(m):
        for j in range(i + 1):
            acc = S[i, j]
            for c in range(j):
                acc -= L[i, c] * L[j, c]
            if i == j:
                if not acc > 0.0:          # also NaN
                    return np.empty((0, N)), np.empty(0), False
                L[i, i] = np.sqrt(acc)
            else:
                L[i, j] = acc / L[j, j]
    WT = np.empty((m, N))
    y = np.empty(m)
    for i in range(m):
        inv = 1.0 / L[i, i]
        acc = nu[i]
        for c in range(i):
            acc -= L[i, c] * y[c]
        y[i] = acc * inv
        if not math.isfinite(y[i]):
            return WT, y, False
    fin = 0.0                              # 0 * inf and 0 * NaN are NaN
    for n in range(N):
        for i in range(m):
            acc = PHt[n, i]
            for c in range(i):
                acc -= L[i, c] * WT[c, n]
            v = acc / L[i, i]
            WT[i, n] = v
            fin += 0.0 * v
    return WT, y, fin == 0.0


@_jit
def sub_outer_upper_rows_nb(P, n, WT, r0, r1):  # pragma: no cover - compiled
    # rows r0..r1-1 of the upper-triangle downdate; the same products in the same
    # order as sub_outer_nb, for j >= i only: half the memory traffic, which is what
    # bounds this loop
    m = WT.shape[0]
    for i in range(r0, r1):
        row = P[i, i:n]
        L = n - i
        c = 0
        while c + 3 < m:
            a0, a1, a2, a3 = WT[c, i], WT[c + 1, i], WT[c + 2, i], WT[c + 3, i]
            w0, w1 = WT[c, i:n], WT[c + 1, i:n]
            w2, w3 = WT[c + 2, i:n], WT[c + 3, i:n]
            for j in range(L):
                row[j] -= (a0 * w0[j] + a1 * w1[j]) + (a2 * w2[j] + a3 * w3[j])
            c += 4
        while c + 1 < m:
            a0, a1 = WT[c, i], WT[c + 1, i]
            w0, w1 = WT[c, i:n], WT[c + 1, i:n]
            for j in range(L):
                row[j] -= a0 * w0[j] + a1 * w1[j]
            c += 2
        if c < m:
            a0 = WT[c, i]
            w0 = WT[c, i:n]
            for j in range(L):
                row[j] -= a0 * w0[j]

@_jit
def mirror3_nb(P, n):  # pragma: no cover - compiled
    for i in range(1, min(3, n)):      # the robot block stays full
        for j in range(i):
            P[i, j] = P[j, i]

@_jit
def sub_outer_upper_nb(P, n, WT):  # pragma: no cover - compiled
    sub_outer_upper_rows_nb(P, n, WT, 0, n)
    mirror3_nb(P, n)

@_jit
def rank2_upper_nb(P, n, u, w):  # pragma: no cover - compiled
    # the upper triangle of P += u wᵀ + w uᵀ, then the robot block mirrored; slices
    # from the diagonal, as in sub_outer_upper_rows_nb (the loop vectorises)
    for i in range(n):
        ui, wi = u[i], w[i]
        row, uu, ww = P[i, i:n], u[i:n], w[i:n]
        for j in range(n - i):
            row[j] += ui * ww[j] + wi * uu[j]
    mirror3_nb(P, n)


@_jit
def mirror_upper_nb(P, n):  # pragma: no cover - compiled
    b = 64                             # tiles: the column reads stay in cache
    for i0 in range(0, n, b):
        i1 = min(i0 + b, n)
        for j0 in range(0, i1, b):
            j1 = min(j0 + b, n)
            for i in range(i0, i1):
                for j in range(j0, min(j1, i)):
                    P[i, j] = P[j, i]

@_jit
def correct_prep_upper_nb(P, N, slots, Hx, Hm, R):  # pragma: no cover - compiled
    k = slots.size
    cols = _cols_of_nb(slots)
    nc = cols.size
    # Pc[c, i] = P[i, cols[c]] read from the upper triangle: row cols[c] from the
    # diagonal on (contiguous), column above it
    Pc = np.empty((nc, N))
    for c in range(3):
        for i in range(c):
            Pc[c, i] = P[i, c]
        for i in range(c, N):
            Pc[c, i] = P[c, i]
    for q in range(k):
        a, b, j = 3 + 2 * q, 4 + 2 * q, cols[3 + 2 * q]
        for i in range(j):      # both columns of a landmark share the strided rows
            Pc[a, i] = P[i, j]
            Pc[b, i] = P[i, j + 1]
        Pc[a, j] = P[j, j]
        Pc[b, j] = P[j, j + 1]
        for i in range(j + 1, N):
            Pc[a, i] = P[j, i]
            Pc[b, i] = P[j + 1, i]
    PHt = np.empty((N, 2 * k))
    for i in range(N):
        r0, r1, r2 = Pc[0, i], Pc[1, i], Pc[2, i]
        for q in range(k):
            m0, m1 = Pc[3 + 2 * q, i], Pc[4 + 2 * q, i]
            for a in range(2):
                PHt[i, 2 * q + a] = (r0 * Hx[q, a, 0] + r1 * Hx[q, a, 1] + r2 * Hx[q, a, 2]
                                     + m0 * Hm[q, a, 0] + m1 * Hm[q, a, 1])
    return PHt, _s_of_pht_nb(PHt, slots, Hx, Hm, R)

@_jit
def _sensor_params_nb(x, off):  # pragma: no cover - compiled
    # numpy_backend.sensor_params, compiled: (sx, sy, sθ, dsx, dsy)
    c, s = np.cos(x[2]), np.sin(x[2])
    sp = np.empty(5)
    sp[0] = x[0] + c * off[0] - s * off[1]
    sp[1] = x[1] + s * off[0] + c * off[1]
    sp[2] = x[2] + off[2]
    sp[3] = -s * off[0] - c * off[1]
    sp[4] = c * off[0] - s * off[1]
    return sp


@_jit
def _fused_core(x, P, N, slots, z, R, off, xl, down):  # pragma: no cover - compiled
    sp = _sensor_params_nb(x, off)
    zp, S1, Hx, Hm = predict_obs_nb(x, P, slots, R, sp, xl)
    k = slots.size
    d2 = np.empty(k)
    nu = np.empty(2 * k)
    for q in range(k):
        v0 = z[q, 0] - zp[q, 0]
        v1 = wrap1(z[q, 1] - zp[q, 1])
        nu[2 * q] = v0
        nu[2 * q + 1] = v1
        s00, s01, s11 = S1[q, 0, 0], S1[q, 0, 1], S1[q, 1, 1]
        d2[q] = (v0 * v0 * s11 - 2.0 * v0 * v1 * s01 + v1 * v1 * s00) / (
            s00 * s11 - s01 * s01)
    PHt, S = correct_prep_upper_nb(P, N, slots, Hx, Hm, R)
    WT, y, ok = gain_factor_nb(PHt, S, nu)
    if not ok:
        return d2, WT, False
    m = 2 * k
    for n in range(N):
        acc = 0.0
        for i in range(m):
            acc += WT[i, n] * y[i]
        x[n] += acc
    x[2] = wrap1(x[2])
    if not down:
        return d2, WT, True
    # = sub_outer_upper_nb(P, N, WT), one call level fewer (each level's LLVM module is
    # optimised again); ``N - N``, not 0: a literal 0 would be a signature of its own,
    # this is the one the threaded downdate and the warm-up compile
    sub_outer_upper_rows_nb(P, N, WT, N - N, N)
    mirror3_nb(P, N)
    return d2, WT, True

# the filter calls _fused_core itself (fused_update_upper_w): a compiled wrapper around
# it cost ~0.8 s more compile on an empty cache (LLVM optimises the inlined core again)
@_jit
def fused_update_upper_nb(x, P, N, slots, z, R, off, xl):  # pragma: no cover - compiled
    d2, _, ok = _fused_core(x, P, N, slots, z, R, off, xl, True)
    return d2, ok


@_jit
def joint_cov_nb(P, cand, Hx, Hm):  # pragma: no cover - compiled
    c = cand.size
    cols = _cols_of_nb(cand)
    nc = cols.size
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
def flush_cross_nb(P, N, a, b):  # pragma: no cover - compiled
    for j in range(3, N):
        p2 = P[2, j]
        P[0, j] += a * p2
        P[1, j] += b * p2


@_jit
def gate_all_nb(x, P, n, R, off, z, xl):  # pragma: no cover - compiled
    sp = _sensor_params_nb(x, off)
    zp, S, Hx, Hm = predict_obs_nb(x, P, np.arange(n), R, sp, xl)
    return zp, S, Hx, Hm, mahal_matrix_nb(z, zp, S)


@_jit
def nn_assign_nb(d2, gate):  # pragma: no cover - compiled
    # association.nearest_neighbour, compiled: candidate pairs in row-major order
    # (as np.nonzero gives them), a stable sort by d², then greedy. Done without the
    # sort (numba's argsort alone cost ~1 s of compile): the greedy pass over the
    # sorted pairs takes, each time, the smallest pair whose observation and landmark
    # are both free (the first in row-major order on ties, as a stable sort), so
    # taking that pair directly, round after round, gives the same assignment
    # (np.empty and loops only: np.full/zeros/ones each add their own compile)
    k, n = d2.shape
    assign = np.empty(k, dtype=np.int64)
    for i in range(k):
        assign[i] = -1
    cnt = 0
    for i in range(k):
        for j in range(n):
            if d2[i, j] < gate:
                cnt += 1
    if cnt == 0:
        return assign
    vals = np.empty(cnt)
    ri = np.empty(cnt, dtype=np.int64)
    ci = np.empty(cnt, dtype=np.int64)
    c = 0
    for i in range(k):
        for j in range(n):
            v = d2[i, j]
            if v < gate:
                vals[c], ri[c], ci[c] = v, i, j
                c += 1
    used = np.empty(n, dtype=np.bool_)
    for j in range(n):
        used[j] = False
    live = np.empty(cnt, dtype=np.bool_)     # pair still possible
    for o in range(cnt):
        live[o] = True
    while True:
        b = -1
        bv = 0.0
        for o in range(cnt):
            if live[o]:
                if assign[ri[o]] >= 0 or used[ci[o]]:
                    live[o] = False
                elif b < 0 or vals[o] < bv:
                    b = o
                    bv = vals[o]
        if b < 0:
            return assign
        assign[ri[b]] = ci[b]
        used[ci[b]] = True
        live[b] = False


# ------------------------------------------------------------------ JCBB, compiled
# Compiled JCBB search: the numba twin of :func:`.association.jcbb`.
#
# The same branch and bound as the Python reference (``association._jcbb_python``), as
# an explicit stack instead of a recursion: the same observation order, the same
# candidate order per observation, the same node count and budget, the same record
# rule (most pairings, then the lowest joint NIS, the first found winning exact ties).
#
# The joint innovation covariance S of the current hypothesis is kept as one Cholesky
# factor L (2k × 2k) and the whitened innovation y = L⁻¹ν (2k,): pairing q owns rows
# 2q, 2q + 1 and depends only on pairings 0..q, so a child appends two rows and a
# sibling overwrites them — no allocation per node. One extension costs O(p²) (a
# forward substitution of the 2p × 2 cross block).
#
# Candidate order per observation is a stable sort by d²; numpy's default argsort (the
# reference's) is not stable on ties, so when a row has equal d² among its compatible
# candidates, :func:`jcbb_nb` reports it and the caller builds the options with numpy
# and calls :func:`jcbb_opts_nb`.
#
# :func:`jcbb_scan_nb` fuses the filter's per-scan glue (candidate selection, gathers,
# C = H P Hᵀ by :func:`joint_cov_nb`) with the search: one call instead of ~20 µs of
# numpy and three dispatches. It lives in this file with every compiled function it
# calls: numba's on-disk cache does not see edits to a compiled callee in another file.
#
# Without numba (or with ``SLAMNAV_NO_NUMBA=1``) these are plain (slow) Python;
# ``association`` then uses its own search.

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
def _jcbb_extend(C, R, L, y, lt, pc, p, j, nu0, nu1):  # pragma: no cover - compiled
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
            nu[i, q, 1] = wrap1(z[i, 1] - zp[j, 1])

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
                nis = _jcbb_extend(C, R, L, y, lt, pc, p, j, nu[i, 0, 0], nu[i, 0, 1])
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
            nis2 = _jcbb_extend(C, R, L, y, lt, pc, p, j, nu[i, q, 0], nu[i, q, 1])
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


def gain_factor_w(PHt, S, nu):
    WT, y, ok = gain_factor_nb(PHt, S, nu)
    if not ok:
        raise np.linalg.LinAlgError("innovation covariance is not positive definite")
    return WT, y


def predict_obs_w(x, P, idx, R, sp, xl=None):
    return predict_obs_nb(x, P, idx, R, sp, x if xl is None else xl)


def gate_all_w(x, P, n, R, off, z, xl=None):
    return gate_all_nb(x, P, n, R, off, z, x if xl is None else xl)


def _cpu_count():
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


# two threads for the downdate from this state dimension on: the copy is bound by one
# core's memory bandwidth (n = 1,000 on the 2-core project machine: 2.15 ms with one
# thread, 1.36 ms with two, when the other core was free); below it the hand-off costs
# more than it saves. SLAMNAV_THREADS=1 turns it off. Rows are split, never entries, so
# every number is the same with one or two threads.
THREAD_MIN_DIM = 1200
def _threads():
    v = os.environ.get("SLAMNAV_THREADS", "").strip()
    try:
        return max(1, min(2, int(v))) if v else min(2, _cpu_count())
    except ValueError:      # a bad value must not break the import: one thread
        return 1


_THREADS = _threads()
_pool = None


def _downdate_two_threads(P, N, WT):
    global _pool
    if _pool is None:
        from concurrent.futures import ThreadPoolExecutor
        _pool = ThreadPoolExecutor(1, thread_name_prefix="slamnav-downdate")
    split = int(N * (1.0 - 0.5 ** 0.5))      # equal upper-triangle areas
    fut = _pool.submit(sub_outer_upper_rows_nb, P, N, WT, split, N)
    try:
        sub_outer_upper_rows_nb(P, N, WT, 0, split)
    finally:
        fut.result()
    mirror3_nb(P, N)


def fused_update_upper_w(x, P, N, slots, z, R, off, xl=None):
    xl = x if xl is None else xl
    # one compiled entry point for both paths (the flag is a run-time bool, so one
    # specialisation): the gain only, then a threaded downdate, or all of it
    two = N >= THREAD_MIN_DIM and _THREADS > 1
    d2, WT, ok = _fused_core(x, P, N, slots, z, R, off, xl, not two)
    if ok and two:
        _downdate_two_threads(P, N, WT)
    if not ok:
        raise np.linalg.LinAlgError("innovation covariance is not positive definite")
    return d2
