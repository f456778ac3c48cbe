"""``slamnav sweep --kind dataset`` and ``--kind mrclam-sim``: the validation protocol as
sweep runs (tables, resume, same bytes on every engine, perturbation axes, bad input)."""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

from slamnav.cli.main import main
from slamnav.datasets import load_dataset
from slamnav.datasets.mrclam_sim import STUDY_DRAWS, write_drawn, write_mrclam_like
from slamnav.datasets.runner import dataset_settings, run_dataset
from slamnav.datasets.validation import nees_summary, pose_nees
from slamnav.experiments import sweep as sw
from slamnav.experiments.dataset_kind import resolve_mrclam_sim, run_dataset_kind
from slamnav.experiments.engines import SerialEngine

from conftest import need

SIM = ["sweep", "--kind", "mrclam-sim", "--seeds", "0:2", "--set", "sim.duration_s=60",
       "--set", "slam.association=[known,nn]", "--no-progress", "--no-figures"]


def _rows(path: Path) -> list[dict]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("slamnav: error:"), err
    return err[0]


@pytest.fixture(scope="module")
def rec(tmp_path_factory):
    """A 60 s simulated MRCLAM-format folder, used as a 'real' dataset folder."""
    d = tmp_path_factory.mktemp("rec")
    write_mrclam_like(d, np.random.default_rng(11), duration_s=60.0)
    return d


