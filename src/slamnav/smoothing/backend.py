"""Smoothing back-ends on GTSAM: batch Levenberg–Marquardt and incremental iSAM2.

The graph (:mod:`.graph`) has one Pose2 per keyframe and one Point2 per landmark:

* a prior on the first pose (``initial_pose``, ``initial_pose_std`` floored at 1e-6);
* a ``BetweenFactorPose2`` per composed odometry increment;
* a ``BearingRangeFactor2D`` per observation, optionally inside a Huber or Cauchy
  kernel (``smoother.kernel``);
* with ``range_bias_std_m`` > 0, one more variable b (the sensor's range bias, a
  double with a prior N(0, σ²)), and each observation is two factors instead, GTSAM's
  ``BearingFactor2D`` and ``RangeFactorWithTransformBias2D`` (range + b), each in the
  robust kernel. (A Python ``CustomFactor`` was 25–45× slower here: inside the
  optimiser every call copies the whole ``Values``, so a pass costs O(N²).)

Sensor offset S (``sensor_offset``): the variables are the SENSOR poses Y = X·S, so
the stock range-bearing factor applies unchanged; an increment D between robot poses
is S⁻¹·D·S between sensor poses, its tangent covariance mapped by Ad(S⁻¹), and the
results are mapped back, X = Y·S⁻¹ with Σ_X = Ad(S) Σ_Y Ad(S)ᵀ. Exact, no custom factor.

Covariances: the log's are of the vector (dx, dy, dθ) of an increment; GTSAM's are in
the body-frame tangent space at the value (X·Exp(ξ)), so ξ_xy = R(θ)ᵀ δxy to first
order. :func:`vector_to_tangent` and :func:`tangent_to_vector` make the two maps.

GTSAM is imported lazily: without the ``gtsam`` extra every entry point raises a
ConfigError naming it.
"""

from __future__ import annotations

import math
import re
import time

import numpy as np

from ..config.slam import SlamSettings, chi2_2_quantile
from ..errors import ConfigError, InputError
from ..geometry import wrap_angle
from ..geometry.se2 import compose, compose_jac
from ..models.range_bearing import h_jac
from ..slam import EkfSlam, SlamRun, resolve_settings
from ..slam.ekf import decision_ids
from ..types import Obs
from .graph import PoseGraph, build_graph, row_estimates

__all__ = ["require_gtsam", "run_smoother", "Isam2Smoother", "adjoint", "vector_to_tangent",
           "tangent_to_vector", "EkfFrontend", "robust", "lm_params"]

_PRIOR_FLOOR = 1e-6


def require_gtsam():
    """Import GTSAM or raise ConfigError naming the extra."""
    try:
        import gtsam
    except ImportError:
        raise ConfigError("the smoothing back-ends need GTSAM: pip install 'slamnav[gtsam]'",
                          key="slam.backend") from None
    return gtsam


def adjoint(p):
    """Adjoint map of an SE(2) pose, shape (3, 3): Exp(Ad_p ξ) = p·Exp(ξ)·p⁻¹.

    Parameters
    ----------
    p : ndarray, shape (3,)
        (x, y, θ), m and rad.
    """
    c, s = math.cos(p[2]), math.sin(p[2])
    return np.array([[c, -s, p[1]], [s, c, -p[0]], [0.0, 0.0, 1.0]])


def _rot3(th):
    c, s = math.cos(th), math.sin(th)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def vector_to_tangent(cov, theta):
    """Covariance of (x, y, θ) → of GTSAM's body tangent at a pose of heading θ."""
    r = _rot3(theta).T
    return r @ cov @ r.T


def tangent_to_vector(cov, theta):
    """Inverse of :func:`vector_to_tangent`."""
    r = _rot3(theta)
    return r @ cov @ r.T


