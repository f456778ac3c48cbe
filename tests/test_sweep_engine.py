"""Sweep engine: planning, resuming, crash safety, determinism — with a toy runner.

The toy runner is importable by spawned pool workers because pytest puts tests/ on
sys.path and spawn passes sys.path to its children.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from slamnav.config import Settings, load_settings
from slamnav.config.base import apply_overrides
from slamnav.errors import ConfigError, InputError
from slamnav.experiments import sweep as sw
from slamnav.experiments.engines import PoolEngine, SerialEngine
from slamnav.experiments.runners import RunOutput

RUNNER = "test_sweep_engine:toy_runner"


class Toy(Settings):
    scale: float = 1.0
    mode: str = "a"
    crash_seed: int = -1
    kill_seed: int = -1


def toy_resolve(scenario, overrides):
    return load_settings(Toy, apply_overrides({}, overrides), source=f"<{scenario}>")


def toy_runner(settings: Toy, seed: int, out_dir):
    calls = os.environ.get("TOY_CALLS")
    if calls:
        with open(calls, "a") as fh:  # O_APPEND: safe across processes
            fh.write(f"{seed} {settings.scale} {settings.mode}\n")
    if seed == settings.crash_seed:
        raise RuntimeError(f"boom at seed {seed}")
    marker = os.environ.get("TOY_KILL_MARKER")
    if seed == settings.kill_seed and marker and not os.path.exists(marker):
        Path(marker).write_text("killed once")
        os._exit(3)  # the worker dies mid-run
    rng = np.random.default_rng(seed)
    nees = rng.chisquare(3, size=20) * settings.scale
    if out_dir is not None:
        (out_dir / "note.txt").write_text(f"seed {seed}\n")
    return RunOutput(metrics={"err": float(rng.normal() * settings.scale),
                              "n": int(seed * 2), "ok": seed % 2 == 0, "none": float("nan"),
                              "mode_echo": settings.mode},
                     series={"nees_t": np.arange(20) * 0.1, "nees": nees})


def _plan(seeds=range(6), axes=None, fixed=None, save=False):
    return sw.plan_sweep("toy", list(seeds), fixed=fixed or {}, axes=axes or {},
                         kind="toy", resolve=toy_resolve, runner=RUNNER, save=save)


def _calls(path: Path) -> list[str]:
    return path.read_text().splitlines() if path.exists() else []


def test_parse_seeds_and_values():
    assert sw.parse_seeds("2:5") == [2, 3, 4]
    assert sw.parse_seeds("0:10:5") == [0, 5]
    assert sw.parse_seeds("7") == [7]
    assert sw.parse_seeds("1,4") == [1, 4]
    for bad in ("a:b", "5:5", "1,1", "-1", "0:9:0"):
        with pytest.raises(InputError):
            sw.parse_seeds(bad)
    fixed, axes = sw.parse_sets(["slam.association=nn", "slam.gate_prob=[0.9, 0.99]",
                                 "x=3", "flag=true", "pose=[[0,0,0]]"])
    assert fixed == {"slam.association": "nn", "x": 3, "flag": True}
    assert axes == {"slam.gate_prob": [0.9, 0.99], "pose": [[0, 0, 0]]}
    with pytest.raises(InputError):
        sw.parse_sets(["novalue"])
    with pytest.raises(InputError):
        sw.parse_sets(["a=[1,"])


def test_grid_file_axes_fixed_and_cases(tmp_path):
    g = tmp_path / "grid.toml"
    g.write_text('seeds = "0:3"\nscale = [1.0, 2.0]\n[sub]\nmode = "b"\n'
                 '[[case]]\nmode = "a"\n[[case]]\nmode = "c"\n')
    fixed, axes, cases = sw.read_grid(g)
    assert fixed == {"sub.mode": "b"} and axes == {"scale": [1.0, 2.0]}
    assert cases == [{"mode": "a"}, {"mode": "c"}]
    assert sw.grid_seeds(g) == [0, 1, 2]
    combos = sw.combinations(axes, cases)
    assert combos == [{"mode": "a", "scale": 1.0}, {"mode": "a", "scale": 2.0},
                      {"mode": "c", "scale": 1.0}, {"mode": "c", "scale": 2.0}]
    (tmp_path / "bad.toml").write_text("scale = [1,\n")
    with pytest.raises(InputError, match="bad.toml"):
        sw.read_grid(tmp_path / "bad.toml")


def test_bad_key_fails_before_any_run(tmp_path, monkeypatch):
    calls = tmp_path / "calls"
    monkeypatch.setenv("TOY_CALLS", str(calls))
    with pytest.raises(ConfigError, match="did you mean 'scale'"):
        _plan(axes={"scael": [1.0, 2.0]})
    # the second value of an axis is bad: still caught at planning time
    with pytest.raises(ConfigError, match="scale"):
        _plan(axes={"scale": [1.0, "big"]})
    assert not calls.exists()


def test_keys_depend_on_settings_kind_and_seed():
    p = _plan(seeds=[0, 1], axes={"scale": [1.0, 2.0]})
    keys = [s.key for s in p.specs]
    assert len(set(keys)) == 4
    assert [s.key for s in _plan(seeds=[0, 1], axes={"scale": [1.0, 2.0]}).specs] == keys
    # the same resolved settings reached by another route give the same key
    assert _plan(seeds=[0], fixed={"scale": 1.0}).specs[0].key == keys[0]
    assert sw.run_key("other", p.specs[0].settings, 0) != keys[0]


def test_serial_sweep_writes_tables_and_resumes(tmp_path, monkeypatch):
    calls = tmp_path / "calls"
    monkeypatch.setenv("TOY_CALLS", str(calls))
    out = tmp_path / "out"
    first = _plan(seeds=range(3), axes={"scale": [1.0, 2.0]})
    rep = sw.run_sweep(first, out, SerialEngine())
    assert (rep.n_done, rep.n_skipped, rep.n_failed) == (6, 0, 0)
    assert len(_calls(calls)) == 6
    full = _plan(seeds=range(5), axes={"scale": [1.0, 2.0]})
    rep = sw.run_sweep(full, out, SerialEngine())
    assert (rep.n_done, rep.n_skipped) == (4, 6)
    assert len(_calls(calls)) == 10  # nothing redone
    lines = (out / "runs.csv").read_text().splitlines()
    assert lines[0] == "key,kind,scenario,seed,scale,err,mode_echo,n,none,ok"
    assert len(lines) == 11
    # plan order: combination, then seed; NaN written as empty; bools lower case
    seeds = [int(l.split(",")[3]) for l in lines[1:]]
    assert seeds == [0, 1, 2, 3, 4] * 2
    assert lines[1].split(",")[-2:] == ["", "true"] and lines[1].split(",")[6] == "a"
    rec = json.loads((out / "runs" / f"{full.specs[0].key}.json").read_text())
    assert rec["seed"] == 0 and rec["settings"]["scale"] == 1.0
    series = sw.read_series(out, full.specs[0].key)
    assert series["nees"].shape == (20,)
    assert (out / "timings.csv").read_text().count("\n") == 11


def test_crash_in_one_run_keeps_the_others_and_is_retried(tmp_path, monkeypatch):
    calls = tmp_path / "calls"
    monkeypatch.setenv("TOY_CALLS", str(calls))
    out = tmp_path / "out"
    plan = _plan(seeds=range(4), fixed={"crash_seed": 2})
    rep = sw.run_sweep(plan, out, SerialEngine())
    assert (rep.n_done, rep.n_failed) == (3, 1)
    assert "boom at seed 2" in rep.failures[0][1]
    assert "boom at seed 2" in (out / "failures.csv").read_text()
    done = sorted(p.name for p in (out / "runs").glob("*.json"))
    assert len(done) == 3
    # a rerun retries only the failed run
    rep = sw.run_sweep(plan, out, SerialEngine())
    assert (rep.n_skipped, rep.n_failed) == (3, 1)
    assert [c.split()[0] for c in _calls(calls)] == ["0", "1", "2", "3", "2"]


def test_interrupted_sweep_resumes_without_redoing(tmp_path, monkeypatch):
    calls = tmp_path / "calls"
    monkeypatch.setenv("TOY_CALLS", str(calls))
    out = tmp_path / "out"
    plan = _plan(seeds=range(8))

    class Stop(Exception):
        pass

    seen = []

    def interrupt(spec, res):
        seen.append(spec.key)
        if len(seen) == 3:
            raise Stop

    with pytest.raises(Stop):
        sw.run_sweep(plan, out, SerialEngine(), on_result=interrupt)
    assert len(list((out / "runs").glob("*.json"))) == 3
    assert len((out / "runs.csv").read_text().splitlines()) == 4  # rebuilt on the way out
    rep = sw.run_sweep(plan, out, SerialEngine())
    assert (rep.n_skipped, rep.n_done) == (3, 5)
    assert sorted(_calls(calls)) == sorted(f"{s} 1.0 a" for s in range(8))


def test_unfinished_or_corrupt_run_file_is_not_counted(tmp_path):
    out = tmp_path / "out"
    plan = _plan(seeds=range(2))
    sw.run_sweep(plan, out, SerialEngine())
    k = plan.specs[1].key
    (out / "runs" / f"{k}.json").write_text('{"key": "trunc')  # half a file
    assert not sw.is_done(out, k)
    rep = sw.run_sweep(plan, out, SerialEngine())
    assert (rep.n_skipped, rep.n_done) == (1, 1)


def test_per_run_directories_written_by_the_client(tmp_path):
    out = tmp_path / "out"
    plan = _plan(seeds=[5], save=True)
    sw.run_sweep(plan, out, SerialEngine())
    assert (out / "runs" / plan.specs[0].key / "note.txt").read_text() == "seed 5\n"


@pytest.mark.slow
def test_pool_matches_serial_byte_for_byte_and_survives_a_killed_worker(tmp_path,
                                                                       monkeypatch):
    calls = tmp_path / "calls"
    monkeypatch.setenv("TOY_CALLS", str(calls))
    monkeypatch.setenv("TOY_KILL_MARKER", str(tmp_path / "killed"))
    plan = _plan(seeds=range(10), axes={"scale": [1.0, 3.0]}, fixed={"kill_seed": 4})
    (tmp_path / "killed").write_text("not in this process")
    sw.run_sweep(plan, tmp_path / "serial", SerialEngine())
    (tmp_path / "killed").unlink()
    n_serial = len(_calls(calls))
    with PoolEngine(2) as eng:
        rep = sw.run_sweep(plan, tmp_path / "pool", eng)
        assert eng.restarts >= 1  # the pool broke and was rebuilt
    assert (rep.n_done, rep.n_failed) == (20, 0)
    assert len(list((tmp_path / "pool" / "runs").glob("*.json"))) == 20
    assert ((tmp_path / "pool" / "runs.csv").read_bytes()
            == (tmp_path / "serial" / "runs.csv").read_bytes())
    # nothing run twice except what was in flight when the worker died (<= 2 + the killed)
    assert len(_calls(calls)) - n_serial <= 20 + 2


def test_runs_made_by_other_code_are_flagged_on_resume(tmp_path):
    out = tmp_path / "out"
    plan = _plan(seeds=range(3))
    sw.run_sweep(plan, out, SerialEngine())
    k = plan.specs[0].key
    rec = json.loads((out / "runs" / f"{k}.json").read_text())
    rec["env"]["code"] = "0000000000000000"  # as if an older slamnav had made it
    (out / "runs" / f"{k}.json").write_text(json.dumps(rec))
    rep = sw.run_sweep(plan, out, SerialEngine())
    assert (rep.n_skipped, rep.n_stale, rep.n_done) == (3, 1, 0)


def test_pool_started_early_runs_then_aborts_without_waiting():
    # the CLI starts workers while it plans; an error in planning aborts them
    import time
    eng = PoolEngine(2)
    eng.start()
    assert sorted(r for _, r in eng.map_unordered(abs, [-3, 1, -2])) == [1, 2, 3]
    eng.close()
    eng = PoolEngine(2)
    eng.start()
    t0 = time.perf_counter()
    eng.abort()
    assert time.perf_counter() - t0 < 0.5 and eng._ex is None
