"""Route smoothing: line-of-sight shortcuts checked cell-exactly against the dead zones.

A segment is clear when every cell it passes through (its *supercover*, including the
cells that meet at a corner it passes exactly through) is free. With the conservative
dead-zone marking of :mod:`.grid`, a clear segment never enters a dead zone.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["supercover", "segment_clear", "segments_clear", "shortcut_path", "drop_collinear",
           "path_length", "cells_to_points"]

_EPS = 1e-9


def _cover_cells(p, q, x0, y0, res):
    """Rows and columns (with repeats) of the cells a segment passes through."""
    # grid units where cell (r, c) is the square [c-0.5, c+0.5] x [r-0.5, r+0.5]
    ax, ay = (p[0] - x0) / res, (p[1] - y0) / res
    dx, dy = (q[0] - x0) / res - ax, (q[1] - y0) / res - ay
    ts = [np.array([0.0, 1.0])]
    for a0, dk in ((ax, dx), (ay, dy)):
        if abs(dk) > _EPS:
            lo, hi = (a0, a0 + dk) if dk > 0 else (a0 + dk, a0)
            lines = np.arange(math.ceil(lo - 0.5), math.floor(hi - 0.5) + 1) + 0.5
            ts.append((lines - a0) / dk)
    t = np.sort(np.clip(np.concatenate(ts), 0.0, 1.0))
    # the cell at the middle of each piece between crossings, and the cells on every
    # side of each crossing (a corner crossed exactly gives all four)
    mid = 0.5 * (t[:-1] + t[1:])
    xs = np.concatenate([ax + mid * dx, (ax + t * dx)[:, None] + _OFF[None, :, 0]], axis=None)
    ys = np.concatenate([ay + mid * dy, (ay + t * dy)[:, None] + _OFF[None, :, 1]], axis=None)
    return np.floor(ys + 0.5).astype(np.int64), np.floor(xs + 0.5).astype(np.int64)


_OFF = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]]) * 1e-6


def supercover(p, q, x0, y0, res):
    """Cells a segment passes through.

    Parameters
    ----------
    p, q : ndarray, shape (2,)
        Segment ends, metres.
    x0, y0 : float
        Centre of cell (0, 0), metres.
    res : float
        Cell size, metres.

    Returns
    -------
    ndarray, shape (k, 2), int
        (row, col) of every cell whose closed square meets the segment (unique,
        sorted; may lie outside the grid).
    """
    r, c = _cover_cells(p, q, x0, y0, res)
    return np.unique(np.stack([r, c], axis=1), axis=0)


def segment_clear(free, p, q, x0, y0, res) -> bool:
    """Whether the segment p→q crosses only free cells of ``free`` (H, W) inside the grid."""
    r, c = _cover_cells(p, q, x0, y0, res)
    H, W = free.shape
    if r.min() < 0 or c.min() < 0 or r.max() >= H or c.max() >= W:
        return False
    return bool(free[r, c].all())


def segments_clear(free, P, Q, x0, y0, res):
    """Vectorised :func:`segment_clear` for many segments.

    Parameters
    ----------
    free : ndarray, shape (H, W), bool
    P, Q : ndarray, shape (K, 2)
        Segment ends, metres.

    Returns
    -------
    ndarray, shape (K,), bool
    """
    P = np.asarray(P, float).reshape(-1, 2)
    Q = np.asarray(Q, float).reshape(-1, 2)
    K = len(P)
    if K == 0:
        return np.zeros(0, bool)
    A = (P - (x0, y0)) / res
    D = (Q - (x0, y0)) / res - A
    seg, ts = [np.arange(K), np.arange(K)], [np.zeros(K), np.ones(K)]
    for k in range(2):
        a, d = A[:, k], D[:, k]
        lo, hi = np.minimum(a, a + d), np.maximum(a, a + d)
        first = np.ceil(lo - 0.5)
        cnt = np.where(np.abs(d) > _EPS, np.floor(hi - 0.5) - first + 1, 0).astype(np.int64)
        cnt = np.maximum(cnt, 0)
        rep = np.repeat(np.arange(K), cnt)
        offs = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        line = first[rep] + offs + 0.5
        seg.append(rep)
        ts.append(np.clip((line - a[rep]) / d[rep], 0.0, 1.0))
    seg = np.concatenate(seg)
    ts = np.concatenate(ts)
    order = np.lexsort((ts, seg))
    seg, ts = seg[order], ts[order]
    same = seg[1:] == seg[:-1]
    mseg = seg[1:][same]
    mt = 0.5 * (ts[1:] + ts[:-1])[same]
    xs = np.concatenate([A[mseg, 0] + mt * D[mseg, 0],
                         ((A[seg, 0] + ts * D[seg, 0])[:, None] + _OFF[None, :, 0]).ravel()])
    ys = np.concatenate([A[mseg, 1] + mt * D[mseg, 1],
                         ((A[seg, 1] + ts * D[seg, 1])[:, None] + _OFF[None, :, 1]).ravel()])
    owner = np.concatenate([mseg, np.repeat(seg, 4)])
    r = np.floor(ys + 0.5).astype(np.int64)
    c = np.floor(xs + 0.5).astype(np.int64)
    H, W = free.shape
    inside = (r >= 0) & (r < H) & (c >= 0) & (c < W)
    ok = np.zeros(len(r), bool)
    ok[inside] = free[r[inside], c[inside]]
    bad = np.bincount(owner[~ok], minlength=K)
    return bad == 0


def path_length(points) -> float:
    """Length of a polyline (m, 2), metres."""
    points = np.asarray(points, float).reshape(-1, 2)
    return float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0


def cells_to_points(cells, x0, y0, res):
    """Cell centres of (row, col) cells (m, 2) → points (m, 2), metres."""
    cells = np.asarray(cells).reshape(-1, 2)
    return np.stack([x0 + res * cells[:, 1], y0 + res * cells[:, 0]], axis=1).astype(float)


def _corners(points):
    """Indices of the ends and of every vertex where the direction changes."""
    if len(points) <= 2:
        return np.arange(len(points))
    d = np.diff(points, axis=0)
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = np.einsum("ij,ij->i", d[:-1], d[1:])
    turn = (np.abs(cross) > 1e-12) | (dot <= 0)
    return np.concatenate([[0], np.nonzero(turn)[0] + 1, [len(points) - 1]])


def _hits_discs(P, q, centers, radii):
    """Which segments P[k]→q enter an open disc (K,) bool."""
    d = q - P                                                   # (K, 2)
    L2 = np.einsum("ij,ij->i", d, d)
    w = centers[None, :, :] - P[:, None, :]                     # (K, n, 2)
    t = np.einsum("knj,kj->kn", w, d) / np.where(L2 > 0, L2, 1.0)[:, None]
    t = np.clip(t, 0.0, 1.0)
    near = P[:, None, :] + t[..., None] * d[:, None, :] - centers[None]
    return np.any(np.einsum("knj,knj->kn", near, near) < (radii * (1 - 1e-9))[None] ** 2,
                  axis=1)


def shortcut_path(points, free, x0, y0, res, max_vertices: int = 400, discs=None):
    """Shorten a free route by line-of-sight shortcuts.

    The shortest route through the route's own vertices whose legs are clear
    (:func:`segment_clear`): dynamic programming over the visibility among the
    vertices, so it is never longer than the input, and every leg is checked.

    Parameters
    ----------
    points : ndarray, shape (m, 2)
        A route whose consecutive points are joined by clear segments, metres.
    free : ndarray, shape (H, W), bool
    x0, y0, res : float
        Grid geometry (see :class:`slamnav.planning.grid.Grid`).
    max_vertices : int
        Above this many turning vertices, fall back to greedy farthest-visible
        shortcuts (linear number of checks).
    discs : (centers (n, 2), radii (n,)), optional
        The dead discs behind ``free`` (every cell meeting one is blocked): a segment
        entering one is rejected without walking its cells (same result, faster).

    Returns
    -------
    ndarray, shape (k, 2)
        Same first and last points.
    """
    pts = np.asarray(points, float).reshape(-1, 2)
    if len(pts) <= 2:
        return pts.copy()
    # candidates: turning vertices plus the midpoints of long straight runs
    idx = _corners(pts)
    keep = set(idx.tolist())
    for i, j in zip(idx[:-1], idx[1:]):
        step = max(1, (j - i) // 8)
        keep.update(range(i, j, step))
    cand = pts[np.array(sorted(keep))]
    n = len(cand)
    if n > max_vertices:
        return _greedy(cand, free, x0, y0, res)
    best = np.full(n, np.inf)
    prev = np.full(n, -1)
    best[0] = 0.0
    for j in range(1, n):
        # the previous vertex is always reachable (the input route is clear) ...
        best[j], prev[j] = best[j - 1] + math.hypot(*(cand[j] - cand[j - 1])), j - 1
        if j >= 2:
            # ... a shortcut from an earlier one only if it is shorter and clear
            L = best[:j - 1] + np.hypot(*(cand[:j - 1] - cand[j]).T)
            cands = np.nonzero(L < best[j] - 1e-12)[0]
            # check in order of increasing length, in growing chunks: the first clear
            # one is the minimum (same result as checking all, far fewer cells)
            cands = cands[np.argsort(L[cands], kind="stable")]
            if discs is not None and len(cands) and len(discs[1]):
                cands = cands[~_hits_discs(cand[cands], cand[j], *discs)]
            lo, size = 0, 4
            while lo < len(cands):
                chunk = cands[lo:lo + size]
                ok = segments_clear(free, cand[chunk], np.broadcast_to(cand[j], (len(chunk), 2)),
                                    x0, y0, res)
                if ok.any():
                    i = chunk[np.argmax(ok)]
                    best[j], prev[j] = L[i], i
                    break
                lo += size
                size *= 2
    out = [n - 1]
    while prev[out[-1]] >= 0:
        out.append(int(prev[out[-1]]))
    return drop_collinear(cand[np.array(out[::-1])])


def drop_collinear(points, tol: float = 1e-9):
    """Remove interior vertices lying on the segment between their neighbours
    (the route is unchanged, so it stays clear)."""
    pts = np.asarray(points, float).reshape(-1, 2)
    if len(pts) <= 2:
        return pts.copy()
    keep = [0]
    for k in range(1, len(pts) - 1):
        a, b, c = pts[keep[-1]], pts[k], pts[k + 1]
        u, w = b - a, c - b
        cross = u[0] * w[1] - u[1] * w[0]
        if abs(cross) > tol * max(np.hypot(*u) * np.hypot(*w), 1e-300) or u @ w < 0:
            keep.append(k)
    keep.append(len(pts) - 1)
    return pts[keep]


def _greedy(pts, free, x0, y0, res):
    out = [pts[0]]
    i, n = 0, len(pts)
    while i < n - 1:
        j = n - 1
        while j > i + 1 and not segment_clear(free, pts[i], pts[j], x0, y0, res):
            j -= 1
        out.append(pts[j])
        i = j
    return drop_collinear(np.asarray(out))