class EkfFrontend:
    """The EKF run alongside the graph builder: its associations and estimates.

    Used as ``frontend`` of :func:`slamnav.smoothing.graph.build_graph`. Its landmark of
    each observation ("matched" or "new") becomes the factor's landmark; observations
    it dropped (ambiguous, too close) get no factor.

    With ``hypotheses > 1`` (unknown ids) the front-end is the bank of EKF hypotheses
    (:mod:`slamnav.slam.hypotheses`): the decisions that name the factors' landmarks
    are those of the hypothesis that is best at the END of the log, scan by scan
    (:meth:`final_ids`), not those of whichever was best at the time.
    """

    def __init__(self, settings: SlamSettings):
        self.ekf = EkfSlam(settings)
        self.key_pose: dict[int, np.ndarray] = {0: np.asarray(settings.initial_pose, float)}
        self.bank = None
        self._keys: list[int] = []
        self._kept: list = []
        if settings.hypotheses > 1 and settings.association != "known":
            from ..slam.hypotheses import HypothesisBank
            self.bank = HypothesisBank(self.ekf, keep_scans=True)

    def odom(self, rec):
        if self.bank is not None:
            self.bank.predict(rec)
        else:
            self.ekf.predict(rec)

    def scan(self, key, t, z, ids):
        if self.bank is not None:
            self.bank.update(t, z)
            self._keys.append(key)
            # the graph keeps the observations at min_range_m or more (build_graph)
            self._kept.append(np.asarray(z, float)[:, 0] >= self.ekf.settings.min_range_m)
            return np.full(len(z), -1, dtype=int)      # decided at the end: final_ids
        dec = self.ekf.update(t, z, None if ids is None else list(ids))
        self.key_pose[key] = self.ekf.pose.copy()
        return decision_ids(dec, len(z))

    def final_ids(self):
        """Bank only: the best hypothesis' landmark id per observation the graph kept,
        for every scan (list of arrays, in scan order); sets ``ekf`` to that
        hypothesis and ``key_pose`` to its poses after each scan."""
        best = self.bank.hyps[0]
        self.ekf = best.ekf
        hist = best.seg.scan_history()
        for key, (_, pose) in zip(self._keys, hist):
            self.key_pose[key] = pose
        return [ids[keep] for (ids, _), keep in zip(hist, self._kept)]

    def confirmed_ids(self) -> set:
        return {int(i) for i in self.ekf.landmarks()[0]}


def robust(gtsam, base, sm):
    """``base`` inside the robust kernel ``sm.kernel`` (Huber, Cauchy) of width ``sm.kernel_k``."""
    if sm.kernel == "huber":
        return gtsam.noiseModel.Robust.Create(
            gtsam.noiseModel.mEstimator.Huber.Create(sm.kernel_k), base)
    if sm.kernel == "cauchy":
        return gtsam.noiseModel.Robust.Create(
            gtsam.noiseModel.mEstimator.Cauchy.Create(sm.kernel_k), base)
    return base


def lm_params(gtsam, sm):
    """Levenberg–Marquardt parameters: GTSAM's defaults but the iteration cap and tolerance."""
    p = gtsam.LevenbergMarquardtParams()
    p.setMaxIterations(sm.max_iterations)
    p.setRelativeErrorTol(sm.rel_tol)
    p.setAbsoluteErrorTol(0.0)
    return p


