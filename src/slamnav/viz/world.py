"""Draw a :class:`slamnav.world.World` on a matplotlib Axes (object API, no pyplot)."""

from __future__ import annotations

import numpy as np


def plot_world(ax, world, *, show_ids: bool = False, show_posts: bool = True,
               landmark_color: str = "tab:green", obstacle_color: str = "0.55",
               wall_color: str = "0.15", label: bool = True):
    """Draw walls, polygons, circular obstacles and point landmarks.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    world : slamnav.world.World
    show_ids : bool
        Write each landmark's id beside it.
    show_posts : bool
        Draw the point landmarks (posts on walls and free points).
    landmark_color, obstacle_color, wall_color : str
        Matplotlib colours.
    label : bool
        Give the artists legend labels.

    Returns
    -------
    list
        The artists added.
    """
    from matplotlib.collections import LineCollection, PatchCollection
    from matplotlib.patches import Circle, Polygon

    artists = []
    if len(world.segments):
        lc = LineCollection(world.segments.reshape(-1, 2, 2), colors=wall_color, linewidths=2.0,
                            label="walls" if label else None, zorder=2)
        ax.add_collection(lc)
        artists.append(lc)
    if world.polygons:
        pc = PatchCollection([Polygon(p, closed=True) for p in world.polygons],
                             facecolor=obstacle_color, edgecolor=wall_color, zorder=2)
        ax.add_collection(pc)
        artists.append(pc)
    centres, radii = world.circles
    if len(radii):
        cc = PatchCollection([Circle(c, r) for c, r in zip(centres, radii)],
                             facecolor=obstacle_color, edgecolor=wall_color, alpha=0.8, zorder=2)
        ax.add_collection(cc)
        artists.append(cc)
    pts = world.landmarks
    if show_posts and len(pts):
        artists.append(ax.scatter(pts[:, 0], pts[:, 1], s=14, marker="+", c=landmark_color,
                                  label="landmarks" if label else None, zorder=3))
    if show_ids:
        for (x, y), i in zip(pts, world.landmark_ids):
            artists.append(ax.annotate(str(int(i)), (x, y), xytext=(2, 2),
                                       textcoords="offset points", fontsize=6))
    xmin, ymin, xmax, ymax = world.bounds
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    return artists


def plot_scan(ax, pose, angles, ranges, offset=None, color: str = "tab:red", **kw):
    """Draw a laser scan's hit points, from the sensor at ``pose ⊕ offset``.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    pose : ndarray, shape (3,)
    angles, ranges : ndarray, shape (B,)
        Sensor-frame bearings (rad) and ranges (m; non-finite = no return).
    offset : ndarray, shape (3,), optional
        Sensor pose in the robot frame.

    Returns
    -------
    matplotlib.collections.PathCollection
    """
    from ..geometry import compose
    sp = np.asarray(pose, float) if offset is None else compose(np.asarray(pose, float),
                                                                 np.asarray(offset, float))
    r = np.asarray(ranges, float)
    ok = np.isfinite(r)
    a = sp[2] + np.asarray(angles, float)[ok]
    return ax.scatter(sp[0] + r[ok] * np.cos(a), sp[1] + r[ok] * np.sin(a), s=3, c=color,
                      **kw)
