"""A real Dask cluster on loopback gives the local pool's results row for row."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from slamnav.experiments import sweep as sw
from slamnav.experiments.engines import DaskEngine, SerialEngine

distributed = pytest.importorskip("distributed")

SETS = ["duration_s=3.0", "slam.association=[nn, known]"]


def cell_diff(a: str, b: str) -> list:
    """(row, column, a, b) of every differing cell of two CSV texts."""
    import csv
    ra, rb = list(csv.reader(a.splitlines())), list(csv.reader(b.splitlines()))
    head = ra[0] if ra else []
    out = [(i, head[j] if j < len(head) else j, x, y) for i, (p, q) in enumerate(zip(ra, rb))
           for j, (x, y) in enumerate(zip(p, q)) if x != y]
    return out + ([("rows", len(ra), len(rb))] if len(ra) != len(rb) else [])


def _plan():
    return sw.build_plan("small-loop", "0:2", sets=SETS, kind="slam")


@pytest.fixture(scope="module")
def serial_csv(tmp_path_factory):
    """runs.csv of the sweep run in this process (the reference)."""
    out = tmp_path_factory.mktemp("serial")
    sw.run_sweep(_plan(), out, SerialEngine())
    return (out / "runs.csv").read_bytes()


@pytest.fixture(scope="module")
def cluster():
    """Two single-threaded worker processes on loopback, closed after the module."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", host="127.0.0.1") as c:
        yield c


@pytest.mark.slow
def test_local_cluster_matches_serial_row_for_row(tmp_path, serial_csv, cluster):
    plan = _plan()
    with DaskEngine(cluster.scheduler_address) as eng:
        assert eng.workers == 2
        rep = sw.run_sweep(plan, tmp_path / "dask", eng)
    assert (rep.n_done, rep.n_failed) == (4, 0)
    a = serial_csv.decode()
    b = (tmp_path / "dask" / "runs.csv").read_text()
    assert len(a.splitlines()) == 5 and a == b, cell_diff(a, b)
    # the work really happened elsewhere: other processes wrote the timings
    pids = {l.split(",")[4] for l in (tmp_path / "dask" / "timings.csv").read_text()
            .splitlines()[1:]}
    assert str(os.getpid()) not in pids


@pytest.mark.slow
def test_killed_dask_worker_loses_and_duplicates_nothing(tmp_path, monkeypatch, cluster):
    from test_sweep_engine import _plan as toy_plan
    marker = tmp_path / "killed"
    plan = toy_plan(seeds=range(12), fixed={"kill_seed": 5})
    marker.write_text("not here")  # the serial reference must not kill this process
    sw.run_sweep(plan, tmp_path / "serial", SerialEngine())
    marker.unlink()
    # the workers read the marker's name at run time (set in their environment)
    def setenv(m=str(marker)):
        os.environ["TOY_KILL_MARKER"] = m
    with DaskEngine(cluster.scheduler_address) as eng:
        eng.client.run(setenv)
        rep = sw.run_sweep(plan, tmp_path / "dask", eng)
        eng.client.wait_for_workers(2, timeout=60)  # the nanny restarted the dead one
        eng.client.run(lambda: os.environ.pop("TOY_KILL_MARKER", None))
    assert marker.exists()  # a worker really died mid-run
    assert (rep.n_done, rep.n_failed) == (12, 0)
    assert ((tmp_path / "dask" / "runs.csv").read_bytes()
            == (tmp_path / "serial" / "runs.csv").read_bytes())
    assert len(list((tmp_path / "dask" / "runs").glob("*.json"))) == 12


def _wait_for(path: Path, timeout_s: float = 60.0):
    t0 = time.monotonic()
    while not path.exists() or not path.read_text().strip():
        if time.monotonic() - t0 > timeout_s:
            raise TimeoutError(f"{path} not written")
        time.sleep(0.2)


@pytest.mark.slow
def test_cli_on_dask_scheduler_and_worker_commands(tmp_path, serial_csv):
    bindir = Path(sys.executable).parent
    dask = bindir / "dask"
    if not dask.exists():
        pytest.skip("no dask command")
    sched_file = tmp_path / "scheduler.json"
    env = dict(os.environ)
    procs = []
    try:
        procs.append(subprocess.Popen(
            [str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0",
             "--dashboard-address", ":0", "--scheduler-file", str(sched_file)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
        _wait_for(sched_file)
        import json
        address = json.loads(sched_file.read_text())["address"]
        procs.append(subprocess.Popen(
            [str(dask), "worker", address, "--nthreads", "1", "--nworkers", "1",
             "--no-dashboard", "--host", "127.0.0.1"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
        client = distributed.Client(address, timeout="30s")
        try:
            client.wait_for_workers(1, timeout=120)
        finally:
            client.close()
        slamnav = [sys.executable, "-m", "slamnav"]
        args = ["sweep", "small-loop", "--seeds", "0:2", "--no-figures"]
        for s in SETS:
            args += ["--set", s]
        r1 = subprocess.run(slamnav + args + ["--out", str(tmp_path / "d"), "--scheduler",
                                              address], capture_output=True, text=True,
                            timeout=300)
        assert r1.returncode == 0, r1.stderr
        assert "on dask" in r1.stdout
        got = (tmp_path / "d" / "runs.csv").read_text()
        assert got == serial_csv.decode(), cell_diff(serial_csv.decode(), got)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_unreachable_scheduler_is_a_user_error():
    import socket

    from slamnav.errors import SlamnavError
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    with pytest.raises(SlamnavError, match="cannot reach the Dask scheduler"):
        DaskEngine(f"tcp://127.0.0.1:{port}", timeout_s=1.0)
    with pytest.raises(SlamnavError):
        DaskEngine("not a url::", timeout_s=1.0)