class _Model:
    """Noise models, keys and the sensor-offset maps shared by both back-ends."""

    def __init__(self, gtsam, s: SlamSettings):
        self.g = gtsam
        self.s = s
        self.S = np.asarray(s.sensor_offset, float)
        self.has_offset = bool(np.any(self.S != 0))
        self.Sp = gtsam.Pose2(*self.S)
        self.Sinv = self.Sp.inverse()
        self.ad_sinv = adjoint(np.array([self.Sinv.x(), self.Sinv.y(), self.Sinv.theta()]))
        self.ad_s = adjoint(self.S)
        base = gtsam.noiseModel.Diagonal.Sigmas(np.array([s.sigma_bearing_rad, s.sigma_range_m]))
        self.br_noise = robust(gtsam, base, s.smoother)
        self.b_noise = robust(gtsam, gtsam.noiseModel.Isotropic.Sigma(1, s.sigma_bearing_rad),
                              s.smoother)
        self.r_noise = robust(gtsam, gtsam.noiseModel.Isotropic.Sigma(1, s.sigma_range_m),
                              s.smoother)
        self.R = np.diag([s.sigma_range_m ** 2, s.sigma_bearing_rad ** 2])
        self.bias = s.range_bias_std_m > 0
        self.B = gtsam.symbol("b", 0)

    def X(self, k):
        return self.g.symbol("x", int(k))

    def L(self, j):
        return self.g.symbol("l", int(j))

    def between(self, k, delta, cov):
        """Odometry factor from keyframe k to k+1 between sensor poses."""
        g = self.g
        D = g.Pose2(*delta)
        C = vector_to_tangent(cov, float(delta[2]))
        if self.has_offset:
            D = self.Sinv.compose(D).compose(self.Sp)
            C = self.ad_sinv @ C @ self.ad_sinv.T
        C = 0.5 * (C + C.T) + np.eye(3) * 1e-15
        return g.BetweenFactorPose2(self.X(k), self.X(k + 1), D,
                                    g.noiseModel.Gaussian.Covariance(C)), D

    def prior(self):
        g = self.g
        x0 = np.asarray(self.s.initial_pose, float)
        std = np.maximum(np.asarray(self.s.initial_pose_std, float), _PRIOR_FLOOR)
        C = vector_to_tangent(np.diag(std ** 2), float(x0[2]))
        Y0 = g.Pose2(*x0).compose(self.Sp)
        if self.has_offset:
            C = self.ad_sinv @ C @ self.ad_sinv.T
        return g.PriorFactorPose2(self.X(0), Y0, g.noiseModel.Gaussian.Covariance(C)), Y0

    def br(self, k, j, z):
        """The factor(s) of one sighting: one range-bearing factor, or with a range
        bias a bearing factor and a range factor that reads distance + b."""
        g = self.g
        kx, kl = self.X(k), self.L(j)
        if self.bias:
            return [g.BearingFactor2D(kx, kl, g.Rot2(float(z[1])), self.b_noise),
                    g.RangeFactorWithTransformBias2D(kx, kl, self.B, float(z[0]),
                                                     self.r_noise, g.Pose2())]
        return [g.BearingRangeFactor2D(kx, kl, g.Rot2(float(z[1])), float(z[0]),
                                       self.br_noise)]

    def add_bias(self, graph, values):
        """With a range-bias state: its prior N(0, range_bias_std_m²) and value 0."""
        if self.bias:
            g = self.g
            graph.add(g.PriorFactorDouble(self.B, 0.0, g.noiseModel.Isotropic.Sigma(
                1, float(self.s.range_bias_std_m))))
            values.insert(self.B, 0.0)

    def bias_of(self, values):
        """The range bias in ``values`` (0 without that state), m."""
        return float(values.atDouble(self.B)) if self.bias else 0.0

    def sensor_pose(self, x):
        """Robot pose (3,) → sensor Pose2."""
        return self.g.Pose2(*x).compose(self.Sp)

    def landmark_from(self, Y, z, bias: float = 0.0):
        """Point2 seen at (range, bearing) ``z`` from sensor pose Y (range bias taken out)."""
        r, b = float(z[0]) - bias, float(z[1])
        return Y.transformFrom(np.array([r * math.cos(b), r * math.sin(b)]))

    def robot(self, Y, cov_y):
        """Sensor Pose2 and its tangent covariance → robot (x, y, θ) and vector covariance."""
        Xp = Y.compose(self.Sinv) if self.has_offset else Y
        C = self.ad_s @ cov_y @ self.ad_s.T if self.has_offset else cov_y
        x = np.array([Xp.x(), Xp.y(), Xp.theta()])
        C = tangent_to_vector(C, x[2])
        return x, 0.5 * (C + C.T)


def _as_array(p):
    return np.asarray(p, float).reshape(2)


def _check_known(records, s):
    if s.association == "known" and not any(
            isinstance(r, Obs) and r.id is not None for r in records) and any(
            isinstance(r, Obs) for r in records):
        raise InputError("association 'known' but the log's OBS records carry no ids; "
                         "use --association nn or jcbb", key="slam.association")


def _whitened_d2(m: _Model, values, k, j, z):
    """χ²(2) value of a range-bearing residual at ``values`` (no kernel)."""
    Y = values.atPose2(m.X(k))
    p = _as_array(values.atPoint2(m.L(j)))
    d = p - np.array([Y.x(), Y.y()])
    rng = math.hypot(d[0], d[1])
    brg = wrap_angle(math.atan2(d[1], d[0]) - Y.theta())
    e = np.array([z[0] - rng - m.bias_of(values), wrap_angle(z[1] - brg)])
    return float(e[0] ** 2 / m.R[0, 0] + e[1] ** 2 / m.R[1, 1])


