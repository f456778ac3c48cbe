"""Seeded world generators: :func:`build_world` from a :mod:`slamnav.config.world` kind."""

from __future__ import annotations

import math

import numpy as np

from ..config.world import (ExplicitWorld, LShapeWorld, RandomLandmarksWorld,
                            RandomObstaclesWorld, ThreeWallsWorld, UShapeWorld)
from ..errors import ConfigError
from .core import World

__all__ = ["build_world", "posts_on_segments", "place_discs"]


def posts_on_segments(segments, spacing_m: float) -> np.ndarray:
    """Posts along each segment, both ends included, at most ``spacing_m`` apart.

    Parameters
    ----------
    segments : ndarray, shape (s, 4)
    spacing_m : float

    Returns
    -------
    ndarray, shape (p, 2)
        Posts shared by segments meeting at a point appear once.
    """
    pts = []
    for x1, y1, x2, y2 in np.asarray(segments, float).reshape(-1, 4):
        n = max(1, int(math.ceil(math.hypot(x2 - x1, y2 - y1) / spacing_m - 1e-9)))
        t = np.linspace(0.0, 1.0, n + 1)
        pts.append(np.column_stack([x1 + t * (x2 - x1), y1 + t * (y2 - y1)]))
    if not pts:
        return np.zeros((0, 2))
    allp = np.vstack(pts)
    # drop repeats (shared corners) keeping the first, so ids stay in wall order
    key = np.round(allp, 9)
    _, first = np.unique(key, axis=0, return_index=True)
    return allp[np.sort(first)]


def place_discs(rng: np.random.Generator, n: int, area, radius_range, gap_m: float,
                keepout=(), keepout_radius_m: float = 0.0, max_tries: int = 2000):
    """Rejection-sample n discs in ``area`` with surface gaps >= ``gap_m``.

    Parameters
    ----------
    rng : numpy.random.Generator
    n : int
    area : (xmin, ymin, xmax, ymax)
        Where the centres go, m.
    radius_range : (lo, hi)
        Radii uniform in [lo, hi], m.
    gap_m : float
        Minimum gap between surfaces (centres when radii are 0), m.
    keepout : sequence of (x, y)
        Points the discs keep ``keepout_radius_m`` away from.
    max_tries : int
        Attempts per disc before giving up.

    Returns
    -------
    centres : ndarray, shape (n, 2)
    radii : ndarray, shape (n,)

    Raises
    ------
    ConfigError
        When the discs do not fit.
    """
    xmin, ymin, xmax, ymax = area
    lo, hi = radius_range
    centres = np.zeros((n, 2))
    radii = np.zeros(n)
    ko = np.asarray(keepout, float).reshape(-1, 2)
    batch = 64
    for i in range(n):
        tries = 0
        while True:
            cand = np.column_stack([rng.uniform(xmin, xmax, batch), rng.uniform(ymin, ymax, batch)])
            rad = rng.uniform(lo, hi, batch) if hi > lo else np.full(batch, lo)
            ok = np.ones(batch, bool)
            if i:
                d = np.hypot(cand[:, None, 0] - centres[None, :i, 0],
                             cand[:, None, 1] - centres[None, :i, 1])
                ok &= np.all(d - rad[:, None] - radii[None, :i] >= gap_m, axis=1)
            if len(ko):
                d = np.hypot(cand[:, None, 0] - ko[None, :, 0], cand[:, None, 1] - ko[None, :, 1])
                ok &= np.all(d - rad[:, None] >= keepout_radius_m, axis=1)
            good = np.flatnonzero(ok)
            if len(good):
                centres[i], radii[i] = cand[good[0]], rad[good[0]]
                break
            tries += batch
            if tries >= max_tries:
                raise ConfigError(f"cannot place {n} landmarks/obstacles in area {tuple(area)} "
                                  f"with the required separation (placed {i}); enlarge the "
                                  f"area or lower the count or the separation", key="world")
    return centres, radii


def _bbox(points, margin):
    p = np.asarray(points, float).reshape(-1, 2)
    if not len(p):
        return (-margin, -margin, margin, margin)
    lo, hi = p.min(axis=0) - margin, p.max(axis=0) + margin
    return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))


def _polygon_edges(polys):
    out = [np.hstack([p, np.roll(p, -1, axis=0)]) for p in polys]
    return np.vstack(out) if out else np.zeros((0, 4))


