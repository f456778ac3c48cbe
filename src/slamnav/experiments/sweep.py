"""Sweeps: seeds x parameter values, resumable, identical whichever engine runs them.

A sweep is planned first (:func:`plan_sweep`): every parameter combination is resolved
into validated scenario settings BEFORE any run starts, so a bad key fails at once with
a "did you mean". Each run is keyed by a hash of its kind, the canonical JSON of its
resolved settings and its seed. :func:`run_sweep` skips runs whose result file exists,
executes the others on an engine (:mod:`.engines`), and writes every finished run
atomically as its own files — ``runs/<key>.npz`` (time series), optional
``runs/<key>/`` (per-run result directory), then ``runs/<key>.json``, which marks the run
as done — BEFORE counting it. A kill loses at most the runs in flight and never
duplicates one. ``runs.csv`` is then rebuilt from those files in plan order, so the same
sweep gives the same bytes whichever engine ran it. Wall-clock times, which differ from
run to run, go to ``timings.csv``, not ``runs.csv``.

Directory layout (``DIR``)::

    sweep.json     the plan: scenario, kind, seeds, axes, fixed overrides
    runs.csv       one row per finished run: key, kind, scenario, seed, params, metrics
    timings.csv    key, wall_s, host, pid of each finished run
    failures.csv   runs that raised (retried on the next invocation)
    runs/<key>.json, runs/<key>.npz, runs/<key>/   per-run files
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from ..config.base import parse_value as _parse_scalar
from ..config.base import read_toml
from ..errors import ConfigError, InputError
from ..io.atomic import atomic_open, write_bytes, write_json, write_text
from .engines import Engine, TaskLost, make_engine
from .runners import (DEFAULT_SEEDS, KINDS, RESOLVERS, RunSpec, check_kind, execute_run,
                      resolve_runner)

FORMAT = 1


# ------------------------------------------------------------------ parsing

#: Most runs (combinations x seeds) one sweep plans: a bigger one is refused at once
#: rather than planned for minutes (split it into several sweeps)
MAX_RUNS = 100_000


def parse_seeds(text: str | int | Sequence[int]) -> list[int]:
    """Seeds from ``"A:B"`` (A..B-1), ``"A:B:STEP"``, ``"7"`` or ``"1,5,9"``.

    >>> parse_seeds("0:4")
    [0, 1, 2, 3]
    >>> parse_seeds("3,1")
    [3, 1]
    """
    if isinstance(text, int):
        return [text]
    if not isinstance(text, str):
        return [int(s) for s in text]
    try:
        seeds: list[int] = []
        for part in text.split(","):
            part = part.strip()
            if ":" in part:
                bits = [int(b) for b in part.split(":")]
                if len(bits) not in (2, 3) or (len(bits) == 3 and bits[2] <= 0):
                    raise ValueError
                if any(abs(b) >= 2**63 for b in bits):  # len(range) would overflow
                    raise InputError(f"seeds must be < 2**63 (got {text!r})", key="--seeds")
                span = range(*bits)
                if len(seeds) + len(span) > MAX_RUNS:  # before building the list
                    raise InputError(f"{len(seeds) + len(span)} seeds in {text!r}; a sweep "
                                     f"runs at most {MAX_RUNS}", key="--seeds")
                seeds.extend(span)
            else:
                seeds.append(int(part))
    except ValueError:
        raise InputError(f"bad seeds {text!r}; expected A:B (A..B-1), A:B:STEP, N or "
                         "N,M,...", key="--seeds") from None
    if not seeds:
        raise InputError(f"no seeds in {text!r} (A:B runs A..B-1)", key="--seeds")
    if len(set(seeds)) != len(seeds):
        raise InputError(f"repeated seeds in {text!r}", key="--seeds")
    if any(s < 0 for s in seeds):
        raise InputError(f"seeds must be >= 0 (got {text!r})", key="--seeds")
    if any(s >= 2**63 for s in seeds):
        raise InputError(f"seeds must be < 2**63 (got {text!r})", key="--seeds")
    if len(seeds) > MAX_RUNS:
        raise InputError(f"{len(seeds)} seeds; a sweep runs at most {MAX_RUNS}",
                         key="--seeds")
    return seeds


def parse_value(text: str) -> Any:
    """A ``--set`` value as a TOML scalar or array; bare words are strings, also inside
    a list (``[nn, jcbb]``); a malformed array, table or string raises.

    >>> parse_value("0.5"), parse_value("true"), parse_value("nn"), parse_value("[nn, 2]")
    (0.5, True, 'nn', ['nn', 2])
    """
    t = text.strip()
    if t.startswith(("[", "{", '"', "'")):
        try:
            return tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            if t.startswith("[") and t.endswith("]"):
                return [parse_value(p) for p in _split_top(t[1:-1])]
            raise
    return _parse_scalar(text)


def _split_top(text: str) -> list[str]:
    """Split on commas outside brackets and quotes."""
    parts, depth, quote, cur = [], 0, None, ""
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
            continue
        cur += ch
    if cur.strip() or parts:
        parts.append(cur)
    if depth or quote or any(not p.strip() for p in parts):
        raise tomllib.TOMLDecodeError(f"unbalanced or empty item in [{text}]")
    return parts


def parse_sets(items: Iterable[str]) -> tuple[dict, dict]:
    """``key=value`` options into (fixed overrides, axes).

    A list value (``key=[a,b,c]``) is an axis of the parameter product; anything else
    is a fixed override. To set a list-valued setting to one value, give a one-element
    axis: ``start_pose=[[0,0,0]]``.
    """
    fixed: dict[str, Any] = {}
    axes: dict[str, list] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise InputError(f"expected key=value, got {item!r}", key="--set")
        try:
            value = parse_value(text)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"bad value {text!r}: {exc}", key=key) from None
        if key in fixed or key in axes:
            raise InputError("given twice", key=key)
        if isinstance(value, list):
            if not value:
                raise InputError("empty list of values", key=key)
            axes[key] = value
        else:
            fixed[key] = value
    return fixed, axes


def _flatten(d: Mapping, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, name + "."))
        else:
            out[name] = v
    return out


def read_grid(path: str | Path) -> tuple[dict, dict, list[dict]]:
    """A TOML grid file into (fixed, axes, cases).

    Every leaf (dotted keys or tables) is a setting: a list is an axis, a scalar a
    fixed override. An optional array of tables ``[[case]]`` lists explicit
    combinations, multiplied with the axes::

        seeds = "0:20"            # optional; --seeds wins
        "slam.gate_prob" = [0.95, 0.99]
        [[case]]
        "slam.association" = "nn"
        [[case]]
        "slam.association" = "jcbb"
    """
    path = Path(path)
    data = read_toml(path, InputError)
    cases_raw = data.pop("case", [])
    data.pop("seeds", None)
    if not isinstance(cases_raw, list) or not all(isinstance(c, Mapping) for c in cases_raw):
        raise InputError("'case' must be an array of tables ([[case]])", path=str(path),
                         key="case")
    fixed: dict[str, Any] = {}
    axes: dict[str, list] = {}
    for k, v in _flatten(data).items():
        if isinstance(v, list):
            if not v:
                raise InputError("empty list of values", path=str(path), key=k)
            axes[k] = v
        else:
            fixed[k] = v
    cases = [_flatten(c) for c in cases_raw]
    return fixed, axes, cases


def grid_seeds(path: str | Path) -> list[int] | None:
    """The optional ``seeds`` entry of a grid file."""
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None
    return None if "seeds" not in data else parse_seeds(data["seeds"])


def combinations(axes: Mapping[str, Sequence], cases: Sequence[Mapping] = ()) -> list[dict]:
    """The product of ``cases`` (or one empty case) and every axis, in the given order."""
    names = list(axes)
    out = []
    for case in (cases or [{}]):
        for values in itertools.product(*(axes[n] for n in names)):
            combo = dict(case)
            combo.update(zip(names, values))
            out.append(combo)
    return out


# ------------------------------------------------------------------ planning

def canonical_json(obj: Any) -> str:
    """Sorted keys, no spaces, no NaN: the text that is hashed."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def settings_dict(settings: Any) -> dict:
    """Resolved settings as plain JSON data."""
    if hasattr(settings, "model_dump"):
        return settings.model_dump(mode="json")
    return json.loads(canonical_json(settings))


