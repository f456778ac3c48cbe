"""Benchmark: a sweep of N runs of a small scenario on 1 worker vs 2 (target >= 1.8x).

No Python peer runs Monte Carlo sweeps at all, so the comparison is the same sweep on
one worker (in this process), and a pool of one worker process, against a local pool
of two, and optionally a Dask
LocalCluster of two single-threaded workers, measured in the same run. Each engine
starts from an empty directory (nothing to resume) and must give the same runs.csv.

    .venv/bin/python benchmarks/bench_sweep.py                 # 100 runs, small-loop
    .venv/bin/python benchmarks/bench_sweep.py --runs 40 --dask
"""

from __future__ import annotations

import argparse
import os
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
    c0, t0 = _cpu(), time.perf_counter()
    rep = sw.run_sweep(plan, out, **engine)
    dt, cpu = time.perf_counter() - t0, _cpu() - c0
    assert rep.n_done == len(plan.specs) and rep.n_failed == 0, rep.failures[:3]
    return dt, cpu, (Path(out) / "runs.csv").read_bytes()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100, help="seeds 0..runs-1 [100]")
    ap.add_argument("--scenario", default="small-loop")
    ap.add_argument("--kind", default="slam")
    ap.add_argument("--set", dest="sets", action="append", default=[],
                    help="scenario overrides key=value (repeatable)")
    ap.add_argument("--dask", action="store_true", help="also a Dask LocalCluster of 2")
    args = ap.parse_args(argv)

    from slamnav.experiments import sweep as sw
    plan = sw.build_plan(args.scenario, f"0:{args.runs}", sets=args.sets, kind=args.kind)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        load0 = os.getloadavg()[0]
        t1, c1, csv1 = _time_sweep(plan, Path(tmp) / "w1", workers=1)
        rows.append(("local, 1 worker (in process)", t1, c1, True))
        # one worker PROCESS: pays the same start-up as each worker of the pool of two,
        # so the ratio between these two rows is the parallel scaling alone
        from slamnav.experiments.engines import PoolEngine
        tp1, cp1, csvp1 = _time_sweep(plan, Path(tmp) / "p1", engine=PoolEngine(1))
        rows.append(("local pool, 1 worker process", tp1, cp1, csvp1 == csv1))
        t2, c2, csv2 = _time_sweep(plan, Path(tmp) / "w2", workers=2)
        rows.append(("local pool, 2 workers", t2, c2, csv2 == csv1))
        if args.dask:
            from distributed import LocalCluster
            t0 = time.perf_counter()
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster:
                t_up = time.perf_counter() - t0
                t3, c3, csv3 = _time_sweep(plan, Path(tmp) / "dask",
                                           scheduler=cluster.scheduler_address)
            rows.append((f"Dask LocalCluster, 2 workers (+{t_up:.1f} s start-up)", t3,
                         float("nan"), csv3 == csv1))
        load1 = os.getloadavg()[0]
    print(f"sweep benchmark: {args.runs} runs of {args.kind} on {args.scenario}"
          f"{' ' + ' '.join(args.sets) if args.sets else ''}; {os.cpu_count()} cores; "
          f"load average {load0:.1f} before, {load1:.1f} after (other processes share "
          "the cores when it is above 0)")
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
