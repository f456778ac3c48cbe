"""Central finite differences, angle-aware, for testing analytic Jacobians."""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from .angles import wrap_angle


def numerical_jacobian(f: Callable, x, eps: float = 1e-6,
                       angle_out: Sequence[int] = ()):
    """Jacobian of ``f`` at ``x`` by central differences.

    Parameters
    ----------
    f : callable
        ``f(x) -> ndarray, shape (m,)``.
    x : ndarray, shape (n,)
    eps : float
        Step.
    angle_out : sequence of int
        Output indices that are angles: their differences are wrapped.

    Returns
    -------
    ndarray, shape (m, n)
    """
    x = np.asarray(x, dtype=float)
    f0 = np.atleast_1d(np.asarray(f(x), dtype=float))
    jac = np.empty((f0.size, x.size))
    idx = list(angle_out)
    for j in range(x.size):
        dx = np.zeros_like(x)
        dx[j] = eps
        d = np.atleast_1d(np.asarray(f(x + dx), float)) - np.atleast_1d(np.asarray(f(x - dx), float))
        if idx:
            d[idx] = wrap_angle(d[idx])
        jac[:, j] = d / (2 * eps)
    return jac
