"""EKF-SLAM settings (issue 3): association, gates, noise, update form, landmark management.

Examples
--------
>>> s = SlamSettings(association="nn", gate_prob=0.95)
>>> round(s.gate_d2, 3), s.new_gate_d2 > s.gate_d2
(5.991, True)
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field, model_validator

from .base import Settings

__all__ = ["OdometryNoiseSettings", "SlamSettings", "SmootherSettings", "chi2_2_quantile",
           "slam_settings"]


def chi2_2_quantile(p: float) -> float:
    """Quantile of the χ² distribution with 2 degrees of freedom: ``-2 ln(1 - p)``."""
    return -2.0 * math.log1p(-p)


class OdometryNoiseSettings(Settings):
    """Odometry noise model used when an ODOM carries no covariance.

    The names match the keywords of :func:`slamnav.models.noise.odometry_cov`.
    """

    sigma_xy_per_m: float = Field(0.05, ge=0)
    sigma_th_per_rad: float = Field(0.05, ge=0)
    sigma_th_per_m: float = Field(0.01, ge=0)
    floor_xy_m: float = Field(1e-4, ge=0)
    floor_th_rad: float = Field(1e-4, ge=0)


class SmootherSettings(Settings):
    """Settings of the smoothing back-ends (``backend = "isam2"`` or ``"batch"``, issue 16).

    Attributes
    ----------
    kernel : {"none", "huber", "cauchy"}
        Robust kernel on the range-bearing factors (whitened residual, so ``kernel_k``
        is in standard deviations). Default Huber: a smoother keeps every factor at
        full weight for the whole run, so one gross error (a misread range, a wrong
        association) pulls on every pose, where the EKF's one update of it is diluted by
        the later ones; Huber is convex (no new local minima, unlike Cauchy) and
        costs about 5 % efficiency on Gaussian residuals (k = 1.345).
    kernel_k : float
        Kernel width, σ.
    association : {"frontend", "backend"}
        With unknown ids: the EKF front-end's decisions (an EKF runs alongside and
        names the landmark of each observation), or the smoother's own nearest-neighbour
        gating against its current estimate and joint marginals (isam2 only).
    reject_prob : float
        After the last update, a range-bearing factor whose whitened error exceeds the
        χ²(2) quantile of this probability is removed and the graph re-solved (a wrong
        association corrected); 1 = off.
    update_every : int
        isam2: one update per this many scans.
    relinearize_threshold : float
        isam2: relinearise a variable when its update exceeds this (tangent units).
    relinearize_skip : int
        isam2: check for relinearisation every this many updates.
    wildfire_threshold : float
        isam2: back-substitution stops where the update is below this (GTSAM's
        Gauss–Newton ``wildfireThreshold``).
    reanchor_every : int
        isam2: a new keyframe's initial value is the previous keyframe's composed with
        the odometry, re-read from the estimate every this many updates (reading costs
        a back-substitution; the estimate itself is exact either way).
    final_iterations : int
        isam2: extra updates without new factors after the last scan (converge).
    polish : bool
        isam2: after the last update, Levenberg–Marquardt over the whole graph from the
        iSAM2 estimate (which stops within its relinearisation threshold of the
        optimum; stopped like the batch, by ``max_iterations`` and ``rel_tol``), and
        the marginals from that; the estimate during the run is iSAM2's.
    factorization : {"cholesky", "qr"}
        isam2: how each update is solved. Cholesky (GTSAM's default) is faster; QR
        copes with systems too poorly conditioned for it (MRCLAM odometry of pure
        rotations has lateral variances of 1e-8 m²). When Cholesky meets an
        "indeterminate" system, the smoother starts again with QR and says so in
        ``counts.factorization``, instead of failing (Victoria Park: 25.9 s with
        Cholesky, 35.0 s with QR, the same estimate).
    init : {"ekf", "dead-reckoning"}
        batch: initial values from the EKF's estimates or from composed odometry and
        each landmark's first sighting.
    max_iterations : int
        batch: Levenberg–Marquardt iteration cap.
    rel_tol : float
        batch: relative error decrease that stops Levenberg–Marquardt.
    """

    kernel: Literal["none", "huber", "cauchy"] = "huber"
    kernel_k: float = Field(1.345, gt=0)
    association: Literal["frontend", "backend"] = "frontend"
    reject_prob: float = Field(1.0, gt=0, le=1)
    update_every: int = Field(1, ge=1)
    relinearize_threshold: float = Field(0.1, gt=0)
    relinearize_skip: int = Field(10, ge=1)
    wildfire_threshold: float = Field(0.001, ge=0)
    reanchor_every: int = Field(10, ge=1)
    final_iterations: int = Field(2, ge=0)
    polish: bool = True
    factorization: Literal["cholesky", "qr"] = "cholesky"
    init: Literal["ekf", "dead-reckoning"] = "ekf"
    max_iterations: int = Field(100, ge=1)
    rel_tol: float = Field(1e-9, gt=0)


class SlamSettings(Settings):
    """Settings of :class:`slamnav.slam.EkfSlam`.

    Attributes
    ----------
    association : {"jcbb", "nn", "known"}
        Data association: joint compatibility branch and bound (default; falls back to
        nearest neighbour for scans with more than ``jcbb_max_obs`` observations),
        nearest neighbour with two gates, or the ids carried by the observations.
    gate_prob : float
        χ²(2) probability of the matching gate (Mahalanobis d² < quantile).
    new_gate_prob : float
        Wider gate (Bailey's second gate): an unmatched observation whose d² to some
        landmark is below this quantile is ambiguous and dropped; beyond it, it starts
        a new landmark. Must be ≥ ``gate_prob``.
    outlier_gate_prob : float
        Known association: a sighting whose d² to its own landmark lies beyond this
        χ²(2) quantile is not fused (a misread id; decision and count ``outlier``).
        1 = no gate: every sighting is fused, as the thesis does. Ignored with unknown
        association (its gates already keep such a sighting off the landmark).
    sigma_range_m, sigma_bearing_rad : float
        Measurement noise R = diag(σ_r², σ_b²). ``None`` = from the log's PARAM records
        (``sigma_range``, ``sigma_bearing``), else 0.1 m and 0.0175 rad.
    sensor_offset : (x, y, theta)
        Sensor pose in the robot frame, m and rad.
    update : {"batch", "sequential"}
        One stacked update per time step, or one per observation (relinearised).
    joseph : bool
        Joseph-form covariance update (slower; robust to a sub-optimal gain).
    fej : bool
        First-estimates Jacobians (Huang, Mourikis & Roumeliotis, 2008): measurement
        Jacobians at each landmark's first estimate, the prediction Jacobian from the
        predicted (not the corrected) previous position. Keeps the unobservable
        global heading unobservable, so the heading variance cannot collapse from
        re-observing a landmark just added; off = the thesis' standard EKF.
    invariant : bool
        The right-invariant EKF (Barrau & Bonnabel 2015): the error of the pose and
        the map is a rigid motion of the whole solution, so after each update the mean
        is corrected along the group's exponential (a heading correction turns the
        map rigidly) and the covariance is carried to the new estimate. Keeps the
        global heading unobservable by construction, with Jacobians at the current
        estimate (not frozen at first estimates as with ``fej``, which it excludes).
        EKF only. Off = the thesis' standard EKF.
    confirm_after : int
        Provisional landmarks: confirmed after this many sightings (0 = off: every new
        landmark is confirmed at once, as in the thesis). Ignored with
        ``association="known"`` (a landmark with an id is never spurious).
    confirm_window : int
        A provisional landmark not confirmed within this many scans is removed; 0 =
        never by time (it waits for its confirming sighting: a rarely seen landmark
        is not lost, and with the consider update an unconfirmed one moves nothing).
    provisional_update : {"full", "consider"}
        How a provisional landmark's sightings are fused: ``full`` = like any other
        (they also correct the pose and the map, so removing a wrong landmark leaves
        its corrections behind); ``consider`` = a Schmidt (consider) update of that
        landmark alone — its mean, its variance and its correlations with the rest
        are updated, the pose and the other landmarks are not — so a provisional
        landmark can be removed without a trace. Only with ``confirm_after`` > 0.
    tentative_after : int
        Tentative landmarks (:mod:`slamnav.slam.tracks`, unknown association only): an
        observation that would start a landmark first starts a tentative track outside
        the state; the landmark is added when the track has this many sightings, each
        within ``tentative_window_s`` of the previous (0 or 1 = off: add at once).
    tentative_window_s : float
        Longest gap between two sightings of a tentative track, s.
    ambiguity_margin : float
        Unknown association: a match is dropped (counted ``ambiguous``) when another
        landmark lies inside the gate less than this much farther in d² (a likelihood
        ratio below exp(margin / 2)); 0 = off.
    jcbb_max_obs : int
        Largest scan searched jointly; bigger scans use nearest neighbour.
    jcbb_max_nodes : int
        Node budget of one JCBB search; when spent, the best hypothesis so far is used.
    odometry_noise : OdometryNoiseSettings
        P_delta model for ODOM records without covariance.
    kernels : {"auto", "numpy", "numba"} or None
        Kernel backend (the same numbers to rounding; speed only): ``auto`` = numpy
        for small maps, compiled from :data:`slamnav.slam.kernels.AUTO_NUMBA_MIN_DIM`
        on. None = the ``SLAMNAV_KERNELS`` environment variable, else ``auto``.
    initial_pose : (x, y, theta)
        Start pose, m and rad.
    initial_pose_std : (σx, σy, σθ)
        Start pose standard deviations, m and rad (0 = the map frame is the start pose).
    min_range_m : float
        Observations closer than this are ignored (degenerate for the bearing).
    range_bias_std_m : float
        Prior σ (m) of a constant range bias b estimated as a state with the pose and
        the map (self-calibration: every range is read as distance + b, prior mean 0;
        :mod:`slamnav.slam.kernels.range_bias`). 0 = no such state (the default);
        the estimate is in ``summary.json`` (``range_bias``).
    range_scale_std : float
        Prior σ of a range-scale error s estimated as a state (every range is read as
        (1 + s)·distance, + b with the bias; prior mean 0): a range from an object's
        apparent size, f·H/h, is off by a factor when the focal length or the object's
        size is. The odometry sets the map's scale, so s is observable when it is
        trusted (with ``speed_scale_std`` only their product is). 0 = no such state
        (the default); the estimate is in ``summary.json`` (``range_scale``). EKF only
        (the smoothing back-ends refuse it). Its σ is overconfident on long drives
        (docs/real-data.md, "Range and speed scales").
    turn_scale_std : float
        Prior σ of a turn-scale error e estimated as a state (self-calibration of the
        odometry's turn rate: every increment's dθ is taken as (1 + e)·dθ, prior mean
        0); 0 = no such state (the default). The estimate is in ``summary.json``
        (``turn_scale``). EKF only.
    turn_scale_walk : float
        σ of e's random walk per √s (a scale that drifts: floor, load, battery); 0 =
        a constant scale.
    turn_scale_split : bool
        Two turn-scale states, one for left turns (dθ > 0) and one for right turns
        (a drive whose wheels or motors differ).
    speed_scale_std : float
        Prior σ of a speed-scale error v estimated as a state (every increment's (dx,
        dy) is taken as (1 + v)·(dx, dy), prior mean 0): odometry from commanded
        velocities or a wheel radius that is off. With ``range_scale_std`` only the
        ratio of the two scales is observable (nothing else measures length); their
        priors share it out. 0 = no such state (the default); the estimate is in
        ``summary.json`` (``speed_scale``). EKF only (the smoothing back-ends refuse
        it). Neither scale state with ``fej`` (refused: under FEJ they ran away in the
        stress test); the standard and the invariant forms take them.
    scale_gauge : bool
        With both ``range_scale_std`` and ``speed_scale_std``: after every update the
        two are put at their priors' optimum along what the data cannot tell apart
        (the world larger, the ranges shorter and the odometry longer by the same
        factor) and the filter's information along that direction is held at the
        priors' (:mod:`slamnav.slam.scale_gauge`). Not with a sensor offset (the
        orbit would not be exact; the gauge is then off). False = the plain EKF, which
        gains false information there and drifts (docs/ekf-internals.md).
    initial_capacity : int
        Landmarks the covariance buffer holds before it grows (doubling).
    backend : {"ekf", "isam2", "batch"}
        Estimator: the EKF, or a smoother over the pose-landmark factor graph
        (:mod:`slamnav.smoothing`, needs the ``gtsam`` extra).
    smoother : SmootherSettings
        Options of the smoothing back-ends.
    hypotheses : int
        Unknown association: a bank of this many EKF hypotheses
        (:mod:`slamnav.slam.hypotheses`, track-splitting with pruning); 1 = off, the
        single filter. Ignored with ``association="known"``; the smoothers' EKF
        front-end (``smoother.association="frontend"``) runs the bank and takes the
        decisions of the hypothesis best at the end.
    hypothesis_margin_d2 : float
        A decision branches when an alternative is this close in d²: another landmark
        inside the gate at most this much farther than the chosen one, or a match within
        this much of the gate (child: a new landmark).
    hypothesis_new_log_density : float
        Log density (per m·rad) scored for an observation explained as a new landmark
        or as clutter, against −½(d² + log det 2πS) for a match: a prior of one
        observation in 100 of an unmapped landmark, uniform over 0–10 m of range and
        all 2π of bearing, log(0.01 / (10 · 2π)) ≈ −8.74.
    hypothesis_merge_d2 : float
        A hypothesis with the same confirmed landmarks as a better one and its pose
        and every one of them within this Mahalanobis d² of the better one's (in that
        one's marginals) is dropped as a near-copy, as the bank is pruned; 0 = never.
    """

    association: Literal["jcbb", "nn", "known"] = "jcbb"
    gate_prob: float = Field(0.99, gt=0, lt=1)
    new_gate_prob: float = Field(0.99999, gt=0, lt=1)
    outlier_gate_prob: float = Field(1.0, gt=0, le=1)
    sigma_range_m: float | None = Field(None, gt=0)
    sigma_bearing_rad: float | None = Field(None, gt=0)
    sensor_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    update: Literal["batch", "sequential"] = "batch"
    joseph: bool = False
    fej: bool = False
    invariant: bool = False
    confirm_after: int = Field(0, ge=0)
    confirm_window: int = Field(10, ge=0)
    provisional_update: Literal["full", "consider"] = "full"
    tentative_after: int = Field(0, ge=0)
    tentative_window_s: float = Field(5.0, gt=0)
    ambiguity_margin: float = Field(0.0, ge=0)
    jcbb_max_obs: int = Field(12, ge=1)
    jcbb_max_nodes: int = Field(5000, ge=1)
    odometry_noise: OdometryNoiseSettings = OdometryNoiseSettings()
    initial_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    initial_pose_std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    min_range_m: float = Field(1e-3, ge=0)
    range_bias_std_m: float = Field(0.0, ge=0, le=10)
    range_scale_std: float = Field(0.0, ge=0, le=0.5)
    turn_scale_std: float = Field(0.0, ge=0, le=1)
    turn_scale_walk: float = Field(0.0, ge=0, le=1)
    turn_scale_split: bool = False
    speed_scale_std: float = Field(0.0, ge=0, le=0.5)
    scale_gauge: bool = True
    initial_capacity: int = Field(64, ge=1)
    backend: Literal["ekf", "isam2", "batch"] = "ekf"
    smoother: SmootherSettings = SmootherSettings()
    kernels: Literal["auto", "numpy", "numba"] | None = None
    hypotheses: int = Field(1, ge=1, le=64)
    hypothesis_margin_d2: float = Field(4.0, gt=0)
    hypothesis_new_log_density: float = math.log(0.01 / (10.0 * 2.0 * math.pi))
    hypothesis_merge_d2: float = Field(1.0, ge=0)

    @model_validator(mode="after")
    def _gates_ordered(self):
        if self.new_gate_prob < self.gate_prob:
            raise ValueError("new_gate_prob must be >= gate_prob (the second gate is wider)")
        if self.invariant and self.fej:
            raise ValueError("invariant and fej cannot both be on (FEJ's first estimates "
                             "do not follow the invariant update's rigid corrections); "
                             "set fej = false")
        if any(s < 0 for s in self.initial_pose_std):
            raise ValueError("initial_pose_std must be >= 0")
        if self.fej and (self.range_scale_std > 0 or self.speed_scale_std > 0):
            # measured: in the stress room every scale state ran away under FEJ (range
            # scale 0.40-0.78, speed 0.89-1.74), the standard and invariant forms held
            raise ValueError("fej cannot be used with range_scale_std or speed_scale_std "
                             "(its frozen Jacobians let the scale states run away); set "
                             "fej = false, or invariant = true")
        return self

    @property
    def gate_d2(self) -> float:
        """χ²(2) quantile of ``gate_prob``."""
        return chi2_2_quantile(self.gate_prob)

    @property
    def outlier_gate_d2(self) -> float:
        """χ²(2) quantile of ``outlier_gate_prob`` (inf at 1: no gate)."""
        return math.inf if self.outlier_gate_prob >= 1 else chi2_2_quantile(self.outlier_gate_prob)

    @property
    def new_gate_d2(self) -> float:
        """χ²(2) quantile of ``new_gate_prob``."""
        return chi2_2_quantile(self.new_gate_prob)


def slam_settings(config=None, overrides=None) -> SlamSettings:
    """SlamSettings from an optional TOML file (top-level keys or a ``[slam]`` table)
    with ``overrides`` (None values ignored) on top.

    One rule beyond the file: a ``gate_prob`` given without ``new_gate_prob`` raises
    the new-landmark gate to at least that gate (Bailey's second gate must be the wider).

    Parameters
    ----------
    config : str or Path, optional
    overrides : dict, optional
        SlamSettings keys.

    Raises
    ------
    ConfigError
        Unreadable file, invalid TOML, a bad key or value (file and key named).
    """
    from .base import load_settings, read_toml, toml_section
    base = {} if config is None else toml_section(read_toml(config), "slam", config)
    over = {k: v for k, v in (overrides or {}).items() if v is not None}
    if "gate_prob" in over and "new_gate_prob" not in over and "new_gate_prob" not in base:
        over["new_gate_prob"] = max(over["gate_prob"],
                                    SlamSettings.model_fields["new_gate_prob"].default)
    return load_settings(SlamSettings, {**base, **over},
                         source=None if config is None else str(config))
