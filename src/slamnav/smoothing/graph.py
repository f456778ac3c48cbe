"""The pose-landmark graph of an event log (pure numpy; no GTSAM needed).

Keyframes: the start pose, then one pose per scan (the OBS records of one time) that
follows at least one ODOM. The ODOM increments between two keyframes are composed,
``δ ← δ ⊕ d`` (:func:`slamnav.geometry.se2.compose`), and their covariance propagated
to first order, ``P ← J_a P J_aᵀ + J_b P_d J_bᵀ`` with the Jacobians of the
composition — the same first-order step the EKF's prediction makes, so an odometry
factor between two keyframes carries what the EKF would have predicted between them.
Every ODOM time still gets its row in ``poses.csv``: its keyframe's estimate composed
with the increments since that keyframe (:func:`row_estimates`).

Covariances here are of the vector ``(dx, dy, dθ)`` (the thesis' convention, as in
``ODOM`` records); :mod:`slamnav.smoothing.backend` maps them to GTSAM's tangent space.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..config.slam import SlamSettings
from ..errors import InputError
from ..geometry.se2 import compose, compose_jac
from ..models.noise import odometry_cov
from ..types import Obs, Odom

__all__ = ["PoseGraph", "build_graph", "compose_increments", "compose_step",
           "row_estimates"]


@dataclass
class PoseGraph:
    """Keyframes, composed odometry and range-bearing observations of a log.

    Attributes
    ----------
    key_t : ndarray, shape (K,)
        Keyframe times, s (``key_t[0]`` is the start, as row 0 of ``poses.csv``).
    delta : ndarray, shape (K-1, 3)
        Composed increment from keyframe k to k+1, in the robot frame at k (m, m, rad).
    delta_cov : ndarray, shape (K-1, 3, 3)
        Its covariance, m², m·rad, rad².
    obs_key : ndarray, shape (M,) int
        Keyframe of each observation.
    obs_z : ndarray, shape (M, 2)
        (range m, bearing rad).
    obs_id : ndarray, shape (M,) int
        Landmark id: from the log (known ids) or from an association; -1 = none.
    obs_t : ndarray, shape (M,)
        Time, s.
    scans : list of (key, start, stop)
        Observation rows ``start:stop`` form one scan seen from keyframe ``key``.
    row_t : ndarray, shape (T,)
        Times of the ``poses.csv`` rows (start, then one per ODOM record).
    row_key : ndarray, shape (T,) int
        Keyframe each row is composed from.
    row_delta : ndarray, shape (T, 3)
        Increment from that keyframe to the row's pose.
    row_cov : ndarray, shape (T, 3, 3)
        Its covariance.
    counts : dict
        odom, obs, scans, keyframes, dropped_close.
    """
    key_t: np.ndarray
    delta: np.ndarray
    delta_cov: np.ndarray
    obs_key: np.ndarray
    obs_z: np.ndarray
    obs_id: np.ndarray
    obs_t: np.ndarray
    scans: list
    row_t: np.ndarray
    row_key: np.ndarray
    row_delta: np.ndarray
    row_cov: np.ndarray
    counts: dict = field(default_factory=dict)

    @property
    def n_keys(self) -> int:
        """Number of keyframes K."""
        return int(self.key_t.size)


def compose_step(x, P, d, Pd):
    """``x ⊕ d`` and its covariance to first order, ``J_a P J_aᵀ + J_b P_d J_bᵀ``
    (x and d independent; not symmetrised, callers do that where they store it).

    Parameters
    ----------
    x, d : ndarray, shape (3,)
    P, Pd : ndarray, shape (3, 3)

    Returns
    -------
    ndarray, shape (3,), ndarray, shape (3, 3)
    """
    ja, jb = compose_jac(x, d)
    return compose(x, d), ja @ P @ ja.T + jb @ np.asarray(Pd, float) @ jb.T


def compose_increments(deltas, covs):
    """Compose odometry increments and propagate their covariance to first order.

    Parameters
    ----------
    deltas : ndarray, shape (n, 3)
        Increments, each in the robot frame at the previous pose (m, m, rad).
    covs : ndarray, shape (n, 3, 3)
        Their covariances.

    Returns
    -------
    delta : ndarray, shape (3,)
        ``d_1 ⊕ d_2 ⊕ … ⊕ d_n``.
    cov : ndarray, shape (3, 3)

    Examples
    --------
    >>> d, P = compose_increments(np.array([[1.0, 0, np.pi / 2], [1.0, 0, 0]]),
    ...                           np.zeros((2, 3, 3)))
    >>> np.round(d, 6).tolist()
    [1.0, 1.0, 1.570796]
    """
    acc = np.zeros(3)
    P = np.zeros((3, 3))
    for d, Pd in zip(np.asarray(deltas, float).reshape(-1, 3),
                     np.asarray(covs, float).reshape(-1, 3, 3)):
        acc, P = compose_step(acc, P, d, Pd)
    return acc, 0.5 * (P + P.T)


def build_graph(records, settings: SlamSettings, frontend=None) -> PoseGraph:
    """Keyframes, composed odometry factors and observations from records.

    Parameters
    ----------
    records : sequence of Record
        In time order; PARAM, TRUTH and LANDMARK are ignored.
    settings : SlamSettings
        ``odometry_noise`` for ODOM records without covariance, ``min_range_m``,
        ``association`` (``"known"``: the OBS ids are kept).
    frontend : object, optional
        Called as ``frontend.odom(rec)`` for every ODOM and
        ``frontend.scan(key, t, z, ids) -> ids (k,)`` for every scan; the ids it
        returns replace the log's (an EKF front-end's association).

    Returns
    -------
    PoseGraph

    Raises
    ------
    InputError
        When time goes backwards.
    """
    noise = settings.odometry_noise.model_dump()
    known = settings.association == "known"
    key_t = []
    deltas, dcovs = [], []
    obs_key, obs_z, obs_id, obs_t, scans = [], [], [], [], []
    row_t, row_key, row_delta, row_cov = [], [], [], []
    acc, P = np.zeros(3), np.zeros((3, 3))
    n_acc = 0
    t0 = next((float(r.t) for r in records if getattr(r, "t", None) is not None), 0.0)
    key_t.append(t0)
    row_t.append(t0)
    row_key.append(0)
    row_delta.append(np.zeros(3))
    row_cov.append(np.zeros((3, 3)))
    last_t = -math.inf
    scan_t, scan_z, scan_ids = None, [], []
    counts = {"odom": 0, "obs": 0, "scans": 0, "dropped_close": 0}

    def flush():
        nonlocal scan_t, scan_z, scan_ids, acc, P, n_acc
        if scan_t is None:
            return
        if n_acc:
            key_t.append(scan_t)
            deltas.append(acc)
            dcovs.append(0.5 * (P + P.T))
            # the last ODOM row is this keyframe itself
            row_key[-1] = len(key_t) - 1
            row_delta[-1] = np.zeros(3)
            row_cov[-1] = np.zeros((3, 3))
            acc, P, n_acc = np.zeros(3), np.zeros((3, 3)), 0
        k = len(key_t) - 1
        z = np.asarray(scan_z, float).reshape(-1, 2)
        ids = np.asarray(scan_ids, int)
        if frontend is not None:
            ids = np.asarray(frontend.scan(k, scan_t, z, ids if known else None), int)
        elif not known:
            ids = np.full(len(z), -1)
        keep = z[:, 0] >= settings.min_range_m
        counts["dropped_close"] += int((~keep).sum())
        start = len(obs_z)
        for zi, ii in zip(z[keep], ids[keep]):
            obs_key.append(k)
            obs_z.append(zi)
            obs_id.append(int(ii))
            obs_t.append(scan_t)
        scans.append((k, start, len(obs_z)))
        counts["scans"] += 1
        scan_t, scan_z, scan_ids = None, [], []

    for n, r in enumerate(records):
        if isinstance(r, (Odom, Obs)):
            t = float(r.t)
            if t < last_t:
                raise InputError(f"record {n + 1}: time goes backwards ({t!r} after {last_t!r})")
            last_t = t
        if isinstance(r, Odom):
            flush()
            d = np.asarray(r.delta, float)
            Pd = r.cov if r.cov is not None else odometry_cov(d, **noise)
            acc, P = compose_step(acc, P, d, Pd)
            n_acc += 1
            counts["odom"] += 1
            if frontend is not None:
                frontend.odom(r)
            row_t.append(t)
            row_key.append(len(key_t) - 1)
            row_delta.append(acc.copy())
            row_cov.append(0.5 * (P + P.T))
        elif isinstance(r, Obs):
            if scan_t is not None and float(r.t) != scan_t:
                flush()
            scan_t = float(r.t)
            scan_z.append((r.range, r.bearing))
            scan_ids.append(-1 if r.id is None else int(r.id))
            counts["obs"] += 1
    flush()
    counts["keyframes"] = len(key_t)
    K = len(key_t)
    return PoseGraph(
        key_t=np.asarray(key_t, float),
        delta=np.asarray(deltas, float).reshape(K - 1, 3),
        delta_cov=np.asarray(dcovs, float).reshape(K - 1, 3, 3),
        obs_key=np.asarray(obs_key, int), obs_z=np.asarray(obs_z, float).reshape(-1, 2),
        obs_id=np.asarray(obs_id, int), obs_t=np.asarray(obs_t, float), scans=scans,
        row_t=np.asarray(row_t, float), row_key=np.asarray(row_key, int),
        row_delta=np.asarray(row_delta, float).reshape(-1, 3),
        row_cov=np.asarray(row_cov, float).reshape(-1, 3, 3), counts=counts)


def row_estimates(graph: PoseGraph, key_poses, key_covs):
    """Pose and covariance of every ``poses.csv`` row from the keyframe estimates.

    Row pose = keyframe pose ⊕ increment since it; covariance
    ``J_a Σ_k J_aᵀ + J_b Σ_δ J_bᵀ`` (the keyframe and the later increments are
    independent in the smoother's factorisation up to first order).

    Parameters
    ----------
    graph : PoseGraph
    key_poses : ndarray, shape (K, 3)
    key_covs : ndarray, shape (K, 3, 3)
        Marginal covariances of (x, y, θ), m², rad².

    Returns
    -------
    poses : ndarray, shape (T, 3)
    covs : ndarray, shape (T, 3, 3)
    """
    T = graph.row_t.size
    poses = np.empty((T, 3))
    covs = np.empty((T, 3, 3))
    for i in range(T):
        k, d = graph.row_key[i], graph.row_delta[i]
        x = key_poses[k]
        if not d.any() and not graph.row_cov[i].any():
            poses[i], covs[i] = x, key_covs[k]
            continue
        poses[i], c = compose_step(x, key_covs[k], d, graph.row_cov[i])
        covs[i] = 0.5 * (c + c.T)
    return poses, covs
