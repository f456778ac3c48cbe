"""Simulated landmark observations (contract C3).

:func:`observe` draws one scan of range-bearing observations of a :class:`World`:
field of view, min/max range, occlusion, detection probability, Gaussian noise and
Poisson clutter. With :class:`~slamnav.config.sensor.LaserSettings` it simulates the
laser scan and runs the feature extractor instead, so both sensors feed the filter the
same way.
"""

from __future__ import annotations

import numpy as np

from ..config.sensor import LaserSettings, RangeBearingSettings
from ..geometry import wrap_angle
from .range_bearing import h_batch, sensor_pose

__all__ = ["observe", "observe_laser", "visible", "associate_features"]


def visible(pose, world, sensor: RangeBearingSettings) -> tuple[np.ndarray, np.ndarray]:
    """Which landmarks the sensor can see, and their true measurements.

    Parameters
    ----------
    pose : ndarray, shape (3,)
        Robot pose, m and rad.
    world : slamnav.world.World
    sensor : RangeBearingSettings

    Returns
    -------
    mask : ndarray, shape (n,), bool
        In the field of view, in range, and (with ``occlusion``) not hidden.
    z_true : ndarray, shape (n, 2)
        Noise-free (range, bearing) of every landmark.
    """
    pose = np.asarray(pose, float)
    n = world.n_landmarks
    if n == 0:
        return np.zeros(0, bool), np.zeros((0, 2))
    off = sensor.offset
    z = h_batch(pose, world.landmarks, off)
    mask = (z[:, 0] >= sensor.min_range_m) & (z[:, 0] <= sensor.max_range_m)
    if sensor.fov_rad < 2 * np.pi:
        mask &= np.abs(z[:, 1]) <= 0.5 * sensor.fov_rad
    if sensor.occlusion and np.any(mask):
        rows = np.flatnonzero(mask)
        sp = sensor_pose(pose, off)[:2]
        mask[rows] = ~world.blocked_many(sp, world.landmarks[rows], ignore=rows)
    return mask, z


def observe(rng: np.random.Generator, pose, world, sensor):
    """One scan of observations.

    Parameters
    ----------
    rng : numpy.random.Generator
        The only source of randomness.
    pose : ndarray, shape (3,)
        True robot pose, m and rad.
    world : slamnav.world.World
    sensor : RangeBearingSettings or LaserSettings

    Returns
    -------
    z : ndarray, shape (k, 2)
        (range m, bearing rad in [-pi, pi)) from the sensor, bearing counter-clockwise
        from the sensor's heading; in random order.
    ids : ndarray, shape (k,), int
        True landmark id of each observation, −1 for a false alarm (for scoring and
        known-association runs only).
    """
    if isinstance(sensor, LaserSettings):
        z, ids, _, _, _ = observe_laser(rng, pose, world, sensor)
        return z, ids
    mask, z_true = visible(pose, world, sensor)
    rows = np.flatnonzero(mask)
    if sensor.p_detect < 1.0 and len(rows):
        rows = rows[rng.uniform(size=len(rows)) < sensor.p_detect]
    z = z_true[rows].copy()
    if len(rows):
        z[:, 0] += sensor.sigma_range_m * rng.standard_normal(len(rows))
        z[:, 1] += sensor.sigma_bearing_rad * rng.standard_normal(len(rows))
        z[:, 0] = np.abs(z[:, 0])  # a range stays positive (reflect, not clip)
    ids = world.landmark_ids[rows].astype(int)
    if sensor.false_alarms_per_scan > 0:
        k = int(rng.poisson(sensor.false_alarms_per_scan))
        if k:
            half = 0.5 * min(sensor.fov_rad, 2 * np.pi)
            fa = np.column_stack([rng.uniform(sensor.min_range_m, sensor.max_range_m, k),
                                  rng.uniform(-half, half, k)])
            z = np.vstack([z, fa])
            ids = np.concatenate([ids, np.full(k, -1)])
    if len(z):
        z[:, 1] = wrap_angle(z[:, 1])
        order = rng.permutation(len(z))
        z, ids = z[order], ids[order]
    return z.reshape(-1, 2), ids.astype(int)


def observe_laser(rng: np.random.Generator, pose, world, laser: LaserSettings):
    """One laser scan, its point features and their true ids (keeps the raw scan).

    Parameters
    ----------
    rng : numpy.random.Generator
    pose : ndarray, shape (3,)
        True robot pose.
    world : slamnav.world.World
    laser : LaserSettings

    Returns
    -------
    z : ndarray, shape (k, 2)
        Extracted (range, bearing) features, in beam order.
    ids : ndarray, shape (k,), int
        True id of each feature, −1 for a spurious one (:func:`associate_features`).
    angles, ranges, intensity : ndarray, shape (B,)
        The raw scan (:func:`slamnav.models.laser.scan`; inf = no return).
    """
    from .features import extract_point_features
    from .laser import scan
    angles, ranges, inten = scan(rng, pose, world, laser, return_intensity=True)
    z = extract_point_features(angles, ranges, laser, intensity=inten)
    return z, associate_features(pose, world, laser, z), angles, ranges, inten


def associate_features(pose, world, sensor: LaserSettings, z, gate_m: float | None = None):
    """True id of each extracted laser feature: the nearest landmark within a gate.

    Parameters
    ----------
    pose : ndarray, shape (3,)
        True pose.
    world : slamnav.world.World
    sensor : LaserSettings
    z : ndarray, shape (k, 2)
        Extracted (range, bearing).
    gate_m : float, optional
        Largest distance between a feature and its landmark, m; default 3σ of the
        feature's position plus the reflector radius.

    Returns
    -------
    ndarray, shape (k,), int
        Landmark ids, −1 where no landmark is near (a spurious feature).
    """
    z = np.asarray(z, float).reshape(-1, 2)
    if not len(z) or not world.n_landmarks:
        return np.full(len(z), -1, int)
    sp = sensor_pose(np.asarray(pose, float), sensor.offset)
    a = sp[2] + z[:, 1]
    pts = sp[:2] + z[:, :1] * np.column_stack([np.cos(a), np.sin(a)])
    d = np.hypot(pts[:, None, 0] - world.landmarks[None, :, 0],
                 pts[:, None, 1] - world.landmarks[None, :, 1])
    j = np.argmin(d, axis=1)
    if gate_m is None:
        gate = 3.0 * (sensor.feature_sigma_range_m + z[:, 0] * sensor.feature_sigma_bearing_rad) \
            + sensor.reflector_radius_m
    else:
        gate = np.full(len(z), gate_m)
    return np.where(d[np.arange(len(z)), j] <= gate, world.landmark_ids[j], -1).astype(int)
