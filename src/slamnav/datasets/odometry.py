"""Odometry from sampled controls: exact arcs, held between samples, merged into ODOMs.

A dataset's odometry comes as samples of a control (speed and steering for a car,
v and omega for a unicycle) at times ``t_k``, each held until the next sample
(zero-order hold). Every held step is an exact circular arc of length ``s`` turning
``dth``; the arcs between two *cut* times (typically the sensor's scan times) are
composed into one ``ODOM`` increment whose covariance is propagated through the
Jacobians. Cutting at scan times means an observation is always taken at the pose of
an ODOM time, without resampling the controls.

References: J. Guivant, E. Nebot, IEEE T-RA 17(3), 2001 (the Victoria Park car model).
"""

from __future__ import annotations

import numpy as np

from ..geometry import wrap_angle
from ..types import Odom


# ---------------------------------------------------------------- arcs

def arc_increment(s, dth):
    """Increment of an exact circular arc, in the frame at its start.

    Parameters
    ----------
    s : float or ndarray, shape (N,)
        Signed arc length, m (negative = reversing).
    dth : float or ndarray, shape (N,)
        Heading change, rad.

    Returns
    -------
    ndarray, shape (3,) or (N, 3)
        (dx, dy, dth), m and rad.
    """
    s = np.asarray(s, float)
    dth = np.asarray(dth, float)
    sinc, cosc, _, _ = _sinc_cosc(dth)
    return np.stack([s * sinc, s * cosc, dth], axis=-1)


def arc_increment_jac(s, dth):
    """Jacobian of :func:`arc_increment` w.r.t. (s, dth): shape (3, 2) or (N, 3, 2)."""
    s = np.asarray(s, float)
    dth = np.asarray(dth, float)
    sinc, cosc, dsinc, dcosc = _sinc_cosc(dth)
    J = np.zeros(s.shape + (3, 2))
    J[..., 0, 0] = sinc
    J[..., 0, 1] = s * dsinc
    J[..., 1, 0] = cosc
    J[..., 1, 1] = s * dcosc
    J[..., 2, 1] = 1.0
    return J


def _sinc_cosc(u):
    """sin(u)/u, (1-cos u)/u and their derivatives, with series near 0."""
    u = np.asarray(u, float)
    small = np.abs(u) < 1e-4
    us = np.where(small, 1.0, u)
    sinc = np.where(small, 1.0 - u * u / 6.0, np.sin(us) / us)
    cosc = np.where(small, u / 2.0 - u ** 3 / 24.0, (1.0 - np.cos(us)) / us)
    dsinc = np.where(small, -u / 3.0, (us * np.cos(us) - np.sin(us)) / (us * us))
    dcosc = np.where(small, 0.5 - u * u / 8.0,
                     (us * np.sin(us) - (1.0 - np.cos(us))) / (us * us))
    return sinc, cosc, dsinc, dcosc


def first_order_response(t, u, tau_s, initial=None):
    """What a drive with a first-order response does with held commands.

    The actual value follows the command with time constant ``tau_s``
    (du/dt = (command - u) / tau): a step is reached to 63 % after ``tau_s``, so the
    robot turns and drives less than commanded just after every change.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Sample times, s, non-decreasing; each command is held until the next.
    u : ndarray, shape (K,) or (K, m)
        Commands.
    tau_s : float
        Time constant, s; 0 returns ``u`` unchanged.
    initial : array_like, optional
        The response at ``t[0]`` (shape of one row of ``u``); default the first
        command (the drive already executing it). Zeros for a drive at rest.

    Returns
    -------
    ndarray, like ``u``
        The response at the sample times (exact for held commands).
    """
    u = np.asarray(u, float)
    if not tau_s > 0:
        return u.copy()
    a = 1.0 - np.exp(-np.diff(np.asarray(t, float)) / float(tau_s))
    y = np.empty_like(u)
    y[0] = u[0] if initial is None else np.broadcast_to(np.asarray(initial, float), u[0].shape)
    if a.size and np.ptp(a) <= 1e-6 * a[0]:
        # uniform sampling (resampled logs; gains equal to 1e-6): the recursion as a filter
        from scipy.signal import lfilter
        c = float(a[0])
        y[1:], _ = lfilter([c], [1.0, c - 1.0], u[:-1], axis=0, zi=((1.0 - c) * y[:1]))
        return y
    for k in range(1, len(u)):          # uneven sampling: the recursion itself
        y[k] = y[k - 1] + a[k - 1] * (u[k - 1] - y[k - 1])
    return y


