"""Pure-pursuit path following (Coulter 1992) with a progress index along the path.

The robot steers along the circular arc through its pose that reaches the point
``lookahead_m`` further along the path than its progress. Progress only moves forward
(it is the arc length of the nearest path point in a window ahead of the last one), so
a path that folds back on itself is not cut short.
"""

from __future__ import annotations

import math

import numpy as np

from ..config.planner import FollowSettings

__all__ = ["PurePursuit", "pursuit_step", "path_arclength", "point_at_arclength"]


def path_arclength(path):
    """Cumulative arc length of a polyline.

    Parameters
    ----------
    path : ndarray, shape (m, 2)
        Metres.

    Returns
    -------
    ndarray, shape (m,)
        ``s[0] = 0``, metres.
    """
    path = np.asarray(path, float).reshape(-1, 2)
    if len(path) == 0:
        return np.zeros(0)
    seg = np.hypot(*np.diff(path, axis=0).T)
    return np.concatenate([[0.0], np.cumsum(seg)])


def point_at_arclength(path, s_cum, s):
    """The point at arc length ``s`` (clamped to the path), shape (2,)."""
    if len(path) == 1 or s <= 0:
        return path[0].copy()
    if s >= s_cum[-1]:
        return path[-1].copy()
    i = int(np.searchsorted(s_cum, s, side="right")) - 1
    i = min(max(i, 0), len(path) - 2)
    ds = s_cum[i + 1] - s_cum[i]
    t = 0.0 if ds <= 0 else (s - s_cum[i]) / ds
    return path[i] + t * (path[i + 1] - path[i])


def _project_ahead(p, path, s_cum, s_prev, window):
    """Arc length of the point of the path nearest to ``p`` among segments in
    ``[s_prev, s_prev + window]``."""
    if len(path) == 1:
        return 0.0
    a, b = path[:-1], path[1:]
    lo = np.searchsorted(s_cum, s_prev, side="right") - 1
    hi = np.searchsorted(s_cum, s_prev + window, side="right")
    lo = int(min(max(lo, 0), len(a) - 1))
    hi = int(min(max(hi, lo + 1), len(a)))
    a, b = a[lo:hi], b[lo:hi]
    d = b - a
    L2 = np.einsum("ij,ij->i", d, d)
    t = np.where(L2 > 0, np.einsum("ij,ij->i", p - a, d) / np.where(L2 > 0, L2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    q = a + t[:, None] * d
    dist = np.hypot(*(q - p).T)
    j = int(np.argmin(dist))
    return float(s_cum[lo + j] + t[j] * math.sqrt(L2[j]))


def pursuit_step(pose, path, progress_s, settings: FollowSettings, s_cum=None):
    """One pure-pursuit command (the pure core of :class:`PurePursuit`).

    Parameters
    ----------
    pose : ndarray, shape (3,)
        Robot pose ``(x, y, theta)``, metres and radians.
    path : ndarray, shape (m, 2)
        The path to follow, metres (m >= 1).
    progress_s : float
        Arc length already covered, metres (0 at the first call).
    settings : FollowSettings
    s_cum : ndarray, shape (m,), optional
        Precomputed :func:`path_arclength` of ``path``.

    Returns
    -------
    v : float
        Forward speed, m/s (>= 0).
    omega : float
        Turn rate, rad/s, counter-clockwise positive, ``|omega| <= max_omega_radps``.
    done : bool
        The robot is within ``goal_tolerance_m`` of the end, having progressed to it.
    progress_s : float
        Updated progress, metres (never decreases).
    """
    path = np.asarray(path, float).reshape(-1, 2)
    if len(path) == 0:
        return 0.0, 0.0, True, float(progress_s)
    if s_cum is None:
        s_cum = path_arclength(path)
    total = float(s_cum[-1])
    x, y, th = (float(v) for v in pose)
    p = np.array([x, y])
    L = settings.lookahead_m
    window = max(2.0 * L, 1.0)
    s_near = _project_ahead(p, path, s_cum, float(progress_s), window)
    prog = min(max(float(progress_s), s_near), total)
    end = path[-1]
    d_end = math.hypot(end[0] - x, end[1] - y)
    near_end = prog >= total - max(L, settings.goal_tolerance_m)
    if d_end <= settings.goal_tolerance_m and near_end:
        return 0.0, 0.0, True, prog
    target = end if (near_end and d_end <= L) else point_at_arclength(path, s_cum, prog + L)
    dx, dy = target[0] - x, target[1] - y
    c, s = math.cos(th), math.sin(th)
    xr, yr = c * dx + s * dy, -s * dx + c * dy
    d = math.hypot(xr, yr)
    if d < 1e-12:
        return 0.0, 0.0, False, prog
    alpha = math.atan2(yr, xr)
    w_max = settings.max_omega_radps
    if abs(alpha) > settings.turn_in_place_rad:
        return 0.0, math.copysign(w_max, alpha), False, prog
    # slow down over the last lookahead so the robot stops at the end
    remaining = (total - prog) + d_end if near_end else total - prog + L
    v = settings.speed_mps * min(1.0, max(remaining / L, 0.0))
    v = max(v, min(settings.min_speed_mps, settings.speed_mps))
    kappa = 2.0 * math.sin(alpha) / d
    omega = v * kappa
    if abs(omega) > w_max:
        # keep the curvature, lower the speed
        v = w_max / abs(kappa)
        omega = math.copysign(w_max, kappa)
    return float(v), float(omega), False, prog


class PurePursuit:
    """Pure-pursuit follower with a forward-only progress index.

    Parameters
    ----------
    settings : FollowSettings, optional
        Defaults if omitted.
    **overrides
        Field overrides, e.g. ``PurePursuit(lookahead_m=0.8, speed_mps=0.5)``.

    Examples
    --------
    >>> pp = PurePursuit(lookahead_m=0.5, speed_mps=0.3)
    >>> v, omega, done = pp.command(np.zeros(3), np.array([[0.0, 0.0], [2.0, 0.0]]))
    >>> round(v, 2), round(omega, 2), done
    (0.3, 0.0, False)
    """

    def __init__(self, settings: FollowSettings | None = None, **overrides):
        base = settings if settings is not None else FollowSettings()
        self.settings = base.model_copy(update=overrides) if overrides else base
        if overrides:  # validate the overrides
            self.settings = FollowSettings.model_validate(self.settings.model_dump())
        self.progress_s = 0.0
        self._path = None
        self._s_cum = None

    def reset(self) -> None:
        """Forget the progress (start the path again)."""
        self.progress_s = 0.0

    def command(self, pose, path):
        """(v, omega, done) for the robot at ``pose`` following ``path``.

        Parameters
        ----------
        pose : ndarray, shape (3,)
            ``(x, y, theta)``, metres, radians.
        path : ndarray, shape (m, 2)
            Metres. A path different from the previous call's restarts the progress.

        Returns
        -------
        v : float
            m/s.
        omega : float
            rad/s.
        done : bool
        """
        path = np.asarray(path, float).reshape(-1, 2)
        if self._path is None or self._path.shape != path.shape or \
                not np.array_equal(self._path, path):
            self._path = path.copy()
            self._s_cum = path_arclength(path)
            self.progress_s = 0.0
        v, omega, done, self.progress_s = pursuit_step(pose, self._path, self.progress_s,
                                                       self.settings, self._s_cum)
        return v, omega, done
