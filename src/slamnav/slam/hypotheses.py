"""A small bank of EKF hypotheses for unknown association (track splitting with pruning).

A single filter commits to every association decision; on a camera that sees one to
three landmarks at a time, one wrong match after the heading has drifted decides the
rest of the run. The bank keeps up to K filters (:class:`~.ekf.EkfSlam` copies). On
each scan every hypothesis runs its own association (NN or JCBB, as configured); where
a decision is a close call its alternatives become children:

* another landmark inside the χ² gate at most ``hypothesis_margin_d2`` farther in d²
  than the chosen one (when no other observation of the scan took it);
* a new landmark instead of a match within ``hypothesis_margin_d2`` of the gate.

An observation dropped as "ambiguous" (between the two gates) does not branch into a
new landmark: on MRCLAM Dataset 1 that branch filled the bank with duplicates of
landmarks whose estimate had drifted (robots 2 and 3: 28 landmarks instead of 20 and
17), which then explained the dropped sightings better than "clutter" does.

Each child differs from its parent's own decision in one observation. A hypothesis'
score is the cumulative log-likelihood of its decisions: −½(d² + log det 2πS) per
matched observation (its individual innovation before the update) and
``hypothesis_new_log_density`` per observation explained as a new landmark or clutter
(a prior: one observation in 100 is of a landmark not yet mapped, spread uniformly
over the sensor's measurement space; see :class:`~slamnav.config.slam.SlamSettings`).
Children are scored before they are built; then they are built best first (ties:
parent rank, then child order), each one that is a near-copy of a better one already
kept is dropped at once, and this stops when K distinct hypotheses are kept. Only
those built are copied and updated.

A near-copy holds the same confirmed landmarks as a better one, with its pose and
every one of them within ``hypothesis_merge_d2`` (Mahalanobis d², in the better one's
marginals): the two differ in a decision that no longer matters (an observation
matched in one and dropped in the other, or a landmark still provisional, which under
the consider update has moved nothing). Without merging, near-copies fill the bank and
the alternative that matters is pruned (MRCLAM-like simulation, seed 13: four
hypotheses within 5 cm of each other when a sighting of an unmapped tube was matched
to a mapped one; its "new landmark" child ranked fifth and was pruned). Merged only
after the K were chosen, they still took the places (seed 33: at 83.8 s four of the
eight went to children merged right after, and the right one, tube 4 as a new
landmark instead of its neighbour 0.7 m away, ranked tenth; the map stayed turned by
10°, 0.59 m); variants that differ in a provisional landmark alone crowded it out a
scan later. The better score is kept.

The run's estimate is the best hypothesis at the end,
with its whole history: pose rows and map snapshots live in a tree of segments shared
by the hypotheses that descend from a common parent (no copying of the past).

Cox & Hingorani (1996) and Reid (1979) for multiple hypothesis tracking; in SLAM the
idea of per-hypothesis association is FastSLAM's (Montemerlo et al. 2003), here with
a handful of full EKFs.
"""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np

from ..geometry import wrap_angle
from .ekf import EkfSlam, decision_ids, mahal2

__all__ = ["HypothesisBank", "drive_bank"]

_LOG_2PI = math.log(2.0 * math.pi)


class _Segment:
    """Pose rows, snapshots and (when kept) per-scan decisions since a branch;
    ``parent`` holds the earlier ones."""
    __slots__ = ("parent", "rows", "snaps", "scans")

    def __init__(self, parent):
        self.parent = parent
        self.rows: list = []
        self.snaps: list = []
        self.scans: list = []

    def _chain(self):
        segs = []
        s = self
        while s is not None:
            segs.append(s)
            s = s.parent
        segs.reverse()
        return segs

    def history(self):
        """All rows and snapshots from the root to here, in time order."""
        segs = self._chain()
        return ([r for g in segs for r in g.rows], [x for g in segs for x in g.snaps])

    def scan_history(self):
        """Per scan from the root to here: (landmark id per observation, −1 for none;
        the pose after the update)."""
        return [x for g in self._chain() for x in g.scans]


