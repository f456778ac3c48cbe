"""Tables across a sweep: success rates, errors and times grouped by each swept parameter.

``summary.csv`` is long-form (``parameter,value,metric,n,mean,std,median,min,max``; a
boolean metric's mean is its rate) so any tool can pivot it; ``summary.md`` holds one
readable table per swept parameter; ``figures/metric_vs_<param>.png`` plots them.
Wall-clock times come from ``timings.csv`` (they are not in ``runs.csv``, which must be
byte-identical between engines).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

#: metrics shown first in tables and figures, when a kind produces them
KEY_METRICS = ("success", "reached_goal", "returned_home", "status", "collided",
               "final_position_error_m", "ate_rmse_m", "ate_aligned_rmse_m", "rpe_trans_rmse_m",
               "rpe_rot_rmse_rad", "mean_pose_nees", "mean_nis",
               "mean_landmark_nees", "map_rmse_m", "landmarks_mapped", "spurious_landmarks",
               "path_length_m", "min_clearance_m", "time_s", "wall_s")


def _cell(v: Any, other=str) -> str:
    """One CSV cell: None and non-finite floats empty, true/false, floats by repr,
    anything else through ``other``."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ""
    if isinstance(v, (int, str)):
        return str(v)
    return other(v)


def rows_to_csv(rows: Sequence[dict], columns: Sequence[str] | None = None) -> str:
    """Rows of dicts as CSV text (columns: union in first-seen order)."""
    if columns is None:
        columns = []
        for r in rows:
            columns += [k for k in r if k not in columns]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in columns])
    return buf.getvalue()


def _md(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.4g}"
    return str(v).replace("|", "\\|")


def markdown_table(rows: Sequence[dict], columns: Sequence[str] | None = None) -> str:
    """Rows of dicts as a GitHub markdown table."""
    if columns is None:
        columns = []
        for r in rows:
            columns += [k for k in r if k not in columns]
    if not columns:
        return "(no rows)"
    out = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        out.append("| " + " | ".join(_md(r.get(c)) for c in columns) + " |")
    return "\n".join(out)


def load_rows(plan, out_dir: str | Path) -> list[dict]:
    """Flat rows of the finished runs: ``seed``, the parameters, metrics, ``wall_s``."""
    from .sweep import read_rows
    rows = []
    for r in read_rows(plan, Path(out_dir)):
        s = r["spec"]
        row = {"seed": s.seed, **{f"param:{k}": v for k, v in s.params.items()}}
        row.update(r["metrics"])
        row["wall_s"] = r["wall_s"]
        rows.append(row)
    return rows


def _key(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, (list, tuple, dict)):
        import json
        return json.dumps(v, sort_keys=True)
    return str(v)


def metric_names(rows: Sequence[dict]) -> list[str]:
    """Metric columns (not seed/params), key metrics first."""
    names: list[str] = []
    for r in rows:
        names += [k for k in r if k not in names and k != "seed"
                  and not k.startswith("param:")]
    first = [m for m in KEY_METRICS if m in names]
    return first + [m for m in names if m not in first]


def stats(values: Sequence[Any]) -> dict | None:
    """n, mean, std, median, min, max of numbers or booleans (mean = rate); None if
    the values are text (then ``counts`` of each value)."""
    vals = [v for v in values if v is not None]
    if not vals:
        return {"n": 0, "mean": None, "std": None, "median": None, "min": None, "max": None}
    if all(isinstance(v, (bool, int, float)) for v in vals):
        a = np.asarray([float(v) for v in vals])
        a = a[np.isfinite(a)]
        if len(a) == 0:
            return {"n": 0, "mean": None, "std": None, "median": None, "min": None,
                    "max": None}
        return {"n": int(len(a)), "mean": float(a.mean()),
                "std": float(a.std(ddof=1)) if len(a) > 1 else 0.0,
                "median": float(np.median(a)), "min": float(a.min()), "max": float(a.max())}
    return None


def group_stats(rows: Sequence[dict], by: str | None) -> list[dict]:
    """Long-form statistics of every metric, per value of parameter ``by`` (or all)."""
    groups: dict[str, list[dict]] = {}
    for r in rows:
        value = "(all)" if by is None else _key(r.get(f"param:{by}"))
        groups.setdefault(value, []).append(r)
    out = []
    for value, rs in groups.items():
        for m in metric_names(rs):
            st = stats([r.get(m) for r in rs])
            if st is None:  # text: one row per distinct value, as a rate
                for txt in sorted({str(r.get(m)) for r in rs if r.get(m) is not None}):
                    rate = sum(str(r.get(m)) == txt for r in rs) / len(rs)
                    out.append({"parameter": by or "(all)", "value": value,
                                "metric": f"{m}={txt}", "n": len(rs), "mean": rate,
                                "std": None, "median": None, "min": None, "max": None})
                continue
            out.append({"parameter": by or "(all)", "value": value, "metric": m, **st})
    return out