class Isam2Smoother:
    """Incremental smoothing with iSAM2, one keyframe and its scan at a time.

    The current estimate is available after every :meth:`update` through
    :meth:`pose` (the latest robot pose), :meth:`estimate` (all of it) and
    :meth:`marginals` — so a mission could drive on it.

    Parameters
    ----------
    settings : SlamSettings
        With the noise resolved (see :func:`slamnav.slam.resolve_settings`).
    """

    def __init__(self, settings: SlamSettings):
        g = require_gtsam()
        self.g = g
        self.m = _Model(g, settings)
        self.s = settings
        p = g.ISAM2Params()
        p.setRelinearizeThreshold(settings.smoother.relinearize_threshold)
        p.relinearizeSkip = settings.smoother.relinearize_skip
        gn = g.ISAM2GaussNewtonParams()
        gn.setWildfireThreshold(settings.smoother.wildfire_threshold)
        p.setOptimizationParams(gn)
        p.setFactorization(settings.smoother.factorization.upper())
        self.isam = g.ISAM2(p)
        self._graph = g.NonlinearFactorGraph()
        self._values = g.Values()
        f, Y0 = self.m.prior()
        self._graph.add(f)
        self._values.insert(self.m.X(0), Y0)
        self.m.add_bias(self._graph, self._values)
        self._bias = 0.0            # the bias estimate new landmarks are made with
        self._last_Y = Y0
        self.k = 0
        self.landmarks: set = set()
        # iSAM2 factor slots of a sighting (one, or two with a range bias) -> (k, j, z)
        self.factor_index: dict[tuple, tuple] = {}
        self._pending_br: list = []
        self.lm_mean: dict[int, np.ndarray] = {}
        self.n_updates = 0
        self.n_relinearized = 0
        self.exact_pose = False     # own gating needs the estimate after every update

    # ---------------------------------------------------------------- building
    def add_odometry(self, delta, cov) -> None:
        """A new keyframe reached by the composed increment ``delta`` (3,) with ``cov``."""
        f, D = self.m.between(self.k, delta, cov)
        self._graph.add(f)
        self.k += 1
        Y = self._last_Y.compose(D)
        self._values.insert(self.m.X(self.k), Y)
        self._last_Y = Y

    def add_observation(self, j: int, z) -> None:
        """Range-bearing factor from the latest keyframe to landmark ``j``."""
        if j not in self.landmarks:
            p = self.m.landmark_from(self._last_Y, z, self._bias)
            self._values.insert(self.m.L(j), p)
            self.landmarks.add(j)
            self.lm_mean[j] = _as_array(p)
        fs = self.m.br(self.k, j, z)
        pos = tuple(range(self._graph.size(), self._graph.size() + len(fs)))
        self._pending_br.append((pos, self.k, j, np.asarray(z, float)))
        for f in fs:
            self._graph.add(f)

    def update(self) -> None:
        """One iSAM2 update with everything added since the last one."""
        res = self.isam.update(self._graph, self._values)
        idx = list(res.getNewFactorsIndices())
        for pos, *info in self._pending_br:
            self.factor_index[tuple(int(idx[p]) for p in pos)] = tuple(info)
        self._graph = self.g.NonlinearFactorGraph()
        self._values = self.g.Values()
        self._pending_br = []
        self.n_updates += 1
        self.n_relinearized += int(res.getVariablesRelinearized())
        # the next keyframe's initial value is composed from this; reading the estimate
        # costs a back-substitution, so only every ``reanchor_every`` updates
        if self.n_updates % self.s.smoother.reanchor_every == 0 or self.exact_pose:
            self._last_Y = self.isam.calculateEstimatePose2(self.m.X(self.k))
            if self.m.bias:
                self._bias = float(self.isam.calculateEstimateDouble(self.m.B))

    # ---------------------------------------------------------------- reading
    def pose(self):
        """Latest robot pose (3,) of the current estimate."""
        x, _ = self.m.robot(self.isam.calculateEstimatePose2(self.m.X(self.k)), np.zeros((3, 3)))
        return x

    def estimate(self):
        """The whole current estimate (a ``gtsam.Values``)."""
        return self.isam.calculateEstimate()

    def refresh_landmarks(self, ids) -> None:
        for j in ids:
            self.lm_mean[j] = _as_array(self.isam.calculateEstimatePoint2(self.m.L(j)))

    # ---------------------------------------------------------------- association
    def associate(self, z, gate_d2: float, new_d2: float, margin_m: float, next_id):
        """Nearest-neighbour gating of a scan against the current estimate and marginals.

        Call after :meth:`add_odometry` + :meth:`update` (the new keyframe is in).

        Parameters
        ----------
        z : ndarray, shape (k, 2)
            (range m, bearing rad).
        gate_d2, new_d2 : float
            χ²(2) matching gate and second (new-landmark) gate.
        margin_m : float
            Candidates: landmarks within the scan's longest range + this + 3σ of the
            pose's position, m.
        next_id : callable() -> int
            A fresh landmark id.

        Returns
        -------
        ndarray, shape (k,) int
            Landmark id per observation; a new id from ``next_id()`` beyond the second
            gate, -1 when ambiguous (inside the second gate, outside the first).
        """
        k = len(z)
        out = np.full(k, -1, dtype=int)
        Y = self._last_Y
        yv = np.array([Y.x(), Y.y(), Y.theta()])
        cand = []
        if self.lm_mean:
            ids = np.fromiter(self.lm_mean.keys(), int)
            pts = np.array([self.lm_mean[j] for j in ids])
            # candidates: within the scan's reach plus 3σ of the pose's position
            Cxy = tangent_to_vector(self.isam.marginalCovariance(self.m.X(self.k)), yv[2])[:2, :2]
            reach = float(np.max(z[:, 0])) + margin_m + 3.0 * math.sqrt(
                max(float(np.linalg.eigvalsh(Cxy)[-1]), 0.0))
            near = np.hypot(pts[:, 0] - yv[0], pts[:, 1] - yv[1]) < reach
            cand = [int(j) for j in ids[near]]
        if cand:
            self.refresh_landmarks(cand)
            keys = self.g.KeyVector([self.m.X(self.k)] + [self.m.L(j) for j in cand])
            J = self.isam.jointMarginalCovariance(keys).fullMatrix()
            Cp = tangent_to_vector(J[:3, :3], yv[2])
            rot = _rot3(yv[2])
            d2 = np.full((k, len(cand)), np.inf)
            for c, j in enumerate(cand):
                mj = self.lm_mean[j]
                sl = slice(3 + 2 * c, 5 + 2 * c)
                Cpm = rot @ J[:3, sl]
                Cm = J[sl, sl]
                Hx, Hm = h_jac(yv, mj)
                S = Hx @ Cp @ Hx.T + Hx @ Cpm @ Hm.T + Hm @ Cpm.T @ Hx.T + Hm @ Cm @ Hm.T + self.m.R
                dxy = mj - yv[:2]
                zp = np.array([math.hypot(dxy[0], dxy[1]) + self._bias,
                               wrap_angle(math.atan2(dxy[1], dxy[0]) - yv[2])])
                nu = z - zp
                nu[:, 1] = wrap_angle(nu[:, 1])
                Si = np.linalg.inv(S)
                d2[:, c] = np.einsum("ij,jk,ik->i", nu, Si, nu)
            # greedy: smallest distances first, one observation per landmark
            taken = set()
            for flat in np.argsort(d2, axis=None):
                i, c = divmod(int(flat), len(cand))
                if d2[i, c] > gate_d2:
                    break
                if out[i] >= 0 or c in taken:
                    continue
                out[i] = cand[c]
                taken.add(c)
            best = d2.min(axis=1)
        else:
            best = np.full(k, np.inf)
        for i in range(k):
            if out[i] < 0 and best[i] > new_d2:
                out[i] = next_id()
        return out

    # ---------------------------------------------------------------- correction
    def reject_outliers(self, prob: float) -> int:
        """Remove range-bearing factors beyond the χ²(2) ``prob`` quantile; re-solve.

        A landmark keeps at least its best factor. Returns how many were removed.
        """
        thr = chi2_2_quantile(prob)
        est = self.isam.calculateEstimate()
        by_lm: dict[int, list] = {}
        for slot, (k, j, z) in self.factor_index.items():
            by_lm.setdefault(j, []).append((_whitened_d2(self.m, est, k, j, z), slot))
        drop = []
        for j, lst in by_lm.items():
            lst.sort()
            drop.extend(slot for d2, slot in lst[1:] if d2 > thr)
        if drop:
            self.isam.update(self.g.NonlinearFactorGraph(), self.g.Values(),
                             [i for slot in drop for i in slot])
            for slot in drop:
                del self.factor_index[slot]
            for _ in range(2):
                self.isam.update()
        return len(drop)


