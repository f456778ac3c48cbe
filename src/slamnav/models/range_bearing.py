"""Range-bearing sensor model (thesis §2.4): ``h``, its inverse ``g``, and Jacobians.

A measurement is ``z = (range, bearing)``: metres, and radians counter-clockwise from
the sensor's heading, wrapped to [-pi, pi). The sensor may sit off the robot origin at
``offset = (ox, oy, oth)`` in the robot frame; ``None`` means at the origin, aligned.

Scalar functions use :mod:`math` (they are called once per observation in the filter
loop, where numpy's per-call overhead would dominate); ``h_batch`` is vectorised.
"""

from __future__ import annotations

import math

import numpy as np

from slamnav.geometry import wrap_angle

__all__ = ["h", "h_jac", "h_batch", "g", "g_jac", "sensor_pose"]


def _sensor(x, offset):
    """Sensor pose in the world and d(sensor xy)/d(theta_r): (sx, sy, sth, dsx, dsy)."""
    c, s = math.cos(x[2]), math.sin(x[2])
    if offset is None:
        return float(x[0]), float(x[1]), float(x[2]), 0.0, 0.0
    ox, oy = float(offset[0]), float(offset[1])
    return (x[0] + c * ox - s * oy, x[1] + s * ox + c * oy, x[2] + float(offset[2]),
            -s * ox - c * oy, c * ox - s * oy)


def sensor_pose(x, offset=None):
    """World pose of the sensor, ``x ⊕ offset``.

    Parameters
    ----------
    x : ndarray, shape (3,)
        Robot pose (m, m, rad).
    offset : ndarray, shape (3,), optional
        Sensor pose in the robot frame.

    Returns
    -------
    ndarray, shape (3,)
    """
    sx, sy, sth, _, _ = _sensor(x, offset)
    return np.array([sx, sy, wrap_angle(sth)])


def h(x, m, offset=None):
    """Predicted measurement of landmark ``m`` from robot pose ``x``.

    Parameters
    ----------
    x : ndarray, shape (3,)
        Robot pose (m, m, rad).
    m : ndarray, shape (2,)
        Landmark position, m.
    offset : ndarray, shape (3,), optional
        Sensor pose in the robot frame.

    Returns
    -------
    ndarray, shape (2,)
        (range m, bearing rad in [-pi, pi)).

    Examples
    --------
    >>> h(np.array([0.0, 0.0, 0.0]), np.array([3.0, 4.0])).round(4).tolist()
    [5.0, 0.9273]
    """
    sx, sy, sth, _, _ = _sensor(x, offset)
    dx, dy = m[0] - sx, m[1] - sy
    return np.array([math.hypot(dx, dy), wrap_angle(math.atan2(dy, dx) - sth)])


def h_jac(x, m, offset=None):
    """Jacobians of :func:`h`.

    Parameters
    ----------
    x : ndarray, shape (3,)
    m : ndarray, shape (2,)
    offset : ndarray, shape (3,), optional

    Returns
    -------
    H_x : ndarray, shape (2, 3)
        d z / d x_r.
    H_m : ndarray, shape (2, 2)
        d z / d m.
    """
    sx, sy, _, dsx, dsy = _sensor(x, offset)
    dx, dy = m[0] - sx, m[1] - sy
    q = dx * dx + dy * dy
    d = math.sqrt(q)
    hm = np.array([[dx / d, dy / d], [-dy / q, dx / q]])
    hx = np.empty((2, 3))
    hx[:, :2] = -hm
    hx[0, 2] = -(dx * dsx + dy * dsy) / d
    hx[1, 2] = (dy * dsx - dx * dsy) / q - 1.0
    return hx, hm


def h_batch(x, M, offset=None):
    """:func:`h` for many landmarks at once.

    Parameters
    ----------
    x : ndarray, shape (3,)
    M : ndarray, shape (n, 2)
        Landmark positions, m.
    offset : ndarray, shape (3,), optional

    Returns
    -------
    ndarray, shape (n, 2)
        Ranges (m) and wrapped bearings (rad).
    """
    M = np.asarray(M, dtype=float).reshape(-1, 2)
    sx, sy, sth, _, _ = _sensor(x, offset)
    dx, dy = M[:, 0] - sx, M[:, 1] - sy
    out = np.empty((M.shape[0], 2))
    out[:, 0] = np.hypot(dx, dy)
    out[:, 1] = wrap_angle(np.arctan2(dy, dx) - sth)
    return out


def g(x, z, offset=None):
    """Inverse model: landmark position from pose ``x`` and measurement ``z`` (§2.4.2).

    Parameters
    ----------
    x : ndarray, shape (3,)
        Robot pose (m, m, rad).
    z : ndarray, shape (2,)
        (range m, bearing rad).
    offset : ndarray, shape (3,), optional

    Returns
    -------
    ndarray, shape (2,)
        Landmark position, m.

    Examples
    --------
    >>> g(np.array([1.0, 0.0, np.pi / 2]), np.array([2.0, 0.0])).round(6).tolist()
    [1.0, 2.0]
    """
    sx, sy, sth, _, _ = _sensor(x, offset)
    a = z[1] + sth
    return np.array([sx + z[0] * math.cos(a), sy + z[0] * math.sin(a)])


def g_jac(x, z, offset=None):
    """Jacobians of :func:`g` (the thesis' ∇g_xr and ∇g_z).

    Parameters
    ----------
    x : ndarray, shape (3,)
    z : ndarray, shape (2,)
    offset : ndarray, shape (3,), optional

    Returns
    -------
    G_x : ndarray, shape (2, 3)
    G_z : ndarray, shape (2, 2)
    """
    _, _, sth, dsx, dsy = _sensor(x, offset)
    a = z[1] + sth
    c, s = math.cos(a), math.sin(a)
    r = z[0]
    gx = np.array([[1.0, 0.0, dsx - r * s], [0.0, 1.0, dsy + r * c]])
    gz = np.array([[c, -r * s], [s, r * c]])
    return gx, gz
