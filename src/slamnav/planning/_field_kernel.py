"""Compiled repulsive-force loop (numba; optional — the numpy path gives the same numbers
up to rounding). Imported lazily by :mod:`slamnav.planning.potential_field`."""

from __future__ import annotations

import math

import numba


@numba.njit(cache=True, nogil=True, boundscheck=False)
def repulsive_force(x, y, centres, radii, eta, rho0, robot_r, rho_min):
    """Σ −∇U_rep at (x, y) over obstacles (k, 2) within reach; returns (fx, fy)."""
    fx = 0.0
    fy = 0.0
    inv0 = 1.0 / rho0
    for i in range(centres.shape[0]):
        dx = x - centres[i, 0]
        dy = y - centres[i, 1]
        d2 = dx * dx + dy * dy
        reach = radii[i] + robot_r + rho0
        if d2 < reach * reach:
            dist = math.sqrt(d2)
            rho = max(dist - radii[i] - robot_r, rho_min)
            c = eta * (1.0 / rho - inv0) / (rho * rho * max(dist, 1e-300))
            fx += c * dx
            fy += c * dy
    return fx, fy
