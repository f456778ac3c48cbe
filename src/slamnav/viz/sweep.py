"""Figures of a sweep: consistency plots (after Bailey et al. 2006) and metrics against
parameters. Object API only (no pyplot); save with :func:`slamnav.io.atomic.save_figure`.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

_TITLES = {"pose_nees": "average pose NEES (dof 3)",
           "nis": "average NIS (dof 2 per innovation)"}


def plot_consistency(ax, curve, label: str | None = None, color: str = "C0",
                     band: bool = True) -> None:
    """Draw one average-NEES/NIS curve and its chi-square band on ``ax``.

    Parameters
    ----------
    ax : matplotlib Axes
    curve : slamnav.experiments.consistency.Curve
    label : str, optional
    color : str
    band : bool
        Shade the ``curve.prob`` band and draw the expected value ``dof``.
    """
    t = np.asarray(curve.t)
    if band:
        ax.fill_between(t, curve.lower, curve.upper, color="0.85", step="mid",
                        label=f"{curve.prob:.0%} band, χ²({curve.dof}·M)/M", zorder=0)
        ax.axhline(curve.dof, color="0.4", lw=0.8, ls="--", zorder=1)
    ax.plot(t, curve.mean, color=color, lw=1.0, label=label, zorder=2)
    top = np.nanmax(curve.mean) if len(t) else 1.0
    hi = np.nanmax(curve.upper) if len(t) else 1.0
    if np.isfinite(top) and np.isfinite(hi) and top > 10 * hi:
        ax.set_yscale("log")
    ax.set_xlabel("time (s)")


def consistency_figure(curves: Mapping[str, object], title: str = "",
                       n_runs: int | None = None) -> Figure:
    """Pose NEES and NIS averaged over runs against time, each with its band.

    Parameters
    ----------
    curves : dict
        ``"pose_nees"`` and/or ``"nis"`` -> :class:`~slamnav.experiments.consistency.Curve`.
    title : str
    n_runs : int, optional
        Shown in the title (M).
    """
    names = [n for n in ("pose_nees", "nis") if n in curves] or list(curves)
    fig = Figure(figsize=(7.5, 2.8 * len(names)), layout="constrained")
    axes = fig.subplots(len(names), 1, squeeze=False)[:, 0]
    for ax, name in zip(axes, names):
        c = curves[name]
        plot_consistency(ax, c, label=f"mean over runs ({c.fraction_inside:.0%} inside)")
        ax.set_ylabel(_TITLES.get(name, name))
        ax.legend(loc="upper right", fontsize=8)
    m = f"M = {n_runs} runs" if n_runs is not None else ""
    fig.suptitle(" — ".join(s for s in (title, m) if s), fontsize=10)
    return fig


def consistency_comparison_figure(groups: Sequence[object]) -> Figure:
    """Average pose NEES and NIS of several groups (e.g. association modes) overlaid.

    Parameters
    ----------
    groups : sequence of slamnav.experiments.consistency.GroupStudy
    """
    names = [n for n in ("pose_nees", "nis") if any(n in g.curves for g in groups)]
    fig = Figure(figsize=(7.5, 2.8 * max(1, len(names))), layout="constrained")
    axes = fig.subplots(max(1, len(names)), 1, squeeze=False)[:, 0]
    for ax, name in zip(axes, names):
        first = True
        for i, g in enumerate(groups):
            if name not in g.curves:
                continue
            c = g.curves[name]
            plot_consistency(ax, c, label=f"{g.label} ({c.fraction_inside:.0%} in)",
                             color=f"C{i % 10}", band=first)
            first = False
        ax.set_ylabel(_TITLES.get(name, name))
        ax.legend(loc="upper right", fontsize=7)
    fig.suptitle("consistency by parameter combination", fontsize=10)
    return fig


def metrics_vs_param_figure(param: str, values: Sequence[str],
                            data: Mapping[str, Mapping[str, Sequence]], *,
                            rng: np.random.Generator) -> Figure:
    """Each metric against the values of one swept parameter.

    Parameters
    ----------
    param : str
        The parameter (dotted key).
    values : sequence of str
        Its values, in sweep order (the x axis, categorical).
    data : dict
        ``metric -> value -> list of per-run numbers or booleans (None = missing)``.
        Drawn as the runs (dots) and their mean ± std (bar); a boolean's mean is a rate.
    rng : numpy.random.Generator
        Draws the dots' sideways jitter (±0.12 of a category), so that equal values stay
        visible; the same generator state gives the same figure bytes.
    """
    metrics = list(data)
    ncol = 2 if len(metrics) > 1 else 1
    nrow = math.ceil(len(metrics) / ncol)
    fig = Figure(figsize=(4.2 * ncol, 2.6 * nrow), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    x = np.arange(len(values))
    for ax, m in zip(axes, metrics):
        flat = [y for v in values for y in data[m].get(v, []) if y is not None]
        if flat and all(isinstance(y, bool) for y in flat):  # a rate: bars, no spread
            rates = [np.mean([bool(y) for y in data[m].get(v, []) if y is not None])
                     if any(y is not None for y in data[m].get(v, [])) else np.nan
                     for v in values]
            ax.bar(x, rates, color="C0", width=0.6)
            ax.set_ylim(0, 1.05)
            ax.set_xticks(x, [str(v) for v in values], rotation=30 if len(values) > 4 else 0,
                          fontsize=8)
            ax.set_title(f"{m} (rate)", fontsize=9)
            ax.set_xlabel(param, fontsize=8)
            continue
        means, stds = [], []
        for i, v in enumerate(values):
            ys = np.asarray([float(y) for y in data[m].get(v, []) if y is not None], float)
            ys = ys[np.isfinite(ys)]
            if len(ys):
                ax.plot(i + rng.uniform(-0.12, 0.12, len(ys)), ys, ".", color="0.6",
                        ms=3, zorder=1)
            means.append(ys.mean() if len(ys) else np.nan)
            stds.append(ys.std(ddof=1) if len(ys) > 1 else 0.0)
        ax.errorbar(x, means, yerr=stds, fmt="o-", color="C0", capsize=3, zorder=2)
        ax.set_xticks(x, [str(v) for v in values], rotation=30 if len(values) > 4 else 0,
                      fontsize=8)
        ax.set_title(m, fontsize=9)
        ax.set_xlabel(param, fontsize=8)
    for ax in axes[len(metrics):]:
        ax.set_visible(False)
    return fig


__all__ = ["consistency_comparison_figure", "consistency_figure", "metrics_vs_param_figure",
           "plot_consistency"]