def run_key(kind: str, settings: Any, seed: int) -> str:
    """Hash of kind + canonical settings JSON + seed (16 hex digits)."""
    text = canonical_json({"kind": kind, "seed": int(seed),
                           "settings": settings_dict(settings)})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def run_keys(kind: str, settings: Any, seeds: Sequence[int]) -> list[str]:
    """``[run_key(kind, settings, s) for s in seeds]``, the settings serialised once
    (the same text as :func:`canonical_json` of the whole: keys kind < seed < settings)."""
    head = '{"kind":' + canonical_json(kind) + ',"seed":'
    tail = ',"settings":' + canonical_json(settings_dict(settings)) + "}"
    return [hashlib.sha256(f"{head}{int(s)}{tail}".encode()).hexdigest()[:16]
            for s in seeds]


@dataclass
class SweepPlan:
    """Every run of a sweep, validated, in a fixed order (combination, then seed)."""
    scenario: str
    kind: str
    seeds: list[int]
    fixed: dict
    axes: dict
    cases: list
    specs: list[RunSpec]

    @property
    def param_names(self) -> list[str]:
        """Columns of the parameters: axes/cases first (given order), then fixed."""
        names: list[str] = []
        for c in self.cases:
            names += [k for k in c if k not in names]
        names += [k for k in self.axes if k not in names]
        names += [k for k in self.fixed if k not in names]
        return names

    @property
    def swept(self) -> list[str]:
        """Parameters that take more than one value."""
        out = []
        for n in self.param_names:
            vals = {canonical_json(s.params.get(n)) for s in self.specs}
            if len(vals) > 1:
                out.append(n)
        return out

    def describe(self) -> dict:
        return {"format": FORMAT, "scenario": self.scenario, "kind": self.kind,
                "seeds": self.seeds, "fixed": self.fixed, "axes": self.axes,
                "cases": self.cases, "n_runs": len(self.specs),
                "keys": [s.key for s in self.specs]}


