"""The :class:`World`: landmarks, circular obstacles, walls and polygons (contract C1).

Every obstacle is mappable: a circular obstacle IS a landmark with a radius (its centre
is the landmark), and walls and polygon edges carry posts (point landmarks) placed by
the generators. All queries are vectorised numpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["World", "point_segment_distance", "ray_segment_hits", "ray_circle_hits"]


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def point_segment_distance(points, segments):
    """Distances from points to segments.

    Parameters
    ----------
    points : ndarray, shape (m, 2)
    segments : ndarray, shape (s, 4)
        x1, y1, x2, y2, m.

    Returns
    -------
    ndarray, shape (m, s)
        m.
    """
    p = np.asarray(points, float).reshape(-1, 2)[:, None, :]
    s = np.asarray(segments, float).reshape(-1, 4)[None, :, :]
    a, b = s[..., 0:2], s[..., 2:4]
    ab = b - a
    L2 = np.maximum(np.sum(ab * ab, axis=-1), 1e-300)
    t = np.clip(np.sum((p - a) * ab, axis=-1) / L2, 0.0, 1.0)
    d = p - (a + t[..., None] * ab)
    return np.hypot(d[..., 0], d[..., 1])


def ray_segment_hits(origin, dirs, segments):
    """Distance along each ray to each segment (inf where it misses).

    Parameters
    ----------
    origin : ndarray, shape (2,)
    dirs : ndarray, shape (B, 2)
        Unit directions.
    segments : ndarray, shape (s, 4)

    Returns
    -------
    ndarray, shape (B, s)
        m, >= 0, or inf.
    """
    s = np.asarray(segments, float).reshape(-1, 4)
    ax, ay = s[:, 0] - origin[0], s[:, 1] - origin[1]  # (s,)
    ex, ey = s[:, 2] - s[:, 0], s[:, 3] - s[:, 1]
    dx, dy = dirs[:, 0:1], dirs[:, 1:2]  # (B,1)
    den = _cross(dx, dy, ex, ey)  # (B, s)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = _cross(ax, ay, ex, ey) / den
        u = _cross(ax, ay, dx, dy) / den
    ok = (np.abs(den) > 1e-12) & (t >= 0) & (u >= 0) & (u <= 1)
    return np.where(ok, t, np.inf)


def ray_circle_hits(origin, dirs, centres, radii):
    """Distance along each ray to the first crossing of each circle (inf where it misses).

    A ray starting inside a circle hits it at distance 0.

    Parameters
    ----------
    origin : ndarray, shape (2,)
    dirs : ndarray, shape (B, 2)
        Unit directions.
    centres : ndarray, shape (c, 2)
    radii : ndarray, shape (c,)

    Returns
    -------
    ndarray, shape (B, c)
    """
    c = np.asarray(centres, float).reshape(-1, 2) - origin
    r = np.asarray(radii, float).reshape(-1)
    proj = dirs @ c.T  # (B, c)
    c2 = np.sum(c * c, axis=1)
    disc = proj * proj - (c2 - r * r)
    with np.errstate(invalid="ignore"):
        t = proj - np.sqrt(disc)
    inside = c2 <= r * r
    hit = (disc >= 0) & (t >= 0)
    return np.where(inside[None, :], 0.0, np.where(hit, t, np.inf))


@dataclass(frozen=True, eq=False)
class World:
    """A 2-D world of landmarks and obstacles.

    Attributes
    ----------
    landmarks : ndarray, shape (n, 2)
        Detectable point features (centres of circular ones), m.
    landmark_ids : ndarray, shape (n,), int
        Distinct ids.
    landmark_radii : ndarray, shape (n,)
        0 = point feature; > 0 = pole / trunk / circular obstacle of that radius, m.
    segments : ndarray, shape (s, 4)
        Walls x1, y1, x2, y2, m (zero thickness).
    polygons : tuple of ndarray, shape (v, 2)
        Solid polygons, m.
    bounds : tuple (xmin, ymin, xmax, ymax)
        Extent, m.
    """

    landmarks: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    landmark_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    landmark_radii: np.ndarray = field(default_factory=lambda: np.zeros(0))
    segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    polygons: tuple = ()
    bounds: tuple = (-10.0, -10.0, 10.0, 10.0)

    def __post_init__(self):
        lm = np.asarray(self.landmarks, float).reshape(-1, 2)
        n = lm.shape[0]
        ids = np.asarray(self.landmark_ids, int).reshape(-1) if len(self.landmark_ids) \
            else np.arange(n)
        radii = np.asarray(self.landmark_radii, float).reshape(-1) if len(self.landmark_radii) \
            else np.zeros(n)
        segs = np.asarray(self.segments, float).reshape(-1, 4)
        polys = tuple(np.asarray(p, float).reshape(-1, 2) for p in self.polygons)
        if ids.shape != (n,) or radii.shape != (n,):
            raise ValueError("landmark_ids and landmark_radii need one entry per landmark")
        if len(np.unique(ids)) != n:
            raise ValueError("landmark ids must be distinct")
        if np.any(radii < 0):
            raise ValueError("landmark radii must be >= 0")
        if any(p.shape[0] < 3 for p in polys):
            raise ValueError("a polygon needs at least 3 vertices")
        for name, arr in (("landmarks", lm), ("segments", segs)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be finite")
        for arr in (lm, ids, radii, segs, *polys):
            arr.setflags(write=False)
        object.__setattr__(self, "landmarks", lm)
        object.__setattr__(self, "landmark_ids", ids)
        object.__setattr__(self, "landmark_radii", radii)
        object.__setattr__(self, "segments", segs)
        object.__setattr__(self, "polygons", polys)
        object.__setattr__(self, "bounds", tuple(float(b) for b in self.bounds))

    def __reduce__(self):
        # rebuild through __init__ so the arrays come back read-only (pickle, Dask)
        return (World, (self.landmarks, self.landmark_ids, self.landmark_radii, self.segments,
                        self.polygons, self.bounds))

    # --- derived geometry -----------------------------------------------------------
    @property
    def n_landmarks(self) -> int:
        """Number of landmarks (points, posts and circular obstacles)."""
        return int(self.landmarks.shape[0])

    @property
    def circles(self) -> tuple[np.ndarray, np.ndarray]:
        """Circular obstacles: ``(centres (c,2), radii (c,))`` (landmarks with radius > 0)."""
        k = self.landmark_radii > 0
        return self.landmarks[k], self.landmark_radii[k]

    @property
    def edges(self) -> np.ndarray:
        """Every wall and polygon edge as segments, shape (e, 4)."""
        parts = [self.segments]
        for p in self.polygons:
            parts.append(np.hstack([p, np.roll(p, -1, axis=0)]))
        return np.vstack(parts) if parts else np.zeros((0, 4))

    def landmark_index(self, ids) -> np.ndarray:
        """Row of each id in :attr:`landmarks` (−1 where unknown), shape like ``ids``."""
        lookup = {int(i): k for k, i in enumerate(self.landmark_ids)}
        ids = np.asarray(ids, int)
        return np.vectorize(lambda i: lookup.get(int(i), -1), otypes=[int])(ids) \
            if ids.size else ids.copy()

    # --- queries ---------------------------------------------------------------------
    def inside_polygons(self, points) -> np.ndarray:
        """Whether each point lies inside any polygon (even-odd rule), shape (m,)."""
        p = np.asarray(points, float).reshape(-1, 2)
        inside = np.zeros(p.shape[0], bool)
        for poly in self.polygons:
            a, b = poly, np.roll(poly, -1, axis=0)
            py = p[:, 1:2]
            cond = (a[:, 1] > py) != (b[:, 1] > py)  # (m, v)
            with np.errstate(divide="ignore", invalid="ignore"):
                xint = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
            crossings = np.sum(cond & (p[:, 0:1] < xint), axis=1)
            inside ^= (crossings % 2) == 1
        return inside

    def clearance(self, points) -> np.ndarray:
        """Distance from each point to the nearest obstacle surface.

        Obstacles are the circles (landmarks with radius > 0), the walls and the
        polygons; point landmarks are not obstacles.

        Parameters
        ----------
        points : ndarray, shape (m, 2)

        Returns
        -------
        ndarray, shape (m,)
            m; negative inside a circle or polygon; inf in an empty world.
        """
        p = np.asarray(points, float).reshape(-1, 2)
        best = np.full(p.shape[0], np.inf)
        c, r = self.circles
        if len(r):
            d = np.hypot(p[:, None, 0] - c[None, :, 0], p[:, None, 1] - c[None, :, 1]) - r
            best = np.minimum(best, d.min(axis=1))
        e = self.edges
        if len(e):
            best = np.minimum(best, point_segment_distance(p, e).min(axis=1))
        if self.polygons:
            ins = self.inside_polygons(p)
            best = np.where(ins, -np.abs(best), best)
        return best

    def blocked_many(self, p, targets, ignore=None, tol_m: float = 1e-6) -> np.ndarray:
        """Whether the segment from ``p`` to each target crosses an obstacle.

        A crossing within ``tol_m`` of the target does not count, so a post standing on
        a wall is visible; the circle of landmark ``ignore[k]`` is not an obstacle for
        target k (a pole does not hide its own centre).

        Parameters
        ----------
        p : ndarray, shape (2,)
        targets : ndarray, shape (k, 2)
        ignore : ndarray, shape (k,) of int, optional
            Landmark row to ignore per target (−1 = none).
        tol_m : float

        Returns
        -------
        ndarray, shape (k,), bool
        """
        p = np.asarray(p, float).reshape(2)
        q = np.asarray(targets, float).reshape(-1, 2)
        k = q.shape[0]
        out = np.zeros(k, bool)
        if k == 0:
            return out
        d = q - p
        length = np.hypot(d[:, 0], d[:, 1])
        safe = np.maximum(length, 1e-300)
        u = d / safe[:, None]
        e = self.edges
        if len(e):
            t = ray_segment_hits(p, u, e)  # (k, e)
            out |= np.any(t < (length - tol_m)[:, None], axis=1)
        rows = np.flatnonzero(self.landmark_radii > 0)
        if len(rows):
            c = self.landmarks[rows]
            # distance from each circle centre to each segment p->q_k, shape (k, c)
            # nearest point of each segment p->q_k to each circle centre, shape (k, c)
            tproj = np.clip(u @ (c - p).T, 0.0, np.maximum(length - tol_m, 0.0)[:, None])
            closest = p + tproj[..., None] * u[:, None, :]
            gap = np.hypot(closest[..., 0] - c[None, :, 0], closest[..., 1] - c[None, :, 1])
            hit = gap < self.landmark_radii[rows][None, :]
            if ignore is not None:
                ig = np.asarray(ignore, int).reshape(k)
                hit &= rows[None, :] != ig[:, None]
            out |= np.any(hit, axis=1)
        return out

    def segment_blocked(self, p, q) -> bool:
        """Whether the segment p–q crosses an obstacle (occlusion test).

        Parameters
        ----------
        p, q : ndarray, shape (2,)
            m.

        Returns
        -------
        bool
        """
        return bool(self.blocked_many(p, np.asarray(q, float).reshape(1, 2))[0])

    def raycast(self, origin, angles, max_range_m: float = np.inf,
                point_radius_m: float = 0.0):
        """First obstacle hit by each ray.

        Parameters
        ----------
        origin : ndarray, shape (2,)
        angles : ndarray, shape (B,)
            World-frame ray directions, rad.
        max_range_m : float
            Hits beyond this are misses.
        point_radius_m : float
            Treat landmarks of radius 0 as discs of this radius (reflectors); 0 = ignore.

        Returns
        -------
        ranges : ndarray, shape (B,)
            m; inf where nothing is hit within ``max_range_m``.
        landmark_row : ndarray, shape (B,), int
            Row of the hit landmark (circle or reflector), −1 for a wall/polygon or none.
        """
        origin = np.asarray(origin, float).reshape(2)
        a = np.asarray(angles, float).reshape(-1)
        dirs = np.column_stack([np.cos(a), np.sin(a)])
        best = np.full(a.shape[0], np.inf)
        row = np.full(a.shape[0], -1)
        e = self.edges
        if len(e):
            best = ray_segment_hits(origin, dirs, e).min(axis=1)
        radii = self.landmark_radii.copy()
        if point_radius_m > 0:
            radii[radii == 0] = point_radius_m
        rows = np.flatnonzero(radii > 0)
        if len(rows):
            t = ray_circle_hits(origin, dirs, self.landmarks[rows], radii[rows])
            j = np.argmin(t, axis=1)
            tj = t[np.arange(len(a)), j]
            closer = tj < best
            best = np.where(closer, tj, best)
            row = np.where(closer, rows[j], -1)
        miss = best > max_range_m
        return np.where(miss, np.inf, best), np.where(miss, -1, row)
