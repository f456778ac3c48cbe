"""iSAM2 as an online estimator: what the mission drives on with ``slam.backend = "isam2"``.

:class:`OnlineIsam2` has :class:`slamnav.slam.EkfSlam`'s interface as the mission uses
it (``predict``, ``update``, ``pose``, ``pose_cov``, ``landmarks``, ``counts``), over
an :class:`~.backend.Isam2Smoother`:

* every scan is a keyframe, reached by the ODOM increments since the last one,
  composed (:func:`~.graph.compose_increments`' rule);
* one iSAM2 update per scan; the pose is the latest keyframe's estimate composed with
  the odometry since it, its covariance the keyframe's marginal propagated with it;
* with unknown ids an EKF runs beside it as the front-end and names each factor's
  landmark (its "matched" and "new" decisions; sightings of tentative tracks get no
  factor) — the same choice as ``smoother.association = "frontend"`` offline, with one
  EKF: a bank's decisions are only final at the end of a log.

The map (means and marginal covariances) is read from iSAM2 lazily, once per update.
If GTSAM's Cholesky meets an indeterminate system (see :mod:`.backend`), the scans so
far are replayed into a new iSAM2 with QR and the run goes on (``counts`` say so).
Unlike the EKF, a replay of the mission's log with ``--backend isam2`` does not give
the online poses back: the replay's poses are smoothed (every pose given every scan),
these are what the robot knew at the time.
"""

from __future__ import annotations

import numpy as np

from ..config.slam import SlamSettings
from ..geometry.se2 import compose
from ..models.noise import odometry_cov
from ..slam import EkfSlam
from ..slam.ekf import decision_ids
from .backend import Isam2Smoother, qr_fallback
from .graph import compose_step

__all__ = ["OnlineIsam2"]


class OnlineIsam2:
    """Incremental smoothing as a drop-in for the mission's EKF.

    Parameters
    ----------
    settings : SlamSettings
        With the noise resolved (:func:`slamnav.slam.resolve_settings`);
        ``smoother`` sets iSAM2's thresholds and kernel.

    Raises
    ------
    ConfigError
        Without GTSAM (the ``[gtsam]`` extra).
    """

    def __init__(self, settings: SlamSettings):
        self.settings = settings
        self.sm = self._smoother(settings)
        self._hist: list = []          # per scan: (composed increment or None, cov, factors)
        self.front = None if settings.association == "known" else EkfSlam(settings)
        self._noise = settings.odometry_noise.model_dump()
        self._acc = np.zeros(3)
        self._Pacc = np.zeros((3, 3))
        self._n_acc = 0
        self._key_x = np.asarray(settings.initial_pose, float).reshape(3).copy()
        std = np.asarray(settings.initial_pose_std, float)
        self._key_P = np.diag(std ** 2)
        self._map = None
        self.t = 0.0
        self.counts = {"predict": 0, "scans": 0, "obs": 0, "factors_br": 0,
                       "keyframes": 1, "updates": 0,
                       "factorization": settings.smoother.factorization}
        self.nis: list[float] = []        # a smoother has no innovations
        self.nis_t: list[float] = []

    @staticmethod
    def _smoother(settings):
        sm = Isam2Smoother(settings)
        sm.exact_pose = True           # the next keyframe starts from the current estimate
        return sm

    def _apply(self, sm, entry) -> None:
        delta, cov, factors = entry
        if delta is not None:
            sm.add_odometry(delta, cov)
        for j, zz in factors:
            sm.add_observation(j, zz)
        sm.update()

    def _replay_with_qr(self, err) -> None:
        """Every scan so far into a new iSAM2 with QR (slower, stable)."""
        s, note = qr_fallback(self.sm.s, err)
        sm = self._smoother(s)
        for entry in self._hist:
            self._apply(sm, entry)
        self.sm = sm
        self.counts["factorization"] = note

    # ------------------------------------------------------------------ reading
    @property
    def pose(self) -> np.ndarray:
        if not self._n_acc:
            return self._key_x.copy()
        return compose(self._key_x, self._acc)

    @property
    def pose_cov(self) -> np.ndarray:
        if not self._n_acc:
            return self._key_P.copy()
        c = compose_step(self._key_x, self._key_P, self._acc, self._Pacc)[1]
        return 0.5 * (c + c.T)

    def landmarks(self):
        """ids (n,), means (n, 2), covariances (n, 2, 2) of the current estimate."""
        if self._map is None:
            ids = np.array(sorted(self.sm.landmarks), dtype=np.int64)
            isam, m = self.sm.isam, self.sm.m
            means = np.array([np.asarray(isam.calculateEstimatePoint2(m.L(j)), float)
                              for j in ids]).reshape(-1, 2)
            covs = np.array([isam.marginalCovariance(m.L(j)) for j in ids]).reshape(-1, 2, 2)
            self._map = (ids, means, 0.5 * (covs + covs.transpose(0, 2, 1)))
        ids, means, covs = self._map
        return ids.copy(), means.copy(), covs.copy()

    # ------------------------------------------------------------------ steps
    def predict(self, odom) -> None:
        """Compose one ODOM increment into the pending keyframe's."""
        d = np.asarray(odom.delta, float).reshape(3)
        Pd = odom.cov if odom.cov is not None else odometry_cov(d, **self._noise)
        self._acc, self._Pacc = compose_step(self._acc, self._Pacc, d, Pd)
        self._n_acc += 1
        if self.front is not None:
            self.front.predict(odom)
        self.t = float(odom.t)
        self.counts["predict"] += 1

    def update(self, t: float, z, ids=None) -> None:
        """One scan: a keyframe, its range-bearing factors, one iSAM2 update.

        Parameters
        ----------
        t : float
        z : array_like, shape (k, 2)
            (range m, bearing rad) rows.
        ids : array_like of int, optional
            Known association: the landmark id per row (−1: no id, no factor).
        """
        z = np.asarray(z, float).reshape(-1, 2)
        if self.front is not None:
            dec = self.front.update(t, z)
            lid = decision_ids(dec, len(z))
        else:
            lid = (np.full(len(z), -1, dtype=np.int64) if ids is None
                   else np.asarray(ids, dtype=np.int64).reshape(-1))
        delta = cov = None
        if self._n_acc:
            delta, cov = self._acc, 0.5 * (self._Pacc + self._Pacc.T)
            self._acc, self._Pacc, self._n_acc = np.zeros(3), np.zeros((3, 3)), 0
            self.counts["keyframes"] += 1
        keep = z[:, 0] >= self.settings.min_range_m
        factors = [(int(j), zz.copy()) for j, zz in zip(lid[keep], z[keep]) if j >= 0]
        self.counts["factors_br"] += len(factors)
        entry = (delta, cov, factors)
        self._hist.append(entry)
        try:
            self._apply(self.sm, entry)
        except RuntimeError as e:
            self._replay_with_qr(e)
        isam, m = self.sm.isam, self.sm.m
        key = m.X(self.sm.k)
        self._key_x, self._key_P = m.robot(isam.calculateEstimatePose2(key),
                                           isam.marginalCovariance(key))
        self._map = None
        self.t = float(t)
        self.counts["scans"] += 1
        self.counts["obs"] += len(z)
        self.counts["updates"] = self.sm.n_updates
