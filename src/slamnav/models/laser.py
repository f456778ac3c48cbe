"""Simulated 2-D laser scanner (contract C3; defaults: SICK LMS 200).

Each beam is ray-cast against the world's walls, polygon edges and circles (landmarks
with a radius), all beams × all obstacles in one numpy expression. Landmarks of radius 0
(posts) are small reflector discs (``reflector_radius_m``) that return a high intensity,
like the reflective tape of the ACFR car park.
"""

from __future__ import annotations

import numpy as np

from ..config.sensor import LaserSettings
from .range_bearing import sensor_pose

__all__ = ["scan", "beam_angles"]


def beam_angles(laser: LaserSettings) -> np.ndarray:
    """Beam directions in the sensor frame, rad, from −fov/2 to +fov/2, shape (B,)."""
    return -0.5 * laser.fov_rad + laser.resolution_rad * np.arange(laser.n_beams)


def scan(rng: np.random.Generator, pose, world, laser: LaserSettings,
         return_intensity: bool = False):
    """One laser scan.

    Parameters
    ----------
    rng : numpy.random.Generator
        The only source of noise (B normals and, with dropout, B uniforms per scan).
    pose : ndarray, shape (3,)
        Robot pose, m and rad (the sensor sits at ``laser``'s offset).
    world : slamnav.world.World
    laser : LaserSettings
    return_intensity : bool
        Also return per-beam intensities.

    Returns
    -------
    angles : ndarray, shape (B,)
        Beam bearings in the sensor frame, rad, counter-clockwise from its heading.
    ranges : ndarray, shape (B,)
        m; ``inf`` where the beam returns nothing (beyond range, below the minimum
        range, or dropped out).
    intensity : ndarray, shape (B,), only with ``return_intensity``
        1.0 where the beam hit a reflector (a landmark of radius 0), else 0.0.
    """
    sp = sensor_pose(np.asarray(pose, float), laser.offset)
    angles = beam_angles(laser)
    n = len(angles)
    noise = rng.standard_normal(n)
    world_angles = sp[2] + angles
    if laser.sigma_bearing_rad > 0:
        world_angles = world_angles + laser.sigma_bearing_rad * rng.standard_normal(n)
    rng_max = laser.range_max_m
    r, row = world.raycast(sp[:2], world_angles, rng_max + 0.5,
                           point_radius_m=laser.reflector_radius_m)
    r = r + laser.sigma_beam_m * noise
    bad = ~np.isfinite(r) | (r > rng_max) | (r < max(laser.min_range_m, 0.0))
    if laser.p_dropout > 0:
        bad |= rng.uniform(size=n) < laser.p_dropout
    r = np.where(bad, np.inf, r)
    if not return_intensity:
        return angles, r
    refl = (row >= 0) & ~bad
    refl[refl] = world.landmark_radii[row[refl]] == 0
    return angles, r, refl.astype(float)