# ---------------------------------------------------------------- car model

def car_arc(ve, steer, dt, wheelbase_m, encoder_offset_m):
    """Arc of the rear-axle centre of a car driven by a rear-left encoder wheel.

    The encoder speed ``ve`` is measured ``H = encoder_offset_m`` left of the
    centreline, so the axle-centre speed is ``vc = ve / (1 - tan(steer) H / L)``
    (Guivant & Nebot 2001); the heading rate is ``vc tan(steer) / L``.

    Parameters
    ----------
    ve : ndarray, shape (N,)
        Encoder-wheel speed, m/s (negative = reversing).
    steer : ndarray, shape (N,)
        Steering angle, rad.
    dt : ndarray, shape (N,)
        Step duration, s.
    wheelbase_m, encoder_offset_m : float
        L and H, m.

    Returns
    -------
    s : ndarray, shape (N,)
        Arc length of the axle centre, m.
    dth : ndarray, shape (N,)
        Heading change, rad.
    """
    t = np.tan(steer)
    k = 1.0 - t * encoder_offset_m / wheelbase_m
    vc = ve / k
    s = vc * dt
    return s, s * t / wheelbase_m


def car_arc_jac(ve, steer, dt, wheelbase_m, encoder_offset_m):
    """Jacobian of :func:`car_arc` w.r.t. (ve, steer): shape (N, 2, 2), rows (s, dth)."""
    ve = np.asarray(ve, float)
    steer = np.asarray(steer, float)
    L, H = wheelbase_m, encoder_offset_m
    t = np.tan(steer)
    sec2 = 1.0 + t * t
    k = 1.0 - t * H / L
    vc = ve / k
    dvc_dve = 1.0 / k
    dvc_da = ve * (H / L) * sec2 / (k * k)
    J = np.zeros(ve.shape + (2, 2))
    J[..., 0, 0] = dt * dvc_dve
    J[..., 0, 1] = dt * dvc_da
    J[..., 1, 0] = dt * dvc_dve * t / L
    J[..., 1, 1] = dt * (dvc_da * t + vc * sec2) / L
    return J


def conjugate(delta, offset):
    """Increment of a point rigidly attached at ``offset``: T⁻¹ ⊕ δ ⊕ T.

    Parameters
    ----------
    delta : ndarray, shape (3,) or (N, 3)
        Increment of the vehicle frame, in that frame at the start.
    offset : ndarray, shape (3,)
        T, the attached frame in the vehicle frame (x, y m; theta rad).

    Returns
    -------
    ndarray, same shape as ``delta``
        The attached frame's increment, in the attached frame at the start.
    """
    d = np.asarray(delta, float)
    a, b, phi = (float(v) for v in offset)
    c, s = np.cos(d[..., 2]), np.sin(d[..., 2])
    # δ ⊕ T in the vehicle frame, then seen from T
    px = d[..., 0] + c * a - s * b - a
    py = d[..., 1] + s * a + c * b - b
    cp, sp = np.cos(phi), np.sin(phi)
    return np.stack([cp * px + sp * py, -sp * px + cp * py, d[..., 2]], axis=-1)


def conjugate_jac(delta, offset):
    """Jacobian of :func:`conjugate` w.r.t. ``delta``: shape (3, 3) or (N, 3, 3)."""
    d = np.asarray(delta, float)
    a, b, phi = (float(v) for v in offset)
    c, s = np.cos(d[..., 2]), np.sin(d[..., 2])
    cp, sp = np.cos(phi), np.sin(phi)
    J = np.zeros(d.shape[:-1] + (3, 3))
    dpx = -s * a - c * b
    dpy = c * a - s * b
    J[..., 0, 0] = cp
    J[..., 0, 1] = sp
    J[..., 0, 2] = cp * dpx + sp * dpy
    J[..., 1, 0] = -sp
    J[..., 1, 1] = cp
    J[..., 1, 2] = -sp * dpx + cp * dpy
    J[..., 2, 2] = 1.0
    return J