def test_sim_sweep_writes_the_protocol_row_resumes_and_pool_gives_the_same_bytes(tmp_path,
                                                                                  capsys):
    out = tmp_path / "s"
    assert main(SIM + ["--workers", "1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "4 runs (2 combination(s) x 2 seeds) of mrclam-sim" in text
    assert "4 ran, 0 skipped" in text
    rows = _rows(out / "runs.csv")
    head = list(rows[0])
    assert head[:6] == ["key", "kind", "scenario", "seed", "slam.association", "sim.duration_s"]
    for col in ("ate_rmse_m", "ate_aligned_rmse_m", "landmarks_mapped", "pose_nees_median",
                "pose_nees_in_band", "dead_reckoning.ate_rmse_m", "calibration.omega_scale",
                "sim.omega_scale", "sim.v_scale", "sim.odom_lag_s", "mean_nis",
                "range_bias_m", "range_bias_std_m", "range_bias_beyond_prior",
                "sim.range_offset_m"):
        assert col in head, col
    assert [r["slam.association"] for r in rows] == ["known"] * 2 + ["nn"] * 2
    assert all(float(r["ate_rmse_m"]) < 1.0 for r in rows)
    rec_ = json.loads((out / "runs" / f"{rows[0]['key']}.json").read_text())
    st = rec_["settings"]
    assert rec_["seed"] == 0 and st["source"] == "mrclam-sim"
    assert st["draw"] == {k: list(v) for k, v in STUDY_DRAWS.items()}
    assert st["sim"]["duration_s"] == 60.0 and "omega_scale" not in st["sim"]
    assert st["loader"]["omega_scale"] == "auto" and st["slam"]["association"] == "known"
    assert (out / "consistency.md").stat().st_size > 0
    before = (out / "runs.csv").read_bytes()
    assert main(SIM + ["--workers", "1", "--out", str(out)]) == 0
    assert "0 ran, 4 skipped" in capsys.readouterr().out
    assert (out / "runs.csv").read_bytes() == before
    # another folder, two worker processes: the same bytes
    assert main(SIM + ["--workers", "2", "--out", str(tmp_path / "pool")]) == 0
    assert (tmp_path / "pool" / "runs.csv").read_bytes() == before


def test_sim_run_is_the_documented_pipeline():
    """seed -> default_rng(seed) -> scales drawn first -> recording -> loader -> filter."""
    study = resolve_mrclam_sim(None, {"sim.duration_s": 40.0})
    m = run_dataset_kind(study, 5, None).metrics
    rng = np.random.default_rng(5)
    for k in ("omega_scale", "v_scale", "odom_lag_s"):     # SIM_DEFAULTS order
        assert m[f"sim.{k}"] == rng.uniform(*STUDY_DRAWS[k])
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        write_drawn(tmp, np.random.default_rng(5), duration_s=40.0)
        ds = load_dataset("mrclam", tmp, robot=1)
        res = run_dataset(ds, dataset_settings(ds))
    assert m["ate_rmse_m"] == res.metrics["ate_rmse_m"]
    assert m["landmarks_mapped"] == res.metrics["landmarks_mapped"]
    # a key fixed in [sim] is not drawn
    fixed = resolve_mrclam_sim(None, {"sim.omega_scale": 0.8, "sim.duration_s": 40.0})
    assert "omega_scale" not in fixed.draw and fixed.sim["omega_scale"] == 0.8


def _cut(src: Path, dst: Path, t_max: float) -> Path:
    """A copy of an MRCLAM folder with every robot file cut at ``t_max`` s."""
    dst.mkdir()
    for p in src.glob("*.dat"):
        lines = p.read_text().splitlines(keepends=True)
        if p.name.startswith("Robot"):
            lines = [ln for ln in lines if ln.strip() and float(ln.split()[0]) <= t_max]
        (dst / p.name).write_text("".join(lines))
    return dst


def test_real_recording_cut_short_robots_by_association_as_the_direct_run(tmp_path):
    folder = _cut(need("mrclam_dataset2"), tmp_path / "d2", 120.0)
    plan = sw.build_plan(f"mrclam:{folder}", None, kind="dataset",
                         sets=["dataset.robot=[1,2]", "slam.association=[known,nn]"])
    assert plan.seeds == [0] and len(plan.specs) == 4     # a recording: one seed by default
    rep = sw.run_sweep(plan, tmp_path / "s", SerialEngine())
    assert (rep.n_done, rep.n_failed) == (4, 0)
    rows = _rows(tmp_path / "s" / "runs.csv")
    assert [(r["dataset.robot"], r["slam.association"]) for r in rows] == [
        ("1", "known"), ("1", "nn"), ("2", "known"), ("2", "nn")]
    for r in rows:
        known = r["slam.association"] == "known"
        ds = load_dataset("mrclam", folder, robot=int(r["dataset.robot"]), known_ids=known)
        res = run_dataset(ds, dataset_settings(ds, known_ids=known))
        ne = nees_summary(pose_nees(res.run.times, res.run.poses, res.run.pose_covs, ds.truth))
        assert float(r["ate_rmse_m"]) == res.metrics["ate_rmse_m"]
        assert float(r["ate_aligned_rmse_m"]) == res.metrics["ate_aligned_rmse_m"]
        assert int(r["landmarks_mapped"]) == res.metrics["landmarks_mapped"]
        assert float(r["pose_nees_median"]) == ne["median"]
        assert float(r["pose_nees_in_band"]) == ne["in_band"]
        if known:
            assert int(r["landmarks_mapped"]) == int(r["landmarks_matched"])


def test_perturbation_axes_on_a_recording(rec, tmp_path):
    plan = sw.build_plan(f"mrclam:{rec}", "0:2", kind="dataset", save=True, sets=[
        "slam.association=known", "loader.omega_scale=0.9",
        "perturb.outliers=[0,0.1]", "perturb.heading_error_deg=[0,15]"])
    rep = sw.run_sweep(plan, tmp_path / "s", SerialEngine())
    assert (rep.n_done, rep.n_failed) == (8, 0)
    rows = _rows(tmp_path / "s" / "runs.csv")
    by = {(r["perturb.outliers"], r["perturb.heading_error_deg"], r["seed"]): r for r in rows}
    base0, base1 = by[("0", "0", "0")], by[("0", "0", "1")]
    # nothing random: the seeds agree; the outliers are drawn from the seed: they differ
    assert base0["ate_rmse_m"] == base1["ate_rmse_m"] and base0["key"] != base1["key"]
    o0, o1 = by[("0.1", "0", "0")], by[("0.1", "0", "1")]
    assert int(o0["perturb.outliers_injected"]) > 0 and base0["perturb.outliers_injected"] == ""
    assert o0["ate_rmse_m"] != o1["ate_rmse_m"]
    h = by[("0", "15", "0")]
    assert float(h["dead_reckoning.ate_rmse_m"]) > 1.5 * float(base0["dead_reckoning.ate_rmse_m"])
    st = json.loads((tmp_path / "s" / "runs" / f"{o0['key']}.json").read_text())["settings"]
    assert st["perturb"]["outliers"] == 0.1 and st["loader"]["omega_scale"] == 0.9
    assert (tmp_path / "s" / "runs" / o0["key"] / "poses.csv").is_file()    # --save-runs


def test_noise_factor_is_an_axis_and_recorded(rec, tmp_path):
    plan = sw.build_plan(f"mrclam:{rec}", "3", kind="dataset",
                         sets=["perturb.noise_factor=[1,2]", "loader.omega_scale=0.9"])
    sw.run_sweep(plan, tmp_path / "s", SerialEngine())
    a, b = _rows(tmp_path / "s" / "runs.csv")
    assert a["distance_m"] != b["distance_m"]                 # other commands were read
    st = json.loads((tmp_path / "s" / "runs" / f"{b['key']}.json").read_text())["settings"]
    assert st["perturb"]["noise_factor"] == 2.0
    assert set(st["perturb"]["noise_model"]) == {"sigma_v_mps", "sigma_v_frac",
                                                 "sigma_omega_radps", "sigma_omega_frac"}


@pytest.mark.parametrize("args, where", [
    (["--kind", "dataset", "mrclm:{rec}"], "SCENARIO: expected NAME:PATH"),
    (["--kind", "dataset", "mrclam:{rec}/absent"], "dataset folder not found"),
    (["--kind", "dataset", "mrclam:{rec}", "--set", "dataset.robot=3"],
     "dataset.robot: no robot 3"),
    (["--kind", "dataset", "mrclam:{rec}", "--set", "loader.omega_scal=0.9"],
     "loader.omega_scal: unknown mrclam loader option"),
    (["--kind", "dataset", "mrclam:{rec}", "--set", "slam.gate_prb=0.9"],
     "slam.gate_prb: unknown key; did you mean 'gate_prob'?"),
    (["--kind", "dataset", "mrclam:{rec}", "--set", "perturb.outlier=0.1"],
     "perturb.outlier: unknown key; did you mean 'outliers'?"),
    (["--kind", "dataset", "mrclam:{rec}", "--set", "perturb.noise_factor=[1,0.5]"],
     "perturb.noise_factor:"),
    (["--kind", "dataset", "mrclam:{rec}", "--set", "slam.initial_pose=[[0,0,0]]"],
     "slam.initial_pose:"),
    (["--kind", "dataset", "mrclam:{rec}", "--set", "sim.duration_s=5"], "sim: unknown table"),
    (["--kind", "dataset", "--set", "dataset.name=mrclamm", "--set", "dataset.path=."],
     "dataset.name: unknown dataset 'mrclamm'; did you mean 'mrclam'?"),
    (["--kind", "dataset", "rosbag:{rec}"], "dataset.name: rosbag has no ground truth"),
    (["--kind", "dataset", "{rec}/absent.toml"], "absent.toml: file not found"),
    (["--kind", "mrclam-sim", "--set", "sim.durations=5"], "sim.durations: unknown key"),
    (["--kind", "mrclam-sim", "--set", "sim.duration_s=0"], "sim.duration_s: bad value 0"),
    (["--kind", "mrclam-sim", "--set", "sim.room=[[15,-1]]"], "sim.room: bad value"),
    (["--kind", "mrclam-sim", "--set", "draw.v_scale=[[1.1,0.9]]"], "draw.v_scale: expected"),
    (["--kind", "mrclam-sim", "--set", "sim.range_is_depth=0.5"],
     "sim.range_is_depth: bad value 0.5 (expected 0 or 1)"),
    (["--kind", "mrclam-sim", "--set", "draw.range_is_depth=[[0,1]]"],
     "draw.range_is_depth: unknown key"),
])
def test_bad_input_is_one_line_and_exit_2(rec, tmp_path, capsys, args, where):
    args = [a.replace("{rec}", str(rec)) for a in args]
    assert main(["sweep", *args, "--dry-run", "--out", str(tmp_path / "x")]) == 2
    assert where in _one_error_line(capsys)


def test_study_file_paths_are_relative_to_the_file(rec, tmp_path, capsys):
    spec = tmp_path / "study.toml"
    (tmp_path / "data").symlink_to(rec)
    spec.write_text('[dataset]\nname = "mrclam"\npath = "data"\n[loader]\nomega_scale = 0.9\n'
                    '[perturb]\nheading_error_deg = 5\n')
    plan = sw.build_plan(str(spec), None, kind="dataset", sets=["perturb.outliers=[0,0.05]"])
    st = plan.specs[0].settings
    assert Path(st.dataset.path) == (tmp_path / "data").resolve()
    assert st.perturb.heading_error_deg == 5 and [s.settings.perturb.outliers
                                                  for s in plan.specs] == [0, 0.05]
    (tmp_path / "bad.toml").write_text('[dataset]\nname = "mrclam"\npath = "data"\nrobbot = 2\n')
    assert main(["sweep", "--kind", "dataset", str(tmp_path / "bad.toml"), "--dry-run",
                 "--out", str(tmp_path / "x")]) == 2
    line = _one_error_line(capsys)
    assert "bad.toml: dataset.robbot: unknown key; did you mean 'robot'?" in line


@pytest.mark.slow
def test_dask_cluster_gives_the_serial_bytes(tmp_path):
    distributed = pytest.importorskip("distributed")
    from slamnav.experiments.engines import DaskEngine
    plan = sw.build_plan("mrclam-sim", "0:2", kind="mrclam-sim",
                         sets=["sim.duration_s=40", "perturb.outliers=0.1"])
    sw.run_sweep(plan, tmp_path / "serial", SerialEngine())
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", host="127.0.0.1") as c:
        with DaskEngine(c.scheduler_address) as eng:
            rep = sw.run_sweep(plan, tmp_path / "dask", eng)
    assert (rep.n_done, rep.n_failed) == (2, 0)
    assert ((tmp_path / "dask" / "runs.csv").read_bytes()
            == (tmp_path / "serial" / "runs.csv").read_bytes())
    assert not math.isnan(float(_rows(tmp_path / "dask" / "runs.csv")[0]["ate_rmse_m"]))


def test_simulated_camera_near_limit_must_be_below_its_range():
    from slamnav.errors import ConfigError
    with pytest.raises(ConfigError, match="sim.min_range_m"):
        resolve_mrclam_sim(None, {"sim.min_range_m": 6.0})
    assert resolve_mrclam_sim(None, {"sim.min_range_m": 0.3}).sim["min_range_m"] == 0.3
