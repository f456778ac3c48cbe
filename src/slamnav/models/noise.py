"""Odometry noise that scales with the motion (the thesis' P_delta).

The standard deviations grow with the distance travelled and the angle turned; they
depend on |motion| only, so reversing gets the same uncertainty as driving forward
while the increment itself keeps its sign.
"""

from __future__ import annotations

import numpy as np


def odometry_cov(delta, sigma_xy_per_m: float = 0.05, sigma_th_per_rad: float = 0.05,
                 sigma_th_per_m: float = 0.01, floor_xy_m: float = 1e-4,
                 floor_th_rad: float = 1e-4):
    """Covariance P_delta of an odometry increment.

    Parameters
    ----------
    delta : ndarray, shape (3,)
        (dx, dy, dth) in the robot frame, m and rad.
    sigma_xy_per_m : float
        Translational std per metre travelled (along and across track).
    sigma_th_per_rad : float
        Heading std per radian turned.
    sigma_th_per_m : float
        Heading std per metre travelled (drift).
    floor_xy_m, floor_th_rad : float
        Standard-deviation floors, so a stationary step keeps P_delta positive definite.

    Returns
    -------
    ndarray, shape (3, 3)
        Diagonal covariance, m² and rad².

    Examples
    --------
    >>> c = odometry_cov(np.array([1.0, 0.0, 0.0]))
    >>> bool(np.allclose(c, odometry_cov(np.array([-1.0, 0.0, 0.0]))))
    True
    """
    d = float(np.hypot(delta[0], delta[1]))
    a = abs(float(delta[2]))
    sxy = sigma_xy_per_m * d + floor_xy_m
    sth = sigma_th_per_rad * a + sigma_th_per_m * d + floor_th_rad
    return np.diag([sxy * sxy, sxy * sxy, sth * sth])