def _key_outputs(m: _Model, values, marg_fn, n_keys, lm_ids):
    kp = np.empty((n_keys, 3))
    kc = np.empty((n_keys, 3, 3))
    for k in range(n_keys):
        Y = values.atPose2(m.X(k))
        kp[k], kc[k] = m.robot(Y, marg_fn(m.X(k)))
    ids = np.asarray(sorted(lm_ids), dtype=int)
    means = np.array([_as_array(values.atPoint2(m.L(j))) for j in ids]).reshape(-1, 2)
    covs = np.array([marg_fn(m.L(j)) for j in ids]).reshape(-1, 2, 2)
    covs = 0.5 * (covs + covs.transpose(0, 2, 1))
    return kp, kc, ids, means, covs


def _batch(g, m: _Model, graph: PoseGraph, init_poses, init_lm, counts):
    s = m.s
    fg = g.NonlinearFactorGraph()
    vals = g.Values()
    f, Y0 = m.prior()
    fg.add(f)
    m.add_bias(fg, vals)
    for k in range(graph.n_keys - 1):
        f, _ = m.between(k, graph.delta[k], graph.delta_cov[k])
        fg.add(f)
    for k in range(graph.n_keys):
        vals.insert(m.X(k), m.sensor_pose(init_poses[k]))
    lm = sorted({int(j) for j in graph.obs_id if j >= 0})
    use = graph.obs_id >= 0
    br = []
    for k, j, z in zip(graph.obs_key[use], graph.obs_id[use], graph.obs_z[use]):
        fs = m.br(k, j, z)
        br.append((tuple(range(fg.size(), fg.size() + len(fs))), int(k), int(j), z))
        for f in fs:
            fg.add(f)
    for j in lm:
        vals.insert(m.L(j), g.Point2(*init_lm[j]))
    p = lm_params(g, s.smoother)
    opt = g.LevenbergMarquardtOptimizer(fg, vals, p)
    res = opt.optimize()
    counts["iterations"] = int(opt.iterations())
    counts["initial_error"] = float(fg.error(vals))
    if s.smoother.reject_prob < 1:
        thr = chi2_2_quantile(s.smoother.reject_prob)
        by_lm: dict[int, list] = {}
        for slot, k, j, z in br:
            by_lm.setdefault(j, []).append((_whitened_d2(m, res, k, j, z), slot))
        drop = [slot for lst in by_lm.values() for d2, slot in sorted(lst)[1:] if d2 > thr]
        counts["rejected"] = len(drop)
        if drop:
            for slot in drop:
                for i in slot:
                    fg.remove(i)
            opt = g.LevenbergMarquardtOptimizer(fg, res, p)
            res = opt.optimize()
            counts["iterations"] += int(opt.iterations())
    counts["final_error"] = float(fg.error(res))
    marg = g.Marginals(fg, res)
    return res, marg.marginalCovariance, lm