class _Hyp:
    __slots__ = ("ekf", "score", "seg")

    def __init__(self, ekf, score, seg):
        self.ekf, self.score, self.seg = ekf, score, seg


def _same_estimate(a: EkfSlam, b: EkfSlam, d2_max: float) -> bool:
    """Do ``a`` and ``b`` hold the same confirmed landmarks, with ``b``'s pose and every
    one of them within Mahalanobis d² ``d2_max`` of ``a``'s (in ``a``'s marginals)?
    Provisional landmarks do not count (without ``confirm_after`` every landmark is
    confirmed). Reads the
    pose block and the landmarks' own blocks only, which a deferred predict leaves
    exact (no flush needed)."""
    sa = np.flatnonzero(a.confirmed_mask())
    sb = np.flatnonzero(b.confirmed_mask())
    if sa.size != sb.size or not np.array_equal(a._ids[sa], b._ids[sb]):
        return False
    dp = b._x[:3] - a._x[:3]
    dp[2] = wrap_angle(dp[2])
    P = a._P
    if dp @ np.linalg.solve(P[:3, :3], dp) > d2_max:
        return False
    if sa.size == 0:
        return True
    i, j = 3 + 2 * sa, 3 + 2 * sb
    # 2×2 marginals in closed form (P holds its upper triangle: see ekf's notes)
    d2 = mahal2(P[i, i], P[i, i + 1], P[i + 1, i + 1], b._x[j] - a._x[i],
                b._x[j + 1] - a._x[i + 1])
    return bool(np.all(d2 <= d2_max))


def _slot_assignment(decisions, slot_of):
    """Per observation: landmark slot matched (≥ 0), −1 new/tentative, −2 otherwise."""
    out = []
    for d in decisions:
        if d.kind == "matched":
            out.append(slot_of[d.landmark_id])
        elif d.kind in ("new", "tentative"):
            out.append(-1)
        else:
            out.append(-2)
    return out


