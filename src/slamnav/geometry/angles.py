"""The one angle-wrap function of the project."""

from __future__ import annotations

import numpy as np


def wrap_angle(a):
    """Wrap angles to [-pi, pi).

    Parameters
    ----------
    a : float or ndarray
        Angles, radians.

    Returns
    -------
    float or ndarray
        Same shape as ``a``, in [-pi, pi).

    Examples
    --------
    >>> float(wrap_angle(3 * np.pi / 2))
    -1.5707963267948966
    """
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi if np.ndim(a) else \
        float((a + np.pi) % (2.0 * np.pi) - np.pi)


def angle_diff(a, b):
    """``wrap_angle(a - b)``: the signed smallest difference between angles, radians."""
    return wrap_angle(np.asarray(a) - np.asarray(b)) if np.ndim(a) or np.ndim(b) else \
        wrap_angle(a - b)
