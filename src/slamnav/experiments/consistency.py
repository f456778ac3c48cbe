"""Filter consistency over many runs: average NEES and NIS against the chi-square band.

For M independent runs of a consistent filter, the pose NEES at one time is chi-square
with 3 degrees of freedom in each run, so the average over the runs, times M, is
chi-square with 3M degrees of freedom: the average lies inside
``[chi2.ppf(a/2, 3M)/M, chi2.ppf(1-a/2, 3M)/M]`` with probability 1 - a (Bar-Shalom,
Li & Kirubarajan 2001, §5.4; Bailey et al. 2006, "Consistency of the EKF-SLAM
algorithm"). The same holds for the NIS (2 degrees of freedom per range-bearing
innovation) with M replaced by the number of innovations averaged at that time, and
for the final map NEES (2 per landmark).

Everything here is pure numpy/scipy over arrays; :func:`study` reads a sweep directory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np
from ..metrics.consistency import chi2_band, invariant_pose_nees, mahalanobis2

#: series names written by the runners: (time key, value key, dof)
SERIES = {
    "pose_nees": ("nees_t", "nees", 3),
    "nis": ("nis_t", "nis", 2),
}


@dataclass
class Curve:
    """An average of chi-square samples against time, with its band.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Times, s (bin starts when binned).
    mean : ndarray, shape (T,)
        Average of the samples at each time.
    n : ndarray, shape (T,), int
        Number of samples averaged at each time.
    lower, upper : ndarray, shape (T,)
        The ``prob`` band of the average.
    dof : int
    prob : float
    n_runs : int
        Runs that contributed.
    """
    t: np.ndarray
    mean: np.ndarray
    n: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    dof: int
    prob: float
    n_runs: int

    @property
    def inside(self) -> np.ndarray:
        """Boolean (T,): the average lies inside its band."""
        return (self.mean >= self.lower) & (self.mean <= self.upper)

    @property
    def fraction_inside(self) -> float:
        """Fraction of times at which the average is inside the band (NaN if none)."""
        return float(np.mean(self.inside)) if len(self.t) else math.nan

    @property
    def fraction_above(self) -> float:
        """Fraction of times above the band (over-confident filter)."""
        return float(np.mean(self.mean > self.upper)) if len(self.t) else math.nan

    @property
    def overall(self) -> float:
        """Average of every sample (all times, all runs), to compare with ``dof``."""
        tot = float(np.sum(self.n))
        return float(np.sum(self.mean * self.n) / tot) if tot else math.nan

    def overall_band(self) -> tuple[float, float]:
        """Band of :attr:`overall` if every sample were independent (a loose check)."""
        lo, hi = chi2_band(self.dof, int(np.sum(self.n)), self.prob)
        return float(lo), float(hi)


def average_over_runs(times: Sequence[np.ndarray], values: Sequence[np.ndarray], dof: int,
                      prob: float = 0.95, bin_s: float | None = None,
                      decimals: int = 6) -> Curve:
    """Average chi-square samples of many runs at each time.

    Parameters
    ----------
    times : sequence of ndarray, each shape (T_i,)
        Sample times of each run, s. Samples of one run may share a time (several
        innovations in one step).
    values : sequence of ndarray, each shape (T_i,)
        The NEES or NIS samples; NaN/inf samples are left out.
    dof : int
        Degrees of freedom of one sample.
    prob : float
        Band probability.
    bin_s : float, optional
        Group samples into time bins of this width (default: exact times, rounded to
        ``decimals``).

    Returns
    -------
    Curve
        At each time: the mean of all samples there, their count and the band
        ``chi2(dof*n)/n``.
    """
    ts, vs, n_runs = [], [], 0
    for t, v in zip(times, values):
        t = np.asarray(t, float).ravel()
        v = np.asarray(v, float).ravel()
        if t.shape != v.shape:
            raise ValueError(f"times {t.shape} and values {v.shape} differ")
        ok = np.isfinite(v) & np.isfinite(t)
        if np.any(ok):
            n_runs += 1
        ts.append(t[ok])
        vs.append(v[ok])
    t_all = np.concatenate(ts) if ts else np.zeros(0)
    v_all = np.concatenate(vs) if vs else np.zeros(0)
    if bin_s:
        keys = np.floor(t_all / bin_s + 1e-9) * bin_s
    else:
        keys = np.round(t_all, decimals)
    uniq, inv = np.unique(keys, return_inverse=True)
    count = np.bincount(inv, minlength=len(uniq))
    total = np.bincount(inv, weights=v_all, minlength=len(uniq))
    mean = np.divide(total, count, out=np.full(len(uniq), np.nan), where=count > 0)
    lo, hi = chi2_band(dof, count, prob)
    return Curve(t=uniq, mean=mean, n=count.astype(int), lower=lo, upper=hi, dof=dof,
                 prob=prob, n_runs=n_runs)


def map_nees_check(per_run_sums: Iterable[float], per_run_counts: Iterable[int],
                   prob: float = 0.95) -> dict:
    """Final map NEES over runs: average per landmark against chi2(2N)/N.

    Parameters
    ----------
    per_run_sums : iterable of float
        Sum of the landmark NEES of each run (matched landmarks only).
    per_run_counts : iterable of int
        Number of landmarks in each sum.

    Returns
    -------
    dict
        ``map_nees`` (average per landmark), ``map_nees_lower``, ``map_nees_upper``,
        ``map_nees_inside`` (bool), ``map_landmarks`` (N).
    """
    s = np.asarray(list(per_run_sums), float)
    c = np.asarray(list(per_run_counts), float)
    ok = np.isfinite(s) & (c > 0)
    n = int(np.sum(c[ok]))
    if n == 0:
        return {"map_nees": None, "map_nees_lower": None, "map_nees_upper": None,
                "map_nees_inside": None, "map_landmarks": 0}
    avg = float(np.sum(s[ok]) / n)
    lo, hi = chi2_band(2, n, prob)
    return {"map_nees": avg, "map_nees_lower": float(lo), "map_nees_upper": float(hi),
            "map_nees_inside": bool(lo <= avg <= hi), "map_landmarks": n}


# ------------------------------------------------------------------ sweep-level study

@dataclass
class GroupStudy:
    """Consistency of one group of runs (one parameter combination)."""
    label: str
    params: dict
    n_runs: int
    curves: dict  # name -> Curve
    map: dict


def study(plan, out_dir: str | Path, prob: float = 0.95, bin_s: float | None = None,
          group_by: Sequence[str] | None = None) -> list[GroupStudy]:
    """Consistency of every parameter combination of a finished sweep.

    Parameters
    ----------
    plan : slamnav.experiments.sweep.SweepPlan
    out_dir : path
        The sweep directory (reads ``runs/<key>.json`` and ``.npz``).
    prob : float
        Band probability.
    bin_s : float, optional
        Time bins for the NIS (and NEES) averages.
    group_by : list of str, optional
        Parameters that define a group; default every swept parameter.

    Returns
    -------
    list of GroupStudy
        In plan order.
    """
    from .sweep import read_run, read_series
    names = list(plan.swept if group_by is None else group_by)
    groups: dict[str, dict] = {}
    for spec in plan.specs:
        rec = read_run(Path(out_dir), spec.key)
        if rec is None:
            continue
        params = {n: spec.params.get(n) for n in names}
        label = ", ".join(f"{n}={_short(v)}" for n, v in params.items()) or "all runs"
        g = groups.setdefault(label, {"params": params, "series": [], "map": []})
        g["series"].append(read_series(Path(out_dir), spec.key))
        m = rec["metrics"]
        g["map"].append((m.get("map_nees_sum"), m.get("map_nees_count") or 0))
    out = []
    for label, g in groups.items():
        curves = {}
        for name, (tk, vk, dof) in SERIES.items():
            have = [s for s in g["series"] if tk in s and vk in s]
            if have:
                curves[name] = average_over_runs([s[tk] for s in have], [s[vk] for s in have],
                                                 dof, prob=prob, bin_s=bin_s)
        sums = [math.nan if s is None else s for s, _ in g["map"]]
        mp = map_nees_check(sums, [c for _, c in g["map"]], prob=prob)
        out.append(GroupStudy(label=label, params=g["params"], n_runs=len(g["series"]),
                              curves=curves, map=mp))
    return out


def _short(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def study_table(groups: Sequence[GroupStudy]) -> list[dict]:
    """One row per group: runs, average NEES/NIS, their bands, fraction inside."""
    rows = []
    for g in groups:
        row: dict = {**g.params} if g.params else {"group": g.label}
        row["runs"] = g.n_runs
        for name, c in g.curves.items():
            row[f"mean_{name}"] = c.overall   # the score vocabulary: mean_pose_nees, mean_nis
            row[f"{name}_inside"] = c.fraction_inside
            row[f"{name}_above"] = c.fraction_above
        row.update(g.map)
        rows.append(row)
    return rows


def write_study(groups: Sequence[GroupStudy], out_dir: str | Path,
                figures: bool = True) -> list[Path]:
    """Write ``consistency.csv``, ``consistency.md`` and the figures; return the paths."""
    from ..io.atomic import write_text
    from .summary import markdown_table, rows_to_csv
    out_dir = Path(out_dir)
    rows = study_table(groups)
    paths = [out_dir / "consistency.csv", out_dir / "consistency.md"]
    write_text(paths[0], rows_to_csv(rows))
    prob = next((c.prob for g in groups for c in g.curves.values()), 0.95)
    md = [f"# Consistency ({prob:.0%} chi-square band)", "",
          "Expected means: pose NEES 3 (dof 3), NIS 2 (dof 2 per innovation), map NEES 2 "
          "(dof 2 per landmark, final map). `_inside` = fraction of time steps at which "
          "the average over the runs lies inside its band chi2(dof*M)/M; `_above` = above "
          "it (over-confident). `map_nees_lower/upper` = band of the average over all "
          "matched landmarks of all runs.", "",
          markdown_table(rows)]
    write_text(paths[1], "\n".join(md) + "\n")
    if figures and any(g.curves for g in groups):
        from ..io.atomic import save_figure
        from ..viz.sweep import consistency_comparison_figure, consistency_figure
        for i, g in enumerate(groups):
            if not g.curves:
                continue
            p = out_dir / "figures" / f"consistency_{i:02d}.png"
            save_figure(consistency_figure(g.curves, title=g.label, n_runs=g.n_runs), p,
                        dpi=110)
            paths.append(p)
        if len(groups) > 1:
            p = out_dir / "figures" / "consistency_comparison.png"
            save_figure(consistency_comparison_figure(groups), p, dpi=110)
            paths.append(p)
    return paths


__all__ = ["Curve", "GroupStudy", "SERIES", "average_over_runs", "chi2_band",
           "heading_unknown_drive", "map_nees_check", "study", "study_table", "write_study"]


def heading_unknown_drive(seed: int, sigma0: float, steps: int = 200, **settings):
    """A drive that starts with the heading unknown: the robot's start heading is drawn
    from N(0, σ0²) (the filter is told σ0 and starts at heading 0), then ``steps``
    odometry steps of 0.3 m (turning left 0.06 rad per step for 60 steps, then right
    0.03, alternating) past 20 landmarks in a 20 × 20 m square, seen to 6 m within
    ±1 rad with known ids (σ 0.1 m, 0.02 rad); odometry noise σ (0.02 m, 0.01 m,
    0.01 rad) per step, known to the filter. Everything drawn from
    ``numpy.random.default_rng(seed)``.

    ``settings`` are further ``SlamSettings`` (e.g. ``invariant=True``, ``fej=True``).

    Returns
    -------
    nees, nees_invariant : ndarray, shape (steps,)
        The pose NEES after each step in x, y, θ and in the invariant error's
        coordinates (:func:`slamnav.metrics.consistency.invariant_pose_nees`).
    """
    from ..config.slam import SlamSettings
    from ..geometry import wrap_angle
    from ..models.motion import odometry_step
    from ..slam import EkfSlam
    from ..types import Odom

    rng = np.random.default_rng(seed)
    L = rng.uniform(-10, 10, (20, 2))
    x = np.array([0.0, 0.0, rng.normal(0, sigma0)])
    settings.setdefault("kernels", "numpy")
    e = EkfSlam(SlamSettings(association="known", sigma_range_m=0.1, sigma_bearing_rad=0.02,
                             initial_pose_std=(0.0, 0.0, sigma0), **settings))
    Q = np.diag([0.02 ** 2, 0.01 ** 2, 0.01 ** 2])
    est, cov, true = np.empty((steps, 3)), np.empty((steps, 3, 3)), np.empty((steps, 3))
    for k in range(steps):
        d = np.array([0.3, 0.0, 0.06 if (k // 60) % 2 == 0 else -0.03])
        x = np.array(odometry_step(*x, *(d + rng.multivariate_normal(np.zeros(3), Q)))[:3])
        e.predict(Odom(k + 1.0, d, Q))
        rel = L - x[:2]
        br = wrap_angle(np.arctan2(rel[:, 1], rel[:, 0]) - x[2])
        vis = np.flatnonzero((np.hypot(rel[:, 0], rel[:, 1]) < 6) & (np.abs(br) < 1.0))
        if vis.size:
            r = np.hypot(rel[vis, 0], rel[vis, 1]) + rng.normal(0, 0.1, vis.size)
            e.update(k + 1.0, np.c_[r, wrap_angle(br[vis] + rng.normal(0, 0.02, vis.size))],
                     vis.tolist())
        est[k], cov[k], true[k] = e.pose, e.pose_cov, x
    err = est - true
    err[:, 2] = wrap_angle(err[:, 2])
    return mahalanobis2(err, cov), invariant_pose_nees(est, cov, true)