class HypothesisBank:
    """Up to ``settings.hypotheses`` EKF-SLAM hypotheses, branched and pruned per scan.

    Parameters
    ----------
    ekf : EkfSlam
        The starting filter (unknown association); it becomes the first hypothesis.

    Attributes
    ----------
    hyps : list
        The hypotheses, best first.
    stats : dict
        ``branch_scans`` (scans with at least one alternative scored),
        ``alternatives`` (scored), ``kept`` (alternatives that survived pruning),
        ``best_changes`` (scans after which the best hypothesis is not the previous
        best continued by its own decisions), ``merged`` (near-copies dropped).
    """

    def __init__(self, ekf: EkfSlam, *, keep_scans: bool = False):
        s = ekf.settings
        self.keep_scans = bool(keep_scans)
        self.k = int(s.hypotheses)
        self.margin = float(s.hypothesis_margin_d2)
        self.log_new = float(s.hypothesis_new_log_density)
        self.merge_d2 = float(s.hypothesis_merge_d2)
        self.gate = s.gate_d2
        self.hyps = [_Hyp(ekf, 0.0, _Segment(None))]
        self.stats = {"branch_scans": 0, "alternatives": 0, "kept": 0, "best_changes": 0,
                      "merged": 0}

    @property
    def best(self) -> EkfSlam:
        """The best hypothesis' filter."""
        return self.hyps[0].ekf

    # the best hypothesis' estimate, read as from an EkfSlam: the bank can stand in
    # for the filter in a closed loop (mission, navigate)
    @property
    def settings(self):
        return self.best.settings

    @property
    def t(self) -> float:
        return self.best.t

    @property
    def pose(self) -> np.ndarray:
        return self.best.pose

    @property
    def pose_cov(self) -> np.ndarray:
        return self.best.pose_cov

    @property
    def counts(self) -> dict:
        return self.best.counts

    @property
    def nis(self):
        return self.best.nis

    @property
    def nis_t(self):
        return self.best.nis_t

    def landmarks(self, include_provisional: bool = False):
        """The best hypothesis' map (see :meth:`EkfSlam.landmarks`)."""
        return self.best.landmarks(include_provisional)

    def predict(self, odom) -> None:
        """Predict every hypothesis with one ODOM record."""
        for h in self.hyps:
            h.ekf.predict(odom)

    def record_row(self, t: float) -> None:
        """Keep every hypothesis' pose row at ``t``."""
        for h in self.hyps:
            e = h.ekf
            h.seg.rows.append((t, e.pose_view.copy(), e.pose_cov_view.copy()))

    def record_snapshot(self, t: float) -> None:
        """Keep every hypothesis' map (ids, means, covariances) at ``t``."""
        for h in self.hyps:
            h.seg.snaps.append((t, *h.ekf.landmarks()))

    def _terms(self, e: EkfSlam, z, ok):
        """d² (k_ok, n) and log det 2πS (n,) before the update; None for an empty map."""
        rows = np.flatnonzero(ok)
        if e._n == 0 or rows.size == 0:
            return rows, None, None
        e._flush()
        _, S, _, _, d2 = e._gate_all(np.ascontiguousarray(z[rows]))
        logdet = np.log(S[:, 0, 0] * S[:, 1, 1] - S[:, 0, 1] * S[:, 1, 0]) + 2 * _LOG_2PI
        return rows, np.asarray(d2), logdet

    def _could_branch(self, d2) -> bool:
        """Conservative: can any observation have an alternative (see the module doc)?"""
        if d2 is None:
            return False
        inside = (d2 < self.gate).sum(axis=1)
        dmin = d2.min(axis=1)
        return bool(((inside >= 2) | ((dmin > self.gate - self.margin)
                                       & (dmin < self.gate))).any())

    def update(self, t: float, z, ids=None) -> None:
        """One scan: update every hypothesis, score and build the children, prune.

        ``ids`` is accepted for EkfSlam's signature and ignored: the bank is for
        unknown association."""
        z = np.asarray(z, dtype=float).reshape(-1, 2)
        ok = z[:, 0] >= self.hyps[0].ekf.settings.min_range_m
        prev_best = self.hyps[0].ekf
        cands = []       # (−score, parent rank, child order, parent, assign or None)
        pres = {}
        own: dict = {}
        branched = False
        for rank, h in enumerate(self.hyps):
            e = h.ekf
            rows, d2, logdet = self._terms(e, z, ok)
            maybe = self._could_branch(d2)
            if maybe:
                pres[rank] = e.copy()
            slot_of = dict(e._slot_of)
            # a sighting of a landmark provisional under the consider update scores as
            # a new landmark's: it has not moved the estimate, and scored as a match a
            # hypothesis gains by splitting one tube's sightings over two copies (the
            # better of two fits per sighting) and the bank fills with duplicates
            prov = e.consider_mask()
            dec = e.update(t, z)
            a = _slot_assignment(dec, slot_of)
            if self.keep_scans:
                own[rank] = (decision_ids(dec, len(z)), e.pose_view.copy())

            def term(r, slot, prov=prov):
                if slot >= 0 and (prov is None or not prov[slot]):
                    return -0.5 * (float(d2[r, slot]) + float(logdet[slot]))
                return self.log_new

            base = h.score + sum(term(r, a[i]) for r, i in enumerate(rows.tolist()))
            # observations dropped for min range: same for every hypothesis, no term
            cands.append((-base, rank, 0, h, None))
            if not maybe:
                continue
            used = {s for s in a if s >= 0}
            order = 1
            for r, i in enumerate(rows.tolist()):
                ai = a[i]
                ref = float(d2[r, ai]) if ai >= 0 else float(d2[r].min())
                alts = [int(b) for b in np.flatnonzero((d2[r] < self.gate)
                                                       & (d2[r] <= ref + self.margin))
                        if b != ai and b not in used]
                if (ai >= 0 and d2[r, ai] > self.gate - self.margin):
                    alts.append(-1)
                for b in alts:
                    f = list(a)
                    f[i] = b
                    sc = base - term(r, ai) + term(r, b)
                    cands.append((-sc, rank, order, h, f))
                    order += 1
                    self.stats["alternatives"] += 1
                    branched = True
        self.stats["branch_scans"] += branched
        if not branched:
            for rank, c in enumerate(cands):
                c[3].score = -c[0]
                if self.keep_scans:
                    c[3].seg.scans.append(own[rank])
            self.hyps.sort(key=lambda h: -h.score)      # stable: rank breaks ties
            if self.merge_d2 > 0 and len(self.hyps) > 1:
                self._merge()
        else:
            self._prune(cands, pres, t, z, own)     # merges as it builds
        self.stats["best_changes"] += self.hyps[0].ekf is not prev_best

    def _merge(self) -> None:
        """Drop each hypothesis that is a near-copy of a better one (see the module doc)."""
        kept: list = []
        for h in self.hyps:
            if not any(_same_estimate(g.ekf, h.ekf, self.merge_d2) for g in kept):
                kept.append(h)
        self.stats["merged"] += len(self.hyps) - len(kept)
        self.hyps = kept

    def _prune(self, cands, pres, t, z, own):
        """Keep the best K distinct candidates; copy and update only those built.

        Candidates are built best first, and one that is a near-copy of a better one
        already kept is dropped at once (see :meth:`_merge`), so near-copies do not
        take the places of the alternatives that differ: measured on a simulated
        MRCLAM recording (seed 33), four of the eight places went to children that
        the merge then dropped, and the right alternative, tenth, was gone."""
        cands.sort(key=lambda c: (c[0], c[1], c[2]))
        last = {c[1]: q for q, c in enumerate(cands) if c[4] is not None}
        out: list = []
        for q, (neg, rank, _, h, f) in enumerate(cands):
            if len(out) == self.k:
                break
            if f is None:
                e = h.ekf
                seg = h.seg if rank not in last else _Segment(h.seg)
                scan = own.get(rank) if self.keep_scans else None
            else:
                # the parent's last child may take its pre-update filter itself
                e = pres[rank] if q == last[rank] else pres[rank].copy()
                dec = e.update(t, z, assign=f)
                seg = _Segment(h.seg)
                scan = ((decision_ids(dec, len(z)), e.pose_view.copy())
                        if self.keep_scans else None)
            if self.merge_d2 > 0 and any(_same_estimate(g.ekf, e, self.merge_d2)
                                         for g in out):
                self.stats["merged"] += 1
                continue
            if f is not None:
                self.stats["kept"] += 1
            if self.keep_scans:
                seg.scans.append(scan)
            out.append(_Hyp(e, -neg, seg))
        self.hyps = out