# ---------------------------------------------------------------- merging

def hold_grid(t_samples, t_cuts, t_start, t_end):
    """Step boundaries for zero-order-hold integration.

    Parameters
    ----------
    t_samples : ndarray, shape (K,)
        Control sample times, s, non-decreasing; ``t_samples[0] <= t_start``.
    t_cuts : ndarray, shape (C,)
        Times at which an ODOM must be emitted, s.
    t_start, t_end : float
        Integrate from ``t_start`` to ``t_end``, s.

    Returns
    -------
    grid : ndarray, shape (G,)
        Sorted unique boundaries from ``t_start`` to ``t_end``.
    sample_index : ndarray, shape (G-1,), int
        For each step ``[grid[i], grid[i+1]]``, the control sample held over it.
    """
    t0 = float(t_start)
    cuts = np.asarray(t_cuts, float)
    cuts = cuts[(cuts > t0) & (cuts <= t_end)]
    samp = np.asarray(t_samples, float)
    samp = samp[(samp > t0) & (samp <= t_end)]
    grid = np.unique(np.concatenate([[t0], samp, cuts, [t_end]]))
    idx = np.searchsorted(np.asarray(t_samples, float), grid[:-1], side="right") - 1
    return grid, idx


def merge_steps(grid, deltas, covs, cut_times, floor_cov=None, offset=None):
    """Compose per-step increments into one ODOM per cut time.

    Parameters
    ----------
    grid : ndarray, shape (G,)
        Step boundaries, s; step i spans ``grid[i]..grid[i+1]``.
    deltas : ndarray, shape (G-1, 3)
        Each step's increment in the vehicle frame at the step's start.
    covs : ndarray, shape (G-1, 3, 3)
        Their covariances (independent between steps).
    cut_times : ndarray, shape (C,)
        Increasing times, each equal to a grid boundary; an ODOM ends at each.
    floor_cov : ndarray, shape (3, 3), optional
        Added to every emitted covariance so it stays positive definite when the
        vehicle stands still.
    offset : ndarray, shape (3,), optional
        Express each increment for a frame rigidly attached at ``offset``
        (:func:`conjugate`), e.g. the laser, so that the estimated pose is that frame.

    Returns
    -------
    list of Odom
        One per cut time, ``delta`` and ``cov`` for the steps since the previous cut.

    Notes
    -----
    The composed increment X = δ₁ ⊕ … ⊕ δ_m has, with respect to step j,
    the Jacobian [[R(θ_{j-1}), rot90(X_xy − p_j)], [0, 0, 1]] where θ_{j-1} and p_j
    are the heading before and the position after step j in the segment's frame; so
    every segment is composed and propagated with vectorised sums.
    """
    grid = np.asarray(grid, float)
    d = np.asarray(deltas, float).reshape(-1, 3)
    Q = np.asarray(covs, float).reshape(-1, 3, 3)
    cut_times = np.asarray(cut_times, float)
    n = len(d)
    # global chain in the odometry frame (heading unwrapped)
    th_after = np.cumsum(d[:, 2])
    th_before = th_after - d[:, 2]
    c, s = np.cos(th_before), np.sin(th_before)
    step_xy = np.stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1]], axis=1)
    p_after = np.cumsum(step_xy, axis=0)
    # segment k covers steps [start_k, end_k)
    ends = np.searchsorted(grid, cut_times, side="left")
    if len(ends) and not np.allclose(grid[np.minimum(ends, len(grid) - 1)], cut_times,
                                     rtol=0, atol=1e-9):
        raise ValueError("every cut time must be a grid boundary")
    starts = np.concatenate([[0], ends[:-1]])
    seg = np.searchsorted(ends, np.arange(n), side="right")  # segment of each step
    valid = seg < len(ends)
    # segment start values
    th0 = np.where(starts > 0, th_after[np.maximum(starts - 1, 0)], 0.0)
    p0 = np.where((starts > 0)[:, None], p_after[np.maximum(starts - 1, 0)], 0.0)
    th1 = np.where(ends > 0, th_after[np.maximum(ends - 1, 0)], 0.0)
    p1 = np.where((ends > 0)[:, None], p_after[np.maximum(ends - 1, 0)], 0.0)
    c0, s0 = np.cos(th0), np.sin(th0)
    dp = p1 - p0
    rel = np.stack([c0 * dp[:, 0] + s0 * dp[:, 1], -s0 * dp[:, 0] + c0 * dp[:, 1],
                    th1 - th0], axis=1)
    # per-step Jacobians in their segment's frame
    sj = np.where(valid, seg, 0)
    a = th_before - th0[sj]
    ca, sa = np.cos(a), np.sin(a)
    r = p1[sj] - p_after  # X - p_j in the odometry frame, rotated into the segment frame
    rx = c0[sj] * r[:, 0] + s0[sj] * r[:, 1]
    ry = -s0[sj] * r[:, 0] + c0[sj] * r[:, 1]
    J = np.zeros((n, 3, 3))
    J[:, 0, 0], J[:, 0, 1], J[:, 0, 2] = ca, -sa, -ry
    J[:, 1, 0], J[:, 1, 1], J[:, 1, 2] = sa, ca, rx
    J[:, 2, 2] = 1.0
    contrib = J @ Q @ J.transpose(0, 2, 1)
    # segments are contiguous and non-empty (cut times are distinct grid boundaries)
    P = np.add.reduceat(contrib[:ends[-1]], starts, axis=0) if len(ends) else \
        np.zeros((0, 3, 3))
    if offset is not None:
        Jc = conjugate_jac(rel, offset)
        rel = conjugate(rel, offset)
        P = Jc @ P @ Jc.transpose(0, 2, 1)
    if floor_cov is not None:
        P = P + np.asarray(floor_cov, float)
    P = 0.5 * (P + np.transpose(P, (0, 2, 1)))
    rel[:, 2] = wrap_angle(rel[:, 2])
    return [Odom(t, rel[k].copy(), P[k].copy()) for k, t in enumerate(cut_times.tolist())]


