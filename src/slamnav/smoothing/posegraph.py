"""A 2-D pose graph read from a file (g2o), solved by batch Levenberg–Marquardt.

The graph is the dict :func:`slamnav.io.g2o.read_g2o` returns: poses and points with
their initial values, ``EDGE_SE2`` (a ``BetweenFactorPose2`` with the edge's
information matrix, as GTSAM's ``readG2o`` makes it), ``EDGE_SE2_XY`` (the point in the
pose's frame, :func:`point_in_pose` — GTSAM's Python API has no stock factor for it, so
a ``CustomFactor`` with the analytic Jacobians) and GTSAM's ``BR`` records (a
``BearingRangeFactor2D``). The gauge is fixed like g2o fixes it: the ``FIX`` vertices,
else the pose with the lowest id, held at its initial value (σ 1e-6).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..config.slam import SlamSettings
from ..errors import InputError
from ..slam import SlamRun
from .backend import _PRIOR_FLOOR, lm_params, require_gtsam, robust, tangent_to_vector

__all__ = ["point_in_pose", "solve_pose_graph"]


def point_in_pose(x, p):
    """A point in the frame of a pose, and its Jacobians.

    Parameters
    ----------
    x : ndarray, shape (3,)
        Pose (x, y, θ), m and rad.
    p : ndarray, shape (2,)
        Point in the world frame, m.

    Returns
    -------
    q : ndarray, shape (2,)
        ``R(θ)ᵀ (p − t)``, m.
    H_x : ndarray, shape (2, 3)
        ∂q/∂ξ for the pose perturbed in its body tangent, ``x · Exp(ξ)`` (GTSAM's
        convention for Pose2).
    H_p : ndarray, shape (2, 2)
        ∂q/∂p = R(θ)ᵀ.

    Examples
    --------
    >>> q, _, _ = point_in_pose(np.array([1.0, 0.0, np.pi / 2]), np.array([1.0, 2.0]))
    >>> np.round(q, 9).tolist()
    [2.0, 0.0]
    """
    c, s = math.cos(x[2]), math.sin(x[2])
    Rt = np.array([[c, s], [-s, c]])
    q = Rt @ (np.asarray(p, float) - np.asarray(x[:2], float))
    H_x = np.array([[-1.0, 0.0, q[1]], [0.0, -1.0, -q[0]]])
    return q, H_x, Rt


def _xy_factor(g, key_x, key_p, measured, noise):
    measured = np.asarray(measured, float)

    def error(this, values, jacobians):
        Y = values.atPose2(this.keys()[0])
        p = np.asarray(values.atPoint2(this.keys()[1]), float).reshape(2)
        q, H_x, H_p = point_in_pose(np.array([Y.x(), Y.y(), Y.theta()]), p)
        if jacobians is not None:
            jacobians[0] = H_x
            jacobians[1] = H_p
        return q - measured

    return g.CustomFactor(noise, [key_x, key_p], error)


def solve_pose_graph(graph: dict, settings: SlamSettings | None = None,
                     source: str | None = None) -> SlamRun:
    """Batch Levenberg–Marquardt over a 2-D pose graph, with marginal covariances.

    Parameters
    ----------
    graph : dict
        As :func:`slamnav.io.g2o.read_g2o` returns it: ``poses`` {id: (3,)}, ``points``
        {id: (2,)}, ``edges`` [(i, j, delta (3,), info (3, 3))], ``point_edges``
        [(i, j, xy (2,), info (2, 2))], ``br_edges`` [(i, j, (bearing, range),
        (σ_b, σ_r))], ``fixed`` [ids].
    settings : SlamSettings, optional
        ``smoother.kernel`` / ``kernel_k`` (on the landmark edges),
        ``smoother.max_iterations`` and ``rel_tol``; the rest is not used.
    source : str, optional
        The file, recorded in the summary.

    Returns
    -------
    SlamRun
        One row per pose vertex in id order, stamped with the vertex id (a g2o graph
        has no times); ``map_ids`` are the point vertex ids.

    Raises
    ------
    ConfigError
        Without GTSAM.
    InputError
        A graph without poses.
    """
    g = require_gtsam()
    s = settings if settings is not None else SlamSettings(backend="batch")
    s = s.model_copy(update={"backend": "batch"})
    sm = s.smoother
    pose_ids = sorted(graph["poses"])
    point_ids = sorted(graph["points"])
    if not pose_ids:
        raise InputError("the graph has no VERTEX_SE2", path=source)
    t0 = time.perf_counter()
    X, L = (lambda i: g.symbol("x", int(i))), (lambda j: g.symbol("l", int(j)))
    fg, vals = g.NonlinearFactorGraph(), g.Values()
    for i in pose_ids:
        vals.insert(X(i), g.Pose2(*graph["poses"][i]))
    for j in point_ids:
        vals.insert(L(j), g.Point2(*graph["points"][j]))
    for i in graph.get("fixed") or [pose_ids[0]]:
        if i in graph["poses"]:
            fg.add(g.PriorFactorPose2(X(i), g.Pose2(*graph["poses"][i]),
                                      g.noiseModel.Isotropic.Sigma(3, _PRIOR_FLOOR)))
        else:
            fg.add(g.PriorFactorPoint2(L(i), g.Point2(*graph["points"][i]),
                                       g.noiseModel.Isotropic.Sigma(2, _PRIOR_FLOOR)))
    for i, j, d, info in graph["edges"]:
        fg.add(g.BetweenFactorPose2(X(i), X(j), g.Pose2(*d),
                                    g.noiseModel.Gaussian.Information(info)))
    for i, j, xy, info in graph["point_edges"]:
        fg.add(_xy_factor(g, X(i), L(j), xy,
                          robust(g, g.noiseModel.Gaussian.Information(info), sm)))
    for i, j, br, sig in graph["br_edges"]:
        fg.add(g.BearingRangeFactor2D(X(i), L(j), g.Rot2(float(br[0])), float(br[1]),
                                      robust(g, g.noiseModel.Diagonal.Sigmas(
                                          np.asarray(sig, float)), sm)))
    opt = g.LevenbergMarquardtOptimizer(fg, vals, lm_params(g, sm))
    res = opt.optimize()
    marg = g.Marginals(fg, res)
    poses = np.empty((len(pose_ids), 3))
    covs = np.empty((len(pose_ids), 3, 3))
    for n, i in enumerate(pose_ids):
        Y = res.atPose2(X(i))
        poses[n] = (Y.x(), Y.y(), Y.theta())
        C = tangent_to_vector(marg.marginalCovariance(X(i)), poses[n, 2])
        covs[n] = 0.5 * (C + C.T)
    means = np.array([np.asarray(res.atPoint2(L(j)), float).reshape(2)
                      for j in point_ids]).reshape(-1, 2)
    mcovs = np.array([marg.marginalCovariance(L(j)) for j in point_ids]).reshape(-1, 2, 2)
    mcovs = 0.5 * (mcovs + mcovs.transpose(0, 2, 1))
    counts = {"poses": len(pose_ids), "landmarks": len(point_ids),
              "edges_se2": len(graph["edges"]), "edges_se2_xy": len(graph["point_edges"]),
              "edges_br": len(graph["br_edges"]),
              "fixed": [int(i) for i in (graph.get("fixed") or [pose_ids[0]])],
              "iterations": int(opt.iterations()), "initial_error": float(fg.error(vals)),
              "final_error": float(fg.error(res))}
    summary = {"counts": counts, "wall_s": time.perf_counter() - t0, "backend": "batch",
               "input": "g2o", "settings": s.model_dump(mode="json"), "mean_nis": None}
    if source is not None:
        summary["graph"] = str(source)
    return SlamRun(times=np.asarray(pose_ids, float), poses=poses, pose_covs=covs,
                   map_ids=np.asarray(point_ids, dtype=int), map_means=means, map_covs=mcovs,
                   nis=np.zeros(0), nis_t=np.zeros(0), counts=counts, settings=s,
                   snapshots=[], summary=summary)