def drive_bank(ekf: EkfSlam, steps: Iterable, t0: float, snapshot_every: int | None = None):
    """:func:`~.run.drive` with a :class:`HypothesisBank` started from ``ekf``.

    Returns
    -------
    times (T,), poses (T, 3), covs (T, 3, 3), snapshots, bank
        The best hypothesis' whole history (two rows at one time: the later).
    """
    from .run import PredictStep, ScanStep
    bank = HypothesisBank(ekf, keep_scans=True)     # the decisions, for scoring them
    bank.hyps[0].seg.rows.append((t0, ekf.pose_view.copy(), ekf.pose_cov_view.copy()))
    for st in steps:
        if type(st) is PredictStep:
            bank.predict(st.odom)
        elif type(st) is ScanStep:
            bank.update(st.t, st.z)
            if snapshot_every and bank.best.counts["scans"] % snapshot_every == 0:
                bank.record_snapshot(st.t)
        else:
            bank.record_row(st.t)
    rows, snaps = bank.hyps[0].seg.history()
    keep = [j for j in range(len(rows)) if j + 1 == len(rows) or rows[j + 1][0] != rows[j][0]]
    times = np.array([rows[j][0] for j in keep], dtype=float)
    poses = np.array([rows[j][1] for j in keep]).reshape(-1, 3)
    covs = np.array([rows[j][2] for j in keep]).reshape(-1, 3, 3)
    return times, poses, covs, snaps, bank