def fill_cuts(cuts, t0, t_end, max_interval_s):
    """Cut times plus extra ones so no ODOM spans more than ``max_interval_s``.

    Returns
    -------
    ndarray, shape (C,)
        Sorted unique times in (t0, t_end], always ending with ``t_end``.
    """
    cuts = np.asarray(cuts, float)
    cuts = np.unique(np.concatenate([cuts[(cuts > t0) & (cuts <= t_end)], [t_end]]))
    bounds = np.concatenate([[t0], cuts])
    gaps = np.diff(bounds)
    extra = []
    for k in np.flatnonzero(gaps > max_interval_s):
        m = int(np.ceil(gaps[k] / max_interval_s))
        extra.append(bounds[k] + gaps[k] * np.arange(1, m) / m)
    if extra:
        cuts = np.unique(np.concatenate([cuts] + extra))
    return cuts


def dead_reckoning(start_pose, odoms):
    """Compose ODOM increments from a start pose.

    Parameters
    ----------
    start_pose : ndarray, shape (3,)
    odoms : list of Odom

    Returns
    -------
    t : ndarray, shape (T,)
        ODOM times (without the start).
    poses : ndarray, shape (T, 3)
    """
    x, y, th = (float(v) for v in start_pose)
    ts, out = [], []
    for o in odoms:
        dx, dy, dth = o.delta
        c, s = np.cos(th), np.sin(th)
        x, y, th = x + c * dx - s * dy, y + s * dx + c * dy, th + dth
        ts.append(o.t)
        out.append((x, y, th))
    P = np.asarray(out, float).reshape(-1, 3)
    P[:, 2] = wrap_angle(P[:, 2])
    return np.asarray(ts, float), P