def _default_resolve(scenario: str, overrides: Mapping[str, Any]):
    from ..config.scenario import load_scenario
    return load_scenario(scenario, overrides=dict(overrides) or None)


def _check_world(settings, seed, combo) -> None:
    """Build the world of the first seed: a start or goal inside an obstacle is the
    user's error (exit 2, as ``simulate`` says), not a run failure (exit 1)."""
    if seed is None or not hasattr(settings, "world"):
        return
    from ..simulation.run import build_scenario_world
    try:
        build_scenario_world(settings, seed)
    except ConfigError as exc:
        where = ", ".join(f"{k}={v!r}" for k, v in combo.items())
        raise ConfigError(f"{exc.reason} (seed {seed}{', combination ' + where if where else ''})",
                          path=exc.path, key=exc.key) from None


def plan_sweep(scenario: str, seeds: Sequence[int], *, fixed: Mapping[str, Any] | None = None,
               axes: Mapping[str, Sequence] | None = None, cases: Sequence[Mapping] = (),
               kind: str = "slam", save: bool = False,
               resolve: Callable[[str, Mapping[str, Any]], Any] | None = None,
               runner: str | None = None) -> SweepPlan:
    """Resolve and validate every run of a sweep.

    Parameters
    ----------
    scenario : str
        Bundled scenario name or TOML path.
    seeds : sequence of int
    fixed : dict, optional
        Dotted key -> value, applied to every run.
    axes : dict, optional
        Dotted key -> list of values; their product is swept.
    cases : list of dict, optional
        Explicit combinations, multiplied with the axes.
    kind : str
        ``slam``, ``navigate``, ``mission``, ``dataset`` or ``mrclam-sim``.
    save : bool
        Keep a per-run result directory ``runs/<key>/``.
    resolve : callable, optional
        ``resolve(scenario, overrides) -> settings``; default the kind's
        (:data:`.runners.RESOLVERS`), else :func:`slamnav.config.scenario.load_scenario`.
    runner : str, optional
        ``module:function`` replacing the kind's runner (for custom studies).

    Raises
    ------
    ConfigError
        For the first combination with a bad key or value, before anything runs.
    """
    fixed = dict(fixed or {})
    axes = {k: list(v) for k, v in (axes or {}).items()}
    cases = [dict(c) for c in cases]
    if runner is None:
        if kind not in KINDS:
            raise InputError(f"unknown kind {kind!r}; expected one of: {', '.join(KINDS)}",
                             key="--kind")
        runner = KINDS[kind]
    if resolve is None:
        resolve = resolve_runner(RESOLVERS[kind]) if kind in RESOLVERS else _default_resolve
    seeds = [int(s) for s in seeds]
    n_combos = max(len(cases), 1) * math.prod(len(v) for v in axes.values())
    if n_combos * len(seeds) > MAX_RUNS:
        # refuse before resolving (and validating) millions of combinations
        raise InputError(f"{n_combos} combination(s) x {len(seeds)} seeds = "
                         f"{n_combos * len(seeds)} runs; a sweep runs at most {MAX_RUNS}")
    specs: list[RunSpec] = []
    for index, combo in enumerate(combinations(axes, cases)):
        overrides = {**fixed, **combo}
        try:
            settings = resolve(scenario, overrides)
        except ConfigError as exc:
            where = ", ".join(f"{k}={v!r}" for k, v in combo.items())
            if where and exc.key is not None:
                hint = ""
                if any(exc.key == k or exc.key.startswith(k + ".") for k in axes):
                    hint = ("; a list sweeps its items: to set a list-valued setting "
                            "write KEY=[[a,b]]")
                raise ConfigError(f"{exc.reason} (in combination {where}){hint}",
                                  path=exc.path, key=exc.key) from None
            raise
        if runner == KINDS.get(kind):
            check_kind(kind, settings)
            _check_world(settings, seeds[0] if seeds else None, combo)
        params = {k: overrides[k] for k in overrides}
        for seed, key in zip(seeds, run_keys(kind, settings, seeds)):
            specs.append(RunSpec(key=key, kind=kind, runner=runner,
                                 settings=settings, seed=seed, params=params, index=index,
                                 save=save))
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise InputError("two combinations resolve to the same settings (a value repeated?)")
    return SweepPlan(scenario=str(scenario), kind=kind, seeds=seeds, fixed=fixed, axes=axes,
                     cases=cases, specs=specs)