def _dead_reckoning_init(m: _Model, graph: PoseGraph, x0):
    poses = np.empty((graph.n_keys, 3))
    poses[0] = x0
    for k in range(graph.n_keys - 1):
        poses[k + 1] = compose(poses[k], graph.delta[k])
    return poses


def _first_sightings(m: _Model, graph: PoseGraph, poses):
    out = {}
    for k, j, z in zip(graph.obs_key, graph.obs_id, graph.obs_z):
        if j >= 0 and int(j) not in out:
            out[int(j)] = _as_array(m.landmark_from(m.sensor_pose(poses[k]), z))
    return out


def run_smoother(records, settings: SlamSettings | None = None, progress=None,
                 on_update=None, start_t: float | None = None) -> SlamRun:
    """SLAM with a smoothing back-end (``settings.backend`` "isam2" or "batch").

    Parameters
    ----------
    records : iterable of Record
        The event log's records (PARAM, ODOM, OBS used; truth never read).
    settings : SlamSettings, optional
        ``backend``, ``smoother`` and the EKF's settings (noise, association, gates).
    progress : callable(done, total), optional
        isam2: called every 100 scans with the scans done.
    on_update : callable(t, Isam2Smoother), optional
        isam2: called after every update (the current estimate is there to read).

    Returns
    -------
    SlamRun
        The smoothed estimate, one row per ODOM time, marginal covariances;
        ``nis`` is empty (a smoother has no innovations); ``summary["smoother"]`` has
        the graph's counts.

    Raises
    ------
    ConfigError
        Without GTSAM, or ``backend="ekf"``.
    InputError
        Bad records (see :func:`slamnav.slam.run_slam`).
    """
    records = list(records)
    s, used = resolve_settings(records, settings)
    if s.backend == "ekf":
        raise ConfigError("run_smoother needs backend 'isam2' or 'batch'", key="slam.backend")
    for key in ("range_scale_std", "speed_scale_std"):
        if getattr(s, key) > 0:     # no such variable in the graph: refused, not ignored
            raise ConfigError(f"{key} is a state of the EKF only; the smoothing back-ends "
                              "have no such variable (set it to 0)", key=f"slam.{key}")
    g = require_gtsam()
    _check_known(records, s)
    sm = s.smoother
    if s.backend == "batch" and sm.association == "backend" and s.association != "known":
        raise ConfigError("smoother.association 'backend' is for isam2; batch uses the "
                          "EKF front-end's decisions", key="slam.smoother.association")
    t_start = time.perf_counter()
    m = _Model(g, s)
    counts: dict = {}
    own_gating = s.backend == "isam2" and sm.association == "backend" and s.association != "known"
    want_ekf = (not own_gating and s.association != "known") or (
        s.backend == "batch" and sm.init == "ekf")
    fe = EkfFrontend(s) if want_ekf else None
    graph = build_graph(records, s, frontend=fe)
    if fe is not None and fe.bank is not None:
        for (_, start, end), ids in zip(graph.scans, fe.final_ids()):
            graph.obs_id[start:end] = ids
        counts["hypotheses"] = {**fe.bank.stats, "final": len(fe.bank.hyps)}
    if fe is not None:
        if s.association != "known":
            ok = fe.confirmed_ids()
            graph.obs_id[~np.isin(graph.obs_id, list(ok))] = -1
        counts["ekf_frontend"] = {k: int(v) for k, v in fe.ekf.counts.items()}
    x0 = np.asarray(s.initial_pose, float)
    if s.backend == "batch":
        if sm.init == "ekf":
            init_poses = np.array([fe.key_pose.get(k, np.nan * x0) for k in range(graph.n_keys)])
            # a keyframe without a scan of its own cannot exist; keep the guard cheap
            init_poses[np.isnan(init_poses[:, 0])] = x0
            eids, emeans, _ = fe.ekf.landmarks(include_provisional=True)
            init_lm = {int(j): mu for j, mu in zip(eids, emeans)}
            first = _first_sightings(m, graph, init_poses)
            init_lm = {j: init_lm.get(j, first[j]) for j in first}
        else:
            init_poses = _dead_reckoning_init(m, graph, x0)
            init_lm = _first_sightings(m, graph, init_poses)
        values, marg_fn, lm_ids = _batch(g, m, graph, init_poses, init_lm, counts)
    else:
        try:
            values, marg_fn, lm_ids = _isam2(m, graph, own_gating, counts, progress,
                                             on_update)
            counts["factorization"] = sm.factorization
        except RuntimeError as e:
            # too poorly conditioned for Cholesky somewhere: the whole pass again with
            # QR (slower, stable); the graph and its associations are unchanged
            s, note = qr_fallback(s, e)
            m = _Model(g, s)
            values, marg_fn, lm_ids = _isam2(m, graph, own_gating, counts, progress,
                                             on_update)
            counts["factorization"] = note
    kp, kc, ids, means, covs = _key_outputs(m, values, marg_fn, graph.n_keys, lm_ids)
    poses, pcovs = row_estimates(graph, kp, kc)
    wall = time.perf_counter() - t_start
    used_obs = int(np.sum(graph.obs_id >= 0)) if not own_gating else counts.get("factors_br", 0)
    counts.update({"odom": graph.counts["odom"], "obs": graph.counts["obs"],
                   "scans": graph.counts["scans"], "keyframes": graph.n_keys,
                   "landmarks": int(ids.size), "factors_br": used_obs,
                   "dropped_close": graph.counts["dropped_close"]})
    summary = {"counts": counts, "wall_s": wall,
               "backend": s.backend, "noise_source": used,
               "settings": s.model_dump(mode="json"), "mean_nis": None}
    if m.bias:
        from ..slam.run import range_bias_summary
        summary["range_bias"] = range_bias_summary(m.bias_of(values), math.sqrt(max(float(
            np.asarray(marg_fn(m.B)).reshape(-1)[0]), 0.0)), s.range_bias_std_m)
    times = graph.row_t.copy()
    # the start row is stamped as the EKF's: strictly before the first ODOM
    from ..slam.run import start_stamp
    times[0] = start_stamp(records, start_t)
    return SlamRun(times=times, poses=poses, pose_covs=pcovs, map_ids=ids,
                   map_means=means, map_covs=covs, nis=np.zeros(0), nis_t=np.zeros(0),
                   counts=counts, settings=s, snapshots=[], summary=summary)


