"""Navigation on odometry alone: the baseline the mission is compared with.

:class:`DeadReckoner` stands in for :class:`slamnav.slam.EkfSlam` in the mission's
loops (same ``predict`` / ``update`` / ``pose`` / ``pose_cov`` / ``landmarks``): its
pose is the composition of the odometry increments (thesis §2.3, x_r ⊕ x_δ) and never
corrected; its obstacle map is built from the observations projected from that
dead-reckoned pose. So obstacles are placed where the drifting robot believes they are,
and "home" is where it believes it started from.
"""

from __future__ import annotations

import numpy as np

from ..geometry import wrap_angle
from ..models.motion import odometry_predict, odometry_predict_jac
from ..models.noise import odometry_cov
from ..models.range_bearing import g as rb_inverse

__all__ = ["DeadReckoner"]


class DeadReckoner:
    """Pose by odometry composition; map by projecting observations, no correction.

    Parameters
    ----------
    initial_pose : ndarray, shape (3,)
        m, m, rad.
    merge_m : float
        An observation projected within this distance of a mapped point (the nearest)
        refines it by a running mean; otherwise it starts a new point, m.
    offset : ndarray, shape (3,), optional
        Sensor pose in the robot frame.
    noise : dict, optional
        Keyword arguments of :func:`slamnav.models.noise.odometry_cov`, used when an
        odometry record has no covariance.

    Attributes
    ----------
    pose : ndarray, shape (3,)
    pose_cov : ndarray, shape (3, 3)
        The odometry covariance propagated (it only grows).
    """

    def __init__(self, initial_pose, merge_m: float = 0.5, offset=None, noise=None):
        self._x = np.asarray(initial_pose, float).reshape(3).copy()
        self._x[2] = wrap_angle(self._x[2])
        self._P = np.zeros((3, 3))
        self.merge_m = float(merge_m)
        self.offset = None if offset is None else np.asarray(offset, float).reshape(3)
        self._noise = dict(noise or {})
        self._sum = np.zeros((0, 2))
        self._cnt = np.zeros(0, int)
        self._ids = np.zeros(0, np.int64)
        self._by_id: dict[int, int] = {}
        self.t = 0.0
        self.counts = {"predict": 0, "scans": 0, "obs": 0, "matched": 0, "new": 0}
        self.nis: list[float] = []
        self.nis_t: list[float] = []
        self.settings = None

    @property
    def pose(self) -> np.ndarray:
        return self._x.copy()

    @property
    def pose_cov(self) -> np.ndarray:
        return self._P.copy()

    def predict(self, odom) -> None:
        """Compose the odometry increment; propagate its covariance.

        Parameters
        ----------
        odom : slamnav.types.Odom
        """
        d = np.asarray(odom.delta, float).reshape(3)
        Pd = odom.cov if odom.cov is not None else odometry_cov(d, **self._noise)
        Gx, Gd = odometry_predict_jac(self._x, d)
        self._x = np.asarray(odometry_predict(self._x, d), float).reshape(3)
        self._P = Gx @ self._P @ Gx.T + Gd @ np.asarray(Pd, float) @ Gd.T
        self.counts["predict"] += 1
        self.t = float(odom.t)

    def update(self, t: float, z, ids=None) -> list:
        """Project observations from the dead-reckoned pose into the map.

        Parameters
        ----------
        t : float
            s.
        z : ndarray, shape (k, 2)
            Range (m), bearing (rad).
        ids : ndarray, shape (k,), optional
            Known associations (-1 = none: treated as unknown).

        Returns
        -------
        list of int
            The map index each observation went to.
        """
        z = np.asarray(z, float).reshape(-1, 2)
        pts = np.array([rb_inverse(self._x, zi, self.offset) for zi in z],
                       float).reshape(-1, 2)
        out = []
        self.counts["scans"] += 1
        self.counts["obs"] += len(z)
        for k, p in enumerate(pts):
            lid = None if ids is None or int(ids[k]) < 0 else int(ids[k])
            j = self._by_id.get(lid) if lid is not None else None
            if j is None and lid is None and len(self._cnt):
                d = np.hypot(*(self._sum / self._cnt[:, None] - p).T)
                i = int(np.argmin(d))
                if d[i] <= self.merge_m:
                    j = i
            if j is None:
                j = len(self._cnt)
                self._sum = np.vstack([self._sum, p])
                self._cnt = np.append(self._cnt, 1)
                self._ids = np.append(self._ids, lid if lid is not None else j)
                if lid is not None:
                    self._by_id[lid] = j
                self.counts["new"] += 1
            else:
                self._sum[j] += p
                self._cnt[j] += 1
                self.counts["matched"] += 1
            out.append(j)
        self.t = float(t)
        return out

    def landmarks(self):
        """The projected map.

        Returns
        -------
        ids : ndarray, shape (n,) int
        means : ndarray, shape (n, 2)
            m.
        covs : ndarray, shape (n, 2, 2)
            Zeros: dead reckoning has no notion of the map's uncertainty.
        """
        n = len(self._cnt)
        means = self._sum / np.maximum(self._cnt, 1)[:, None] if n else np.zeros((0, 2))
        return self._ids.copy(), means, np.zeros((n, 2, 2))