def build_world(settings, rng: np.random.Generator) -> World:
    """Build a world from its settings.

    Parameters
    ----------
    settings : slamnav.config.world.WorldSettings
        Any world kind.
    rng : numpy.random.Generator
        Used by the random kinds only; same seed → same world.

    Returns
    -------
    World
        Landmark ids are 0..n−1: free landmarks / circular obstacles first, then the
        posts on walls and polygon edges in wall order.

    Raises
    ------
    ConfigError
        When random landmarks do not fit the area.
    """
    s = settings
    polys: list[np.ndarray] = []
    if isinstance(s, (RandomLandmarksWorld, RandomObstaclesWorld)):
        if isinstance(s, RandomLandmarksWorld):
            n, gap = s.n, s.min_separation_m
        else:
            n, gap = s.k, s.min_gap_m
        centres, radii = place_discs(rng, n, s.area, s.radius_range_m, gap, s.keepout,
                                     s.keepout_radius_m)
        lm, ids, segs = centres, np.arange(n), np.zeros((0, 4))
        bounds = s.bounds or tuple(float(v) for v in s.area)
        return World(landmarks=lm, landmark_ids=ids, landmark_radii=radii, segments=segs,
                     bounds=bounds)
    if isinstance(s, ThreeWallsWorld):
        xmin, ymin, xmax, ymax = s.area
        w, hgt = xmax - xmin, ymax - ymin
        length = s.wall_fraction * hgt
        segs = []
        for k, frac in enumerate((0.25, 0.5, 0.75)):
            x = xmin + frac * w
            segs.append((x, ymin, x, ymin + length) if k % 2 == 0 else (x, ymax - length, x, ymax))
        segs = np.array(segs)
        lm, radii, ids = np.zeros((0, 2)), np.zeros(0), np.zeros(0, int)
        default_bounds = tuple(float(v) for v in s.area)
    elif isinstance(s, UShapeWorld):
        c, hw = np.asarray(s.centre, float), s.width_m / 2.0
        f = np.array([math.cos(s.opening_rad), math.sin(s.opening_rad)])  # towards the opening
        lat = np.array([-f[1], f[0]])
        a, b = c + hw * lat, c - hw * lat
        segs = np.array([[*a, *b], [*a, *(a + s.depth_m * f)], [*b, *(b + s.depth_m * f)]])
        lm, radii, ids = np.zeros((0, 2)), np.zeros(0), np.zeros(0, int)
        default_bounds = None
    elif isinstance(s, LShapeWorld):
        c = np.asarray(s.corner, float)
        d1 = np.array([math.cos(s.heading_rad), math.sin(s.heading_rad)])
        d2 = np.array([-d1[1], d1[0]])
        segs = np.array([[*c, *(c + s.leg_a_m * d1)], [*c, *(c + s.leg_b_m * d2)]])
        lm, radii, ids = np.zeros((0, 2)), np.zeros(0), np.zeros(0, int)
        default_bounds = None
    elif isinstance(s, ExplicitWorld):
        lm = np.asarray(s.landmarks, float).reshape(-1, 2)
        radii = np.asarray(s.landmark_radii if s.landmark_radii is not None
                           else np.zeros(len(lm)), float)
        ids = np.asarray(s.landmark_ids if s.landmark_ids is not None
                         else np.arange(len(lm)), int)
        segs = np.asarray(s.segments, float).reshape(-1, 4)
        polys = [np.asarray(p, float) for p in s.polygons]
        default_bounds = None
    else:
        raise ConfigError(f"unknown world kind {getattr(s, 'kind', s)!r}", key="world.kind")

    if not isinstance(s, ExplicitWorld) or s.posts:
        posts = posts_on_segments(np.vstack([segs, _polygon_edges(polys)]), s.post_spacing_m)
        start = int(ids.max()) + 1 if len(ids) else 0
        lm = np.vstack([lm, posts])
        radii = np.concatenate([radii, np.zeros(len(posts))])
        ids = np.concatenate([ids, start + np.arange(len(posts))])
    bounds = s.bounds or default_bounds
    if bounds is None:
        pts = [lm + radii[:, None], lm - radii[:, None], segs[:, :2], segs[:, 2:]] + polys
        bounds = _bbox(np.vstack([p.reshape(-1, 2) for p in pts]), s.margin_m)
    return World(landmarks=lm, landmark_ids=ids, landmark_radii=radii, segments=segs,
                 polygons=tuple(polys), bounds=bounds)