# ------------------------------------------------------------------ running

@dataclass
class SweepReport:
    """What :func:`run_sweep` did."""
    out_dir: Path
    n_runs: int
    n_skipped: int = 0
    n_done: int = 0
    n_failed: int = 0
    n_stale: int = 0
    """Skipped runs that other slamnav code made (same settings and seed)."""
    failures: list = field(default_factory=list)
    engine: str = ""
    rows: list = field(default_factory=list)


def run_dir(out_dir: Path) -> Path:
    return Path(out_dir) / "runs"


def is_done(out_dir: Path, key: str) -> bool:
    """True when ``runs/<key>.json`` exists, parses and names ``key``."""
    p = run_dir(out_dir) / f"{key}.json"
    try:
        return json.loads(p.read_text(encoding="utf-8")).get("key") == key
    except (OSError, ValueError):
        return False


def save_run(out_dir: Path, spec: RunSpec, res: Mapping[str, Any]) -> None:
    """Write one finished run: series, result files, then the JSON that marks it done."""
    rd = run_dir(out_dir)
    has_series = bool(res["series"])
    if has_series:
        buf = io.BytesIO()
        np.savez(buf, **{k: np.asarray(v) for k, v in sorted(res["series"].items())})
        write_bytes(rd / f"{spec.key}.npz", buf.getvalue())
    for rel, data in sorted(res["files"].items()):
        write_bytes(rd / spec.key / rel, data)
    write_json(rd / f"{spec.key}.json", {
        "format": FORMAT, "key": spec.key, "kind": spec.kind, "seed": spec.seed,
        "params": dict(spec.params), "metrics": res["metrics"], "has_series": has_series,
        "files": sorted(res["files"]), "settings": settings_dict(spec.settings),
        "wall_s": res["wall_s"], "host": res["host"], "pid": res["pid"],
        "env": res.get("env", {})})
    err = rd / f"{spec.key}.error.txt"
    err.unlink(missing_ok=True)


