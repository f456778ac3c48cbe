"""Benchmark: a sweep of N runs of a small scenario on 1 worker vs 2 (target >= 1.8x).

No Python peer runs Monte Carlo sweeps at all, so the comparison is the same sweep on
one worker (in this process), and a pool of one worker process, against a local pool
of two, and optionally a Dask
LocalCluster of two single-threaded workers, measured in the same run. Each local
engine is timed in a fresh Python process, as a user's command would be (imports,
compilation-cache loading, worker start-up and shut-down all count), from an empty
directory (nothing to resume), and must give the same runs.csv. With ``--repeat N``
the engines are timed N times in turn and the best time of each is kept.

    .venv/bin/python benchmarks/bench_sweep.py                 # 100 runs, small-loop
    .venv/bin/python benchmarks/bench_sweep.py --repeat 3      # best of 3, interleaved
    .venv/bin/python benchmarks/bench_sweep.py --runs 40 --dask
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _cpu() -> float:
    import resource
    me, kids = (resource.getrusage(w) for w in (resource.RUSAGE_SELF,
                                                 resource.RUSAGE_CHILDREN))
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _time_sweep(plan, out, **engine):
    from slamnav.experiments import sweep as sw
    from slamnav.experiments.engines import make_engine
    eng = engine.pop("engine", None)
    c0, t0 = _cpu(), time.perf_counter()
    # the engine is made and closed inside the timing: start-up and shut-down count
    eng = eng() if eng is not None else make_engine(**engine)
    with eng:
        rep = sw.run_sweep(plan, out, engine=eng)
    dt, cpu = time.perf_counter() - t0, _cpu() - c0
    assert rep.n_done == len(plan.specs) and rep.n_failed == 0, rep.failures[:3]
    return dt, cpu, (Path(out) / "runs.csv").read_bytes()


def _one(args) -> int:
    """Child process: time one engine on the sweep, print a JSON line."""
    from slamnav.experiments import sweep as sw
    from slamnav.experiments.engines import PoolEngine
    plan = sw.build_plan(args.scenario, f"0:{args.runs}", sets=args.sets, kind=args.kind)
    eng = [dict(workers=1), dict(engine=lambda: PoolEngine(1)), dict(workers=2)][args.one]
    t, c, csv = _time_sweep(plan, args.out, **eng)
    print(json.dumps({"wall": t, "cpu": c, "csv": hashlib.sha256(csv).hexdigest()}))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100, help="seeds 0..runs-1 [100]")
    ap.add_argument("--scenario", default="small-loop")
    ap.add_argument("--kind", default="slam")
    ap.add_argument("--set", dest="sets", action="append", default=[],
                    help="scenario overrides key=value (repeatable)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="time every engine this many times, interleaved; best kept [1]")
    ap.add_argument("--dask", action="store_true", help="also a Dask LocalCluster of 2")
    ap.add_argument("--one", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--out", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one is not None:
        return _one(args)

    engines = [
        "local, 1 worker (in process)",
        # one worker PROCESS pays the same start-up as each worker of the pool of two,
        # so the ratio between these two rows is the parallel scaling alone
        "local pool, 1 worker process",
        "local pool, 2 workers",
    ]
    best: dict[str, tuple] = {}
    ref = None
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        load0 = os.getloadavg()[0]
        for rep in range(args.repeat):
            for k, name in enumerate(engines):
                # a fresh process each time, as a user's command: nothing imported or
                # compiled beforehand, whichever engine it is
                cmd = [sys.executable, __file__, "--one", str(k), "--runs", str(args.runs),
                       "--scenario", args.scenario, "--kind", args.kind,
                       "--out", str(Path(tmp) / f"e{k}-{rep}")]
                for kv in args.sets:
                    cmd += ["--set", kv]
                got = json.loads(subprocess.run(cmd, check=True, capture_output=True,
                                                text=True).stdout.splitlines()[-1])
                ref = got["csv"] if ref is None else ref
                if name not in best or got["wall"] < best[name][0]:
                    best[name] = (got["wall"], got["cpu"], got["csv"] == ref)
        rows = [(name, *best[name]) for name in engines]
        if args.dask:
            from distributed import LocalCluster
            t0 = time.perf_counter()
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster:
                t_up = time.perf_counter() - t0
                from slamnav.experiments import sweep as sw
                plan = sw.build_plan(args.scenario, f"0:{args.runs}", sets=args.sets,
                                     kind=args.kind)
                t3, c3, csv3 = _time_sweep(plan, Path(tmp) / "dask",
                                           scheduler=cluster.scheduler_address)
            rows.append((f"Dask LocalCluster, 2 workers (+{t_up:.1f} s start-up)", t3,
                         float("nan"), hashlib.sha256(csv3).hexdigest() == ref))
        load1 = os.getloadavg()[0]
    t1, tp1, t2 = (best[name][0] for name in engines)
    print(f"sweep benchmark: {args.runs} runs of {args.kind} on {args.scenario}"
          f"{' ' + ' '.join(args.sets) if args.sets else ''}; {os.cpu_count()} cores; "
          f"best of {args.repeat}; load average {load0:.1f} before, {load1:.1f} after "
          "(other processes share the cores when it is above 0)")
    print("| engine | wall s | CPU s (this + worker processes) | runs/s | "
          "speed-up vs 1 worker | runs.csv identical |")
    print("|---|---|---|---|---|---|")
    for name, t, cpu, same in rows:
        print(f"| {name} | {t:.2f} | {cpu:.1f} | {args.runs / t:.2f} | {t1 / t:.2f}x | "
              f"{'yes' if same else 'NO'} |")
    target = 1.8
    for what, base in (("the in-process worker", t1), ("a pool of 1 worker process", tp1)):
        speedup = base / t2
        print(f"target: 2 workers >= {target}x faster than {what}: "
              f"{'MET' if speedup >= target else 'NOT MET'} ({speedup:.2f}x)")
    return 0 if all(same for *_, same in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
