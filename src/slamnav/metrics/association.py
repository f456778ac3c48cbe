"""How right an unknown-association run's decisions were, against the true ids.

A run that chooses its own data association (nearest neighbour, JCBB, a bank of
hypotheses) assigns each observation to a landmark of its map, or to none (a tentative
track, clutter, dropped). Where the dataset knows which landmark each observation
really saw (MRCLAM's barcodes, a simulation), the decisions can be scored without
looking at the trajectory at all — which tells a wrong match from a bad odometry model:

* each estimated landmark stands for the true landmark most of its observations saw
  (its majority id);
* an assigned observation is **correct** when its true id is its landmark's majority
  id, **wrong** otherwise (a match to another landmark's estimate);
* **duplicates**: estimated landmarks beyond one per true landmark (a true landmark
  mapped twice); **impure**: estimated landmarks whose observations are less than 80 %
  one true landmark (two merged).

Observations with no true id (clutter in a simulation, unknown barcodes) count only in
``n_obs``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["association_scores"]

_PURE = 0.8


def association_scores(true_ids, assigned, t=None) -> dict:
    """Scores of per-observation association decisions against the true ids.

    Parameters
    ----------
    true_ids : array_like, shape (M,) int
        The landmark each observation really saw; −1 for none (clutter, unknown).
    assigned : array_like, shape (M,) int
        The estimated landmark each observation was fused into; −1 for none.
    t : array_like, shape (M,), optional
        Observation times, for ``first_wrong_t``.

    Returns
    -------
    dict
        ``n_obs``, ``n_scored`` (with a true id), ``assigned_fraction`` (of the scored),
        ``precision`` (correct / assigned; None when nothing was assigned), ``wrong``,
        ``landmarks`` (estimated, with a scored observation), ``true_landmarks`` (seen),
        ``duplicates``, ``impure``, ``first_wrong_t`` (s, None if none or no ``t``).

    Raises
    ------
    ValueError
        If the two arrays differ in length.
    """
    tr = np.asarray(true_ids, dtype=np.int64).reshape(-1)
    a = np.asarray(assigned, dtype=np.int64).reshape(-1)
    if tr.shape != a.shape:
        raise ValueError(f"{tr.size} true ids for {a.size} decisions")
    scored = tr >= 0
    out = {"n_obs": int(tr.size), "n_scored": int(scored.sum()),
           "true_landmarks": int(np.unique(tr[scored]).size)}
    sel = scored & (a >= 0)
    n_ass = int(sel.sum())
    out["assigned_fraction"] = float(n_ass / out["n_scored"]) if out["n_scored"] else None
    if n_ass == 0:
        out.update(precision=None, wrong=0, landmarks=0, duplicates=0, impure=0,
                   first_wrong_t=None)
        return out
    # (estimated landmark, true id) pair counts; each landmark's majority id
    pairs, cnt = np.unique(np.stack([a[sel], tr[sel]], axis=1), axis=0, return_counts=True)
    lms = np.unique(pairs[:, 0])
    major = {}
    share = []
    for lm in lms.tolist():
        rows = pairs[:, 0] == lm
        k = int(np.argmax(cnt[rows]))
        major[lm] = int(pairs[rows][k, 1])
        share.append(cnt[rows][k] / cnt[rows].sum())
    maj = np.array([major[v] for v in a[sel].tolist()])
    ok = maj == tr[sel]
    out["precision"] = float(ok.mean())
    out["wrong"] = int((~ok).sum())
    out["landmarks"] = int(lms.size)
    out["duplicates"] = int(lms.size - len(set(major.values())))
    out["impure"] = int(np.sum(np.array(share) < _PURE))
    out["first_wrong_t"] = None
    if t is not None and not ok.all():
        tt = np.asarray(t, dtype=float).reshape(-1)
        if tt.shape != tr.shape:
            raise ValueError(f"{tt.size} times for {tr.size} decisions")
        out["first_wrong_t"] = float(tt[sel][~ok].min())
    return out