def run_sweep(plan: SweepPlan, out_dir: str | Path, engine: Engine | None = None, *,
              workers: int | None = None, scheduler: str | None = None,
              progress: bool = False,
              on_result: Callable[[RunSpec, dict], None] | None = None,
              timeout_s: float | None = None) -> SweepReport:
    """Run the unfinished runs of ``plan`` and rebuild the tables in ``out_dir``.

    Parameters
    ----------
    plan : SweepPlan
    out_dir : path
    engine : Engine, optional
        Default :func:`.engines.make_engine` (``workers``, ``scheduler``); an engine
        passed in is not closed here.
    progress : bool
        Show a tqdm progress bar on stderr.
    on_result : callable, optional
        Called after each run is saved (tests use it to interrupt a sweep).
    timeout_s : float, optional
        Seconds to wait for the Dask ``scheduler`` [:data:`.engines.DASK_TIMEOUT_S`].

    Returns
    -------
    SweepReport
    """
    out_dir = Path(out_dir)
    write_json(out_dir / "sweep.json", plan.describe())
    todo = [s for s in plan.specs if not is_done(out_dir, s.key)]
    report = SweepReport(out_dir=out_dir, n_runs=len(plan.specs),
                         n_skipped=len(plan.specs) - len(todo))
    if report.n_skipped:
        from .runners import code_fingerprint
        now = code_fingerprint()
        pending = {s.key for s in todo}
        report.n_stale = sum(
            1 for s in plan.specs if s.key not in pending and
            ((read_run(out_dir, s.key) or {}).get("env") or {}).get("code") not in (now, None))
    own = engine is None
    if todo:
        if own:
            kw = {} if timeout_s is None else {"timeout_s": timeout_s}
            engine = make_engine(workers=workers, scheduler=scheduler, **kw)
        report.engine = engine.name
        from tqdm import tqdm
        bar = tqdm(total=len(todo), disable=not progress, desc="sweep", unit="run",
                   dynamic_ncols=True, leave=True)
        try:
            for i, res in engine.map_unordered(execute_run, todo):
                spec = todo[i]
                if isinstance(res, TaskLost):
                    res = {"ok": False, "error": f"task lost: {res}", "traceback": None}
                if res["ok"]:
                    save_run(out_dir, spec, res)
                    report.n_done += 1
                else:
                    report.n_failed += 1
                    report.failures.append((spec, res["error"]))
                    write_text(run_dir(out_dir) / f"{spec.key}.error.txt",
                               f"{res['error']}\n\n{res.get('traceback') or ''}")
                    bar.set_postfix(failed=report.n_failed)
                bar.update(1)
                if on_result is not None:
                    on_result(spec, res)
        finally:
            bar.close()
            if own:
                engine.close()
            write_tables(plan, out_dir)
    else:
        write_tables(plan, out_dir)
    report.rows = read_rows(plan, out_dir)
    return report


# ------------------------------------------------------------------ tables

def _fmt(v: Any) -> str:
    from .summary import _cell
    return _cell(v, canonical_json)


