"""Validation helpers for real data: pose NEES against ground truth, perturbed copies.

* :func:`pose_nees`: the filter's pose NEES at the ground-truth times, its median and
  the fraction inside χ²(3)'s two-sided 95 % band (0.216–9.35): a consistent filter
  has a median near 2.37 and ~95 % inside.
* :func:`perturb_mrclam` (and :func:`perturbed_mrclam_copy`): a copy of an MRCLAM
  folder with its odometry scaled (turn rate, speed), extra odometry noise and gross
  measurement outliers, as a recording the loader has never seen: the robots then turn
  at ``1/omega_factor`` of the (new) commands, which the loader must find out itself.
* :func:`with_heading_error`: the same dataset started from a wrong heading (the
  ground truth, and so the scoring, unchanged).
* :func:`validation_metrics`: the protocol's row of one run (ATE, landmarks, pose NEES
  median and fraction in band, dead reckoning, the calibrated scales).
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry import wrap_angle
from .base import GroundTruth, read_table

__all__ = ["pose_nees", "pose_nees_series", "nees_summary", "perturb_mrclam",
           "perturbed_mrclam_copy", "with_heading_error", "validation_metrics",
           "NEES3_BAND", "NOISE_KEYS", "OUTLIER_RANGE_M", "OUTLIER_BEARING_RAD"]

#: two-sided 95 % interval of χ²(3)
NEES3_BAND = (0.2158, 9.3484)

#: the MRCLAM loader's odometry noise model (std per sample = floor + frac·|command|)
NOISE_KEYS = ("sigma_v_mps", "sigma_v_frac", "sigma_omega_radps", "sigma_omega_frac")

#: a gross outlier's range error, |Δr| uniform in this interval (random sign), m: at
#: least 3σ of the filter's 0.15 m, up to the 1.5 m of the simulated recordings
OUTLIER_RANGE_M = (0.5, 1.5)
#: a gross outlier's bearing error, |Δb| uniform in this interval (random sign), rad:
#: 3–9σ of the filter's 0.035 rad, inside the camera's ±0.55 rad field of view
OUTLIER_BEARING_RAD = (0.1, 0.3)


def pose_nees_series(t, poses, covs, truth: GroundTruth):
    """Pose NEES eᵀ P⁻¹ e and its times, the truth interpolated at the estimate's times.

    Parameters
    ----------
    t : ndarray, shape (T,)
    poses : ndarray, shape (T, 3)
    covs : ndarray, shape (T, 3, 3)
    truth : GroundTruth
        With headings.

    Returns
    -------
    t : ndarray, shape (Q,)
    nees : ndarray, shape (Q,)
        Of every pose inside the truth's time span whose covariance is positive definite.
    """
    if truth.th is None:
        raise InputError("pose NEES needs ground-truth headings")
    from ..metrics.consistency import pose_nees as _pose_nees  # the one pose NEES
    return _pose_nees(t, poses, covs, truth.t, np.column_stack([truth.xy, truth.th]))


def pose_nees(t, poses, covs, truth: GroundTruth):
    """The NEES values of :func:`pose_nees_series` (truth interpolated at the estimate's
    times, heading error wrapped): ndarray, shape (Q,)."""
    return pose_nees_series(t, poses, covs, truth)[1]


def nees_summary(nees) -> dict:
    """Median, mean and fraction inside :data:`NEES3_BAND` of pose NEES values."""
    v = np.asarray(nees, float)
    if v.size == 0:
        return {"n": 0}
    lo, hi = NEES3_BAND
    return {"n": int(v.size), "median": float(np.median(v)), "mean": float(np.mean(v)),
            "in_band": float(np.mean((v >= lo) & (v <= hi)))}


def _data_lines(path: Path, ncols: int, names: tuple) -> tuple[list[str], list[int], np.ndarray]:
    """The file's lines, the index of each table row's line, and the table."""
    arr = read_table(path, ncols, names)          # validates, naming file and line
    lines = path.read_text(encoding="utf-8").split("\n")
    idx = [i for i, ln in enumerate(lines) if ln.split("#", 1)[0].split()]
    if len(idx) != len(arr):  # pragma: no cover - read_table reads the same lines
        raise InputError("cannot map table rows to lines", path=str(path))
    return lines, idx, arr


def _replace_rows(lines, idx, rows, values, fmts) -> None:
    """Rewrite table rows ``rows`` in place: the first token kept as written (the time;
    for a measurement also the barcode, ``len(fmts)`` tokens are replaced from the end)."""
    for j in rows:
        tok = lines[idx[j]].split("#", 1)[0].split()
        keep = tok[:len(tok) - len(fmts)]
        lines[idx[j]] = " ".join(keep + [f % v for f, v in zip(fmts, values[j])])


def perturb_mrclam(src, dst, *, omega_factor: float = 1.0, v_factor: float = 1.0,
                   omega_bias: float = 0.0, noise_factor: float = 1.0,
                   outlier_frac: float = 0.0, rng: np.random.Generator | None = None,
                   robots=None, noise_model: dict | None = None) -> dict:
    """Copy an MRCLAM folder, perturbing the odometry and measurements of some robots.

    For each robot in ``robots``:

    * odometry commands ω ← f_ω ω + b, v ← f_v v, then (``noise_factor`` N > 1) white
      noise of std √(N−1)·σ(command) added to each sample, σ the loader's noise model
      (std per sample = floor + frac·|command|, ``noise_model``): if that model is
      right, the odometry error's variance becomes N times what it was ("noise ×2");
    * ``outlier_frac`` of its landmark sightings (exactly ``round(frac·n)``, chosen
      without replacement) get a gross error: range + ±U(:data:`OUTLIER_RANGE_M`)
      (kept ≥ 0.3 m by flipping the sign), bearing + ±U(:data:`OUTLIER_BEARING_RAD`)
      (wrapped). Sightings of robots and unknown barcodes are left alone.

    Every other file and line is copied byte for byte (a rewritten line keeps its time
    and barcode tokens as written). The ground truth is never changed.

    Parameters
    ----------
    src, dst : str or Path
        MRCLAM folder and the copy's folder (created; its files overwritten).
    omega_factor, v_factor : float
        Scales of the turn-rate and speed commands (> 0).
    omega_bias : float
        Added to every turn-rate command, rad/s.
    noise_factor : float
        N ≥ 1, see above (1 = no noise added).
    outlier_frac : float
        Fraction of landmark sightings made outliers, in [0, 1].
    rng : numpy.random.Generator, optional
        Required for noise or outliers; the only source of randomness.
    robots : iterable of int, optional
        Robots to perturb (default: every ``RobotN`` in ``src``).
    noise_model : dict, optional
        :data:`NOISE_KEYS` → value (default: the MRCLAM loader's ``DEFAULTS``).

    Returns
    -------
    dict
        ``folder`` (dst), ``robots`` perturbed, per robot ``odometry_rows``,
        ``landmark_sightings`` and ``outliers`` (counts).

    Raises
    ------
    InputError
        ``src`` missing or not an MRCLAM folder, a robot it does not have, a bad value.
    """
    from .mrclam import nominal_noise, read_subjects, robots_in

    src, dst = Path(src), Path(dst)
    if not src.is_dir():
        raise InputError("not a folder", path=str(src))
    for name, v, ok in (("omega_factor", omega_factor, omega_factor > 0),
                        ("v_factor", v_factor, v_factor > 0),
                        ("omega_bias", omega_bias, True),
                        ("noise_factor", noise_factor, noise_factor >= 1),
                        ("outlier_frac", outlier_frac, 0 <= outlier_frac <= 1)):
        if not (math.isfinite(v) and ok):
            raise InputError(f"bad value {v!r}", key=name)
    if (noise_factor > 1 or outlier_frac > 0) and rng is None:
        raise InputError("odometry noise and outliers need a random generator (rng=)",
                         key="rng")
    have = robots_in(src)
    todo = have if robots is None else sorted(int(r) for r in robots)
    missing = [r for r in todo if r not in have]
    if missing:
        raise InputError(f"no robot {missing[0]} here (robots found: "
                         f"{', '.join(map(str, have)) or 'none'})", path=str(src), key="robot")
    model = nominal_noise(NOISE_KEYS)
    model.update({k: float(v) for k, v in (noise_model or {}).items()})
    lm_subjects = None
    if outlier_frac > 0:
        b2s, lm_s, _ = read_subjects(src)
        lm_subjects = set(int(s) for s in lm_s)
    dst.mkdir(parents=True, exist_ok=True)
    changed_odo = omega_factor != 1 or v_factor != 1 or omega_bias != 0 or noise_factor > 1
    out = {"folder": dst, "robots": todo}
    per = {}
    names = {f"Robot{r}_Odometry.dat": r for r in todo} if changed_odo else {}
    meas = {f"Robot{r}_Measurement.dat": r for r in todo} if outlier_frac > 0 else {}
    for p in sorted(src.glob("*.dat")):
        # robots in increasing order, odometry before measurement: a fixed draw order
        if p.name in names or p.name in meas:
            continue
        shutil.copyfile(p, dst / p.name)
    for r in todo:
        info = per.setdefault(r, {})
        if changed_odo:
            f = src / f"Robot{r}_Odometry.dat"
            lines, idx, a = _data_lines(f, 3, ("t", "v", "omega"))
            v = a[:, 1] * v_factor
            w = a[:, 2] * omega_factor + omega_bias
            if noise_factor > 1:
                k = math.sqrt(noise_factor - 1.0)
                sv = model["sigma_v_mps"] + model["sigma_v_frac"] * np.abs(v)
                sw = model["sigma_omega_radps"] + model["sigma_omega_frac"] * np.abs(w)
                v = v + k * sv * rng.standard_normal(len(v))
                w = w + k * sw * rng.standard_normal(len(w))
            _replace_rows(lines, idx, range(len(a)), np.column_stack([v, w]),
                          ("%.6f", "%.6f"))
            (dst / f.name).write_text("\n".join(lines), encoding="utf-8")
            info["odometry_rows"] = int(len(a))
        if outlier_frac > 0:
            f = src / f"Robot{r}_Measurement.dat"
            lines, idx, a = _data_lines(f, 4, ("t", "barcode", "range", "bearing"))
            is_lm = np.array([b2s.get(int(b), -1) in lm_subjects for b in a[:, 1]], bool)
            rows = np.flatnonzero(is_lm)
            n_out = int(round(outlier_frac * len(rows)))
            pick = np.sort(rng.choice(rows, size=n_out, replace=False)) if n_out else rows[:0]
            sign = np.where(rng.random((n_out, 2)) < 0.5, -1.0, 1.0)
            dr = sign[:, 0] * rng.uniform(*OUTLIER_RANGE_M, n_out)
            db = sign[:, 1] * rng.uniform(*OUTLIER_BEARING_RAD, n_out)
            r_new = a[pick, 2] + dr
            r_new = np.where(r_new < 0.3, a[pick, 2] + np.abs(dr), r_new)
            vals = np.zeros((len(a), 2))
            vals[pick] = np.column_stack([r_new, wrap_angle(a[pick, 3] + db)])
            _replace_rows(lines, idx, pick, vals, ("%.4f", "%.5f"))
            (dst / f.name).write_text("\n".join(lines), encoding="utf-8")
            info["landmark_sightings"] = int(len(rows))
            info["outliers"] = n_out
    out["per_robot"] = per
    return out


def perturbed_mrclam_copy(src, dst, *, omega_factor: float = 1.0, v_factor: float = 1.0,
                          omega_bias: float = 0.0, noise_factor: float = 1.0,
                          outlier_frac: float = 0.0, rng: np.random.Generator | None = None,
                          robots=None) -> Path:
    """Copy an MRCLAM folder with every robot's odometry ω ← f_ω ω + b, v ← f_v v (and,
    optionally, noise and outliers: :func:`perturb_mrclam`). Returns ``dst``."""
    return perturb_mrclam(src, dst, omega_factor=omega_factor, v_factor=v_factor,
                          omega_bias=omega_bias, noise_factor=noise_factor,
                          outlier_frac=outlier_frac, rng=rng, robots=robots)["folder"]


def with_heading_error(ds, delta_rad: float):
    """``ds`` whose start pose (where the filter and dead reckoning start) is rotated by
    ``delta_rad``; records and ground truth unchanged.

    Score such a run against the TRUE start (``run_dataset(..., score_start=``
    the original ``ds.start_pose``), otherwise anchoring the truth at the start would
    rotate the truth onto the error.

    Parameters
    ----------
    ds : Dataset
    delta_rad : float
        Heading error, rad (counter-clockwise).

    Returns
    -------
    Dataset
    """
    if not math.isfinite(delta_rad):
        raise InputError(f"bad value {delta_rad!r}", key="heading_error")
    start = np.array(ds.start_pose, float)
    start[2] = wrap_angle(start[2] + delta_rad)
    note = f"perturbation: start heading off by {math.degrees(delta_rad):g} deg"
    return dataclasses.replace(ds, start_pose=start, notes=tuple(ds.notes) + (note,))


def validation_metrics(res) -> dict:
    """The protocol's flat row of one dataset run (scalars only).

    Parameters
    ----------
    res : slamnav.datasets.runner.DatasetRun

    Returns
    -------
    dict
        The score vocabulary (``ate_rmse_m`` anchored, ``ate_aligned_rmse_m``, RPE,
        ``mean_pose_nees``, ``mean_nis``, ``map_rmse_m``, ``landmarks_*``), the pose
        NEES ``pose_nees_median`` and ``pose_nees_in_band`` (fraction inside
        :data:`NEES3_BAND`), ``dead_reckoning.ate_rmse_m`` / ``.ate_aligned_rmse_m``, the
        odometry scales used (``calibration.*``), the range bias estimated
        (``range_bias_m``, ``range_bias_std_m``, ``range_bias_beyond_prior``: when the
        filter has that state), the turn scale estimated (``turn_scale``,
        ``turn_scale_std``: with ``turn_scale_std`` > 0), the range and speed scales
        estimated (``range_scale``, ``speed_scale`` and their ``_std``: with those
        states), the association's scores against the dataset's own
        ids (``association.precision``, ``.wrong``, ``.duplicates``, ``.impure``,
        ``.first_wrong_t``: unknown association on a dataset that knows them),
        ``observations``, ``duration_s``, ``distance_m``.
    """
    m = res.metrics
    ds = res.dataset
    row = {k: m.get(k) for k in (
        "ate_rmse_m", "ate_aligned_rmse_m", "rpe_trans_rmse_m", "rpe_rot_rmse_rad",
        "final_position_error_m", "max_position_error_m", "heading_rmse_rad",
        "mean_pose_nees", "mean_nis", "map_rmse_m", "landmarks_mapped",
        "landmarks_matched", "spurious_landmarks", "landmarks_missed")}
    ne = {"n": 0}
    if ds.truth.th is not None and len(ds.truth.t):
        ne = nees_summary(pose_nees(res.run.times, res.run.poses, res.run.pose_covs,
                                    ds.truth))
    row["pose_nees_median"] = ne.get("median")
    row["pose_nees_in_band"] = ne.get("in_band")
    dr = m.get("dead_reckoning") or {}
    row["dead_reckoning.ate_rmse_m"] = dr.get("ate_rmse_m")
    row["dead_reckoning.ate_aligned_rmse_m"] = dr.get("ate_aligned_rmse_m")
    cal = ds.counts.get("calibration") or {}
    for k in ("omega_scale", "v_scale", "odom_lag_s", "fitted_lag_s", "odom_tau_s",
              "v_turn_coef"):
        if k in cal:
            row[f"calibration.{k}"] = cal[k]
    for k in ("range_bias_m", "range_bias_std_m", "range_bias_beyond_prior",
              "turn_scale", "turn_scale_std", "range_scale", "range_scale_std",
              "speed_scale", "speed_scale_std"):
        if k in m:
            row[k] = m[k]
    sc = m.get("association_scores")
    if sc:      # unknown association scored against the dataset's own ids
        for k in ("precision", "wrong", "duplicates", "impure", "first_wrong_t"):
            row[f"association.{k}"] = sc[k]
    row["observations"] = int((m.get("filter_counts") or {}).get("obs", 0))
    row["duration_s"] = float(ds.duration_s)
    row["distance_m"] = float(ds.distance_m)
    return row