def _isam2(m: _Model, graph: PoseGraph, own_gating: bool, counts, progress, on_update):
    s = m.s
    sm = s.smoother
    sm_ = Isam2Smoother(s)
    sm_.exact_pose = own_gating
    next_key = 1
    n_pending = 0
    nid = [0]

    def next_id():
        nid[0] += 1
        return nid[0] - 1

    gate, new_gate = s.gate_d2, s.new_gate_d2
    # candidate margin beyond the scan's longest range (plus 3σ of the pose), m: a
    # landmark's own uncertainty and the range noise
    max_r = 1.0 + 3.0 * s.sigma_range_m
    n_br = 0
    for n_scan, (k, a, b) in enumerate(graph.scans):
        while next_key <= k:
            sm_.add_odometry(graph.delta[next_key - 1], graph.delta_cov[next_key - 1])
            next_key += 1
        z = graph.obs_z[a:b]
        if own_gating:
            if len(z):
                sm_.update()      # the new pose in, so its marginal can gate the scan
                ids = sm_.associate(z, gate, new_gate, max_r, next_id)
                graph.obs_id[a:b] = ids
            else:
                ids = np.zeros(0, int)
        else:
            ids = graph.obs_id[a:b]
        for j, zz in zip(ids, z):
            if j >= 0:
                sm_.add_observation(int(j), zz)
                n_br += 1
        n_pending += 1
        if n_pending >= sm.update_every:
            sm_.update()
            if own_gating:
                sm_.refresh_landmarks({int(j) for j in ids if j >= 0})
            n_pending = 0
            if on_update is not None:
                on_update(float(graph.key_t[k]), sm_)
        if progress is not None and n_scan % 100 == 0:
            progress(n_scan, len(graph.scans))
    while next_key < graph.n_keys:
        sm_.add_odometry(graph.delta[next_key - 1], graph.delta_cov[next_key - 1])
        next_key += 1
    sm_.update()
    for _ in range(sm.final_iterations):
        sm_.isam.update()
    if sm.reject_prob < 1:
        counts["rejected"] = sm_.reject_outliers(sm.reject_prob)
    counts["updates"] = sm_.n_updates
    counts["relinearized"] = sm_.n_relinearized
    counts["factors_br"] = n_br
    values = sm_.isam.calculateEstimate()
    if not sm.polish:
        return values, sm_.isam.marginalCovariance, sm_.landmarks
    values, marg_fn = _polish(m.g, sm_.isam, values, sm, counts)
    return values, marg_fn, sm_.landmarks