def read_run(out_dir: Path, key: str) -> dict | None:
    """The saved JSON of one run, or None when it is not done."""
    try:
        return json.loads((run_dir(out_dir) / f"{key}.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def read_series(out_dir: Path, key: str) -> dict[str, np.ndarray]:
    """The saved time series of one run (empty when it has none)."""
    p = run_dir(out_dir) / f"{key}.npz"
    if not p.exists():
        return {}
    with np.load(p) as z:
        return {k: z[k] for k in z.files}


def read_rows(plan: SweepPlan, out_dir: Path) -> list[dict]:
    """One dict per finished run of ``plan``, in plan order."""
    rows = []
    for spec in plan.specs:
        rec = read_run(out_dir, spec.key)
        if rec is None:
            continue
        rows.append({"spec": spec, "metrics": rec["metrics"], "wall_s": rec.get("wall_s"),
                     "host": rec.get("host"), "pid": rec.get("pid")})
    return rows


def write_tables(plan: SweepPlan, out_dir: str | Path) -> Path:
    """Rebuild ``runs.csv``, ``timings.csv`` and ``failures.csv`` from the run files."""
    out_dir = Path(out_dir)
    rows = read_rows(plan, out_dir)
    params = plan.param_names
    metric_names: list[str] = []
    for r in rows:
        metric_names += [m for m in r["metrics"] if m not in metric_names]
    head = ["key", "kind", "scenario", "seed"] + params
    clash = [m for m in metric_names if m in head]
    cols = head + [f"metric.{m}" if m in clash else m for m in metric_names]
    with atomic_open(out_dir / "runs.csv", "w") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(cols)
        for r in rows:
            s = r["spec"]
            w.writerow([s.key, s.kind, plan.scenario, s.seed]
                       + [_fmt(s.params.get(p)) for p in params]
                       + [_fmt(r["metrics"].get(m)) for m in metric_names])
    with atomic_open(out_dir / "timings.csv", "w") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["key", "seed", "wall_s", "host", "pid"])
        for r in rows:
            w.writerow([r["spec"].key, r["spec"].seed, _fmt(r["wall_s"]), r["host"] or "",
                        r["pid"] if r["pid"] is not None else ""])
    with atomic_open(out_dir / "failures.csv", "w") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["key", "seed"] + params + ["error"])
        for s in plan.specs:
            p = run_dir(out_dir) / f"{s.key}.error.txt"
            if p.exists() and not is_done(out_dir, s.key):
                first = p.read_text(encoding="utf-8").splitlines()[:1]
                w.writerow([s.key, s.seed] + [_fmt(s.params.get(q)) for q in params]
                           + [first[0] if first else ""])
    return out_dir / "runs.csv"


def build_plan(scenario: str, seeds: Sequence[int] | str | None = None, *,
               sets: Iterable[str] = (), grid: str | Path | None = None, kind: str = "slam",
               save: bool = False) -> SweepPlan:
    """A plan from command-line style inputs (what ``slamnav sweep`` does).

    ``seeds`` None means the grid file's ``seeds``, else the kind's
    :data:`.runners.DEFAULT_SEEDS`, else ``0:10``.
    """
    fixed, axes = parse_sets(sets)
    cases: list[dict] = []
    gseeds = None
    if grid is not None:
        gfixed, gaxes, cases = read_grid(grid)
        for k in list(gfixed) + list(gaxes) + [k for c in cases for k in c]:
            if k in fixed or k in axes:
                raise InputError("given both in --grid and --set", key=k)
        fixed = {**gfixed, **fixed}
        axes = {**gaxes, **axes}
        gseeds = grid_seeds(grid)
    seed_list = parse_seeds(seeds) if seeds is not None else (
        gseeds or list(DEFAULT_SEEDS.get(kind, range(10))))
    try:
        return plan_sweep(scenario, seed_list, fixed=fixed, axes=axes, cases=cases,
                          kind=kind, save=save)
    except ConfigError as exc:
        if grid is not None and exc.key is not None and any(
                exc.key == k or exc.key.startswith(k + ".") or k.startswith(exc.key + ".")
                for k in list(gfixed) + list(gaxes) + [k for c in cases for k in c]):
            # the value came from the grid file, not the scenario
            raise ConfigError(exc.reason, path=str(grid), key=exc.key) from None
        raise


def sweep(scenario: str, seeds: Sequence[int] | str | None, out_dir: str | Path, *,
          sets: Iterable[str] = (), grid: str | Path | None = None, kind: str = "slam",
          workers: int | None = None, scheduler: str | None = None, save: bool = False,
          progress: bool = False) -> tuple[SweepPlan, SweepReport]:
    """Plan and run a sweep in one call."""
    plan = build_plan(scenario, seeds, sets=sets, grid=grid, kind=kind, save=save)
    return plan, run_sweep(plan, out_dir, workers=workers, scheduler=scheduler,
                           progress=progress)


__all__ = ["SweepPlan", "SweepReport", "parse_seeds", "parse_sets", "parse_value",
           "read_grid", "combinations", "run_key", "run_keys", "plan_sweep", "run_sweep", "write_tables",
           "read_rows", "read_run", "read_series", "build_plan", "sweep", "is_done"]
