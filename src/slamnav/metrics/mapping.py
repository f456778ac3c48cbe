"""Map quality: match estimated to true landmarks, count spurious and missed, RMSE."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LandmarkMatch", "match_landmarks", "map_rmse"]


@dataclass(frozen=True)
class LandmarkMatch:
    """One-to-one matching of estimated to true landmarks.

    Attributes
    ----------
    est_index, true_index : ndarray, shape (p,) int
        Matched pairs.
    spurious : int
        Estimated landmarks matched to no true one (duplicates and false ones).
    missed : int
        True landmarks matched to no estimate.
    errors : ndarray, shape (p,)
        Distances of the matched pairs, m.
    """
    est_index: np.ndarray
    true_index: np.ndarray
    spurious: int
    missed: int
    errors: np.ndarray


def match_landmarks(est_means, true_means, max_dist_m: float = 1.0, est_ids=None,
                    true_ids=None) -> LandmarkMatch:
    """Match landmarks one to one.

    With both id arrays given, pairs are made by id; otherwise by the assignment that
    minimises the total distance (Hungarian), pairs farther than ``max_dist_m`` dropped.

    Parameters
    ----------
    est_means : ndarray, shape (n, 2)
    true_means : ndarray, shape (m, 2)
    max_dist_m : float
        Largest distance of a valid pair, m.
    est_ids, true_ids : ndarray, shapes (n,), (m,), optional

    Returns
    -------
    LandmarkMatch

    Examples
    --------
    >>> m = match_landmarks([[0, 0], [0.1, 0], [5, 5]], [[0, 0.05], [9, 9]])
    >>> m.spurious, m.missed, m.true_index.tolist()
    (2, 1, [0])
    """
    E = np.asarray(est_means, float).reshape(-1, 2)
    T = np.asarray(true_means, float).reshape(-1, 2)
    if est_ids is not None and true_ids is not None:
        pos = {int(i): k for k, i in enumerate(np.asarray(true_ids))}
        ei, ti = [], []
        for k, i in enumerate(np.asarray(est_ids)):
            j = pos.get(int(i))
            if j is not None:
                ei.append(k)
                ti.append(j)
        ei, ti = np.array(ei, int), np.array(ti, int)
    elif E.shape[0] and T.shape[0]:
        D = np.hypot(E[:, None, 0] - T[None, :, 0], E[:, None, 1] - T[None, :, 1])
        ei, ti = _assign(D, max_dist_m)
    else:
        ei, ti = np.zeros(0, int), np.zeros(0, int)
    err = np.hypot(*(E[ei] - T[ti]).T) if ei.size else np.zeros(0)
    return LandmarkMatch(ei, ti, int(E.shape[0] - ei.size), int(T.shape[0] - ti.size), err)


def _assign(D: np.ndarray, max_dist_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Most pairs within ``max_dist_m``, then least total distance (Hungarian).

    The problem splits into the connected parts of the within-gate graph. A pair that
    is each other's only candidate is matched as is; only the rest goes to scipy's
    solver (imported just then: scipy.optimize costs ~0.3 s per sweep worker).
    """
    A = D <= max_dist_m
    rows, cols = A.sum(1), A.sum(0)
    lone = (rows == 1) & (cols[np.argmax(A, axis=1)] == 1)
    ei = np.flatnonzero(lone)
    ti = np.argmax(A[ei], axis=1)
    rest_r = np.flatnonzero((rows > 0) & ~lone)
    if rest_r.size:
        from scipy.optimize import linear_sum_assignment
        rest_c = np.flatnonzero(cols > 0)
        rest_c = rest_c[~np.isin(rest_c, ti)]
        S = D[np.ix_(rest_r, rest_c)]
        # out-of-gate pairs cost more than any sum of in-gate ones: cardinality first
        big = 1e6 + S.size * max(float(max_dist_m), 1.0)
        r, c = linear_sum_assignment(np.where(S <= max_dist_m, S, big))
        ok = S[r, c] <= max_dist_m
        ei = np.concatenate([ei, rest_r[r[ok]]])
        ti = np.concatenate([ti, rest_c[c[ok]]])
        order = np.argsort(ei, kind="stable")
        ei, ti = ei[order], ti[order]
    return ei.astype(int), ti.astype(int)


def map_rmse(est_means, true_means, **kw) -> float:
    """RMSE of the matched landmark positions, m (``nan`` if nothing matches).

    Keywords go to :func:`match_landmarks` (``max_dist_m``, ``est_ids``, ``true_ids``).
    """
    m = match_landmarks(est_means, true_means, **kw)
    return float(np.sqrt(np.mean(m.errors ** 2))) if m.errors.size else float("nan")