def summarize(plan, out_dir: str | Path, figures: bool = True,
              jitter_seed: int = 0) -> list[Path]:
    """Write ``summary.csv``, ``summary.md`` and per-parameter figures.

    Parameters
    ----------
    plan : SweepPlan
    out_dir : str or Path
    figures : bool
        Also write ``figures/metric_vs_<param>.png``.
    jitter_seed : int
        Seed of the figures' dot jitter: each figure draws from a fresh
        ``numpy.random.default_rng(jitter_seed)``; recorded in ``summary.md``.

    Returns
    -------
    list of Path
        The files written.
    """
    from ..io.atomic import write_text
    out_dir = Path(out_dir)
    rows = load_rows(plan, out_dir)
    swept = plan.swept
    long: list[dict] = group_stats(rows, None)
    for p in swept:
        long += group_stats(rows, p)
    cols = ["parameter", "value", "metric", "n", "mean", "std", "median", "min", "max"]
    paths = [out_dir / "summary.csv", out_dir / "summary.md"]
    write_text(paths[0], rows_to_csv(long, cols))
    md = [f"# Sweep summary: {plan.kind} on {plan.scenario}", "",
          f"{len(rows)} of {len(plan.specs)} runs finished; seeds "
          f"{_seed_text(plan.seeds)}. Cells: mean ± std over the runs (a yes/no metric: "
          "its rate); wall_s is wall-clock time per run.", ""]
    key = [m for m in KEY_METRICS if any(r.get(m) is not None for r in rows)]
    md[-2] += " Key metrics only; every metric is in summary.csv."
    for p in [None] + swept:
        wide = _wide(long, p or "(all)", p)
        first = list(wide[0])[:2] if wide else []
        cols = first + [c for w in wide for c in w if c not in first and
                        (c in key or c.split("=")[0] in key)]
        cols = list(dict.fromkeys(cols))
        md += [f"## {'all runs' if p is None else 'by ' + p}", "",
               markdown_table(wide, cols), ""]
    draw = figures and rows and swept
    if draw:
        md += [f"Figures: `figures/metric_vs_<parameter>.png`, the runs' dots jittered "
               f"sideways with seed {int(jitter_seed)}.", ""]
    write_text(paths[1], "\n".join(md))
    if draw:
        from ..io.atomic import save_figure
        from ..viz.sweep import metrics_vs_param_figure
        for p in swept:
            order = []
            for s in plan.specs:
                k = _key(s.params.get(p))
                if k not in order:
                    order.append(k)
            names = figure_metrics(rows)
            if not names:
                continue
            data = {m: {v: [r.get(m) for r in rows if _key(r.get(f"param:{p}")) == v]
                        for v in order} for m in names}
            fig = metrics_vs_param_figure(p, order, data,
                                          rng=np.random.default_rng(jitter_seed))
            path = out_dir / "figures" / f"metric_vs_{_safe(p)}.png"
            save_figure(fig, path, dpi=110)
            paths.append(path)
    return paths


def _varies(rows: Sequence[dict], m: str) -> bool:
    vals = {repr(r.get(m)) for r in rows if r.get(m) is not None}
    return len(vals) > 1


def figure_metrics(rows: Sequence[dict], n: int = 7) -> list[str]:
    """Numeric metrics worth a panel: key ones first, constant ones left out, and the
    wall-clock time last."""
    names = [m for m in metric_names(rows) if m != "wall_s" and _varies(rows, m)
             and stats([r.get(m) for r in rows]) is not None][:n]
    return names + (["wall_s"] if any(r.get("wall_s") is not None for r in rows) else [])


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


def _seed_text(seeds: Sequence[int]) -> str:
    s = list(seeds)
    if s and s == list(range(s[0], s[0] + len(s))):
        return f"{s[0]}..{s[-1]}"
    return ", ".join(map(str, s))


def _wide(long: Sequence[dict], parameter: str, label: str | None) -> list[dict]:
    """One row per value of a parameter, one column per metric (mean ± std)."""
    rows: dict[str, dict] = {}
    for r in long:
        if r["parameter"] != parameter:
            continue
        row = rows.setdefault(r["value"], {(label or "group"): r["value"]})
        row.setdefault("n", r["n"])
        if r["mean"] is None:
            cell = ""
        elif r["std"] is None or r["metric"].startswith(("success", "reached", "returned",
                                                          "collided")) or "=" in r["metric"]:
            cell = f"{r['mean']:.3g}"
        else:
            cell = f"{r['mean']:.3g} ± {r['std']:.2g}"
        row[r["metric"]] = cell
    return list(rows.values())


__all__ = ["KEY_METRICS", "group_stats", "load_rows", "markdown_table", "metric_names",
           "rows_to_csv", "stats", "summarize"]
