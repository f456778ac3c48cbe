"""The scale that ranges and odometry cannot tell apart, kept where the priors put it.

With both a range-scale state s (range = (1 + s)·distance + b) and a speed-scale
state v (every increment's (dx, dy) read as (1 + v)·(dx, dy)), a world 1 + β times
larger about the start, read with

    s' = (1 + s) / (1 + β) − 1,   v' = (1 + v)(1 + β) − 1,

explains every range, bearing and increment exactly as the estimate does (headings,
the range bias b and the turn scales unchanged): only (1 + s)(1 + v) is observable.
Along that orbit the posterior is therefore the priors' alone, N(0, σ_s²) on s times
N(0, σ_v²) on v. The linearised EKF does not keep to that: its Jacobians are taken at
estimates that move, so it gains information along the orbit and drifts along it
(simulated drive, ranges 1.08 × long: each scale's σ 0.033 → 0.011 from 450 to 4,500
steps while the split went 1.05/1.04 → 1.14/0.95; Dataset 2 robot 5: 1.121/0.927 ±
0.011 where Vicon says 0.994/1.043; FEJ does not stop it). It is the heading's
problem (Huang, Mourikis & Roumeliotis 2008, 2010) for the scale.

:func:`fix_scale_gauge` takes the estimate to the priors' optimum on its orbit (the
exact transformation; P carried by its Jacobian) and gives back the information the
filter cannot have: P ← P + α n nᵀ, n the orbit's direction, α such that nᵀP⁻¹n (the
precision along the orbit, from one solve with P) equals the priors' own. The range and bearing
predictions and the product (1 + s)(1 + v) are unchanged by it.

Exact only without a sensor offset (an offset is not scaled) and with the start pose
known (the orbit scales about it); :class:`~.ekf.EkfSlam` applies it only then.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["orbit", "orbit_direction", "prior_split", "fix_scale_gauge"]


def orbit(x, pos, js, jv, p0, beta):
    """The state moved by β along its scale orbit, and that map's Jacobian.

    Parameters
    ----------
    x : ndarray (N,)
        State; ``pos`` the indices of every position's x (its y follows), ``js`` and
        ``jv`` those of s and v, ``p0`` (2,) the start position (the fixed point).
    beta : float
        The world is 1 + β times larger.

    Returns
    -------
    (x', d): the moved state, and the Jacobian ∂x'/∂x, which is diagonal (d, (N,)):
    1 + β on the positions, 1/(1 + β) on s, 1 + β on v, 1 elsewhere.
    """
    x2 = np.array(x, dtype=float, copy=True)
    return x2, _orbit_in_place(x2, pos, js, jv, p0, 1.0 + beta)


def _orbit_in_place(x, pos, js, jv, p0, u):
    """:func:`orbit` with u = 1 + β, writing ``x``; returns the Jacobian's diagonal."""
    d = np.ones(len(x))
    for k in (0, 1):
        x[pos + k] = p0[k] + u * (x[pos + k] - p0[k])
        d[pos + k] = u
    x[js] = (1.0 + x[js]) / u - 1.0
    x[jv] = (1.0 + x[jv]) * u - 1.0
    d[js], d[jv] = 1.0 / u, u
    return d


def orbit_direction(x, pos, js, jv, p0):
    """n = ∂ orbit(x, β) / ∂β at β = 0: p − p0 on every position, −(1 + s) on s,
    1 + v on v, 0 elsewhere (the heading, the bias, the turn scales)."""
    n = np.zeros(len(x))
    n[pos] = x[pos] - p0[0]
    n[pos + 1] = x[pos + 1] - p0[1]
    n[js] = -(1.0 + x[js])
    n[jv] = 1.0 + x[jv]
    return n


def prior_split(s, v, sd_s, sd_v, iters: int = 6):
    """The β that takes (s, v) to the priors' optimum on their orbit, and the priors'
    precision along the orbit there.

    Minimises f(u) = (a/u − 1)²/σ_s² + (b·u − 1)²/σ_v² (a = 1 + s, b = 1 + v,
    u = 1 + β: −2 log of the two priors along the orbit) by Newton's method from the
    log-space optimum. The precision is the Gauss–Newton one at the optimum,
    c₀ = (1 + s')²/σ_s² + (1 + v')²/σ_v² (the priors' information along
    :func:`orbit_direction`).

    Returns
    -------
    (beta, c0) : float, float; (None, None) when 1 + s or 1 + v is not positive
    (a filter that diverged: nothing to split)
    """
    a, b = 1.0 + float(s), 1.0 + float(v)
    if not (a > 0.0 and b > 0.0 and math.isfinite(a * b)):
        return None, None
    ws, wv = 1.0 / (sd_s * sd_s), 1.0 / (sd_v * sd_v)
    # log space: log(1+s') = log(ab)·σ_s²/(σ_s² + σ_v²), u = a/(1+s')
    u = a / math.exp(math.log(a * b) * wv / (ws + wv))
    for _ in range(iters):
        r = a / u - 1.0
        g = -2.0 * ws * r * a / (u * u) + 2.0 * wv * b * (b * u - 1.0)
        h = 2.0 * ws * a * (3.0 * a - 2.0 * u) / u ** 4 + 2.0 * wv * b * b
        if not h > 0.0:
            break
        step = g / h
        u -= step
        if abs(step) < 1e-15:
            break
    s2, v2 = a / u, b * u
    return u - 1.0, ws * s2 * s2 + wv * v2 * v2


def fix_scale_gauge(x, P, pos, js, jv, p0, sd_s, sd_v):
    """In place: x to the priors' optimum on its scale orbit, P carried there and its
    information along the orbit set to the priors' (never raised).

    Parameters
    ----------
    x : ndarray (N,), P : ndarray (N, N)
        The active state and its covariance, the whole matrix (both triangles).
    pos, js, jv, p0 : as in :func:`orbit`.
    sd_s, sd_v : float
        The priors' σ of s and v.

    Returns
    -------
    (beta, alpha) : the step along the orbit and the variance given back along n
    (0 when the filter had no excess, or nᵀP⁻¹n is not positive); alpha is None when
    nothing was done to P (it is singular: carried but not corrected; or 1 + s or
    1 + v was not positive: nothing done at all).
    """
    beta, c0 = prior_split(x[js], x[jv], sd_s, sd_v)
    if beta is None:
        return 0.0, None
    d = _orbit_in_place(x, pos, js, jv, p0, 1.0 + beta)     # no copies: every scan
    P *= np.outer(d, d)         # d_i d_j = d_j d_i exactly: P stays symmetric to the bit
    n = orbit_direction(x, pos, js, jv, p0)
    try:
        c = float(n @ np.linalg.solve(P, n))     # a singular P raises; no errstate (slow)
    except np.linalg.LinAlgError:
        return beta, None
    if not (math.isfinite(c) and c > c0):
        return beta, 0.0
    alpha = 1.0 / c0 - 1.0 / c
    P += alpha * np.outer(n, n)
    return beta, alpha