def _indeterminate(err: Exception) -> bool:
    """Is this GTSAM's IndeterminateSystemException (a system too poorly conditioned
    for the factorisation)? The Python wrapper raises it as a RuntimeError."""
    return "Indeterminate linear system" in str(err)


def qr_fallback(s: SlamSettings, err: Exception):
    """After Cholesky met ``err`` (indeterminate): the settings with QR, and the note
    ``counts.factorization`` gets. Re-raises any other error, or one under QR."""
    if s.smoother.factorization != "cholesky" or not _indeterminate(err):
        raise err
    sym = re.search(r"Symbol: (\w+)", str(err))
    note = "qr: cholesky met an indeterminate system" + (f" near {sym.group(1)}" if sym else "")
    return s.model_copy(update={"smoother": s.smoother.model_copy(
        update={"factorization": "qr"})}), note


def _polish(g, isam, values, sm, counts):
    """Levenberg–Marquardt over iSAM2's own graph from its estimate, and the marginals.

    iSAM2 relinearises only the variables whose update exceeds the threshold (and a
    robust kernel's weights only with them), so its estimate can stop short of the
    graph's optimum; started there, LM needs a few iterations to reach it.
    """
    full = isam.getFactorsUnsafe()
    fg = g.NonlinearFactorGraph()
    for i in range(full.size()):
        if full.exists(i):          # factors removed by reject_outliers are gone
            fg.push_back(full.at(i))
    # the batch back-end's stop (rel_tol): the optimum is often a flat valley along the
    # map's rotation about the start, where a looser stop leaves the poses centimetres
    # away (MRCLAM D1 r5: error 3313.889 at 1e-5, 3313.881 at 1e-9, ATE 0.25 vs 0.22 m)
    opt = g.LevenbergMarquardtOptimizer(fg, values, lm_params(g, sm))
    res = opt.optimize()
    counts["polish"] = {"iterations": int(opt.iterations()),
                        "error_before": float(fg.error(values)),
                        "error_after": float(fg.error(res))}
    try:
        return res, g.Marginals(fg, res).marginalCovariance
    except RuntimeError as e:      # Cholesky of the full information: ill-conditioned
        if not _indeterminate(e):
            raise
        counts["polish"]["marginals"] = "isam2's (the full graph's were indeterminate)"
        return res, isam.marginalCovariance
