"""Smoothing back-ends (issue 16): graph building, GTSAM batch and iSAM2, g2o, CLI."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from conftest import cholesky_indeterminate_at

from slamnav.config.scenario import load_scenario
from slamnav.config.slam import SlamSettings
from slamnav.errors import ConfigError, LogFormatError
from slamnav.geometry.numdiff import numerical_jacobian
from slamnav.geometry.se2 import compose
from slamnav.smoothing import build_graph, compose_increments, row_estimates
from slamnav.smoothing.backend import adjoint, tangent_to_vector, vector_to_tangent
from slamnav.types import Obs, Odom

gtsam = pytest.importorskip("gtsam", reason="the gtsam extra is not installed")


def _sim(name="thesis-20", seed=0, duration=40.0, **over):
    from slamnav.simulation import simulate
    sc = load_scenario(name, {"duration_s": duration, **over})
    return sc, simulate(sc, seed=seed)


def _metrics(run, sim, known):
    from slamnav.experiments.runners import slam_metrics
    return slam_metrics(run, sim.times, sim.poses, sim.world, sim.obs_true_ids, known).metrics


# ---------------------------------------------------------------- graph (pure numpy)
def test_composed_covariance_is_the_first_order_propagation():
    rng = np.random.default_rng(0)
    d = rng.normal(size=(4, 3)) * [0.3, 0.1, 0.2]
    C = np.array([np.diag(rng.uniform(1e-4, 1e-2, 3)) for _ in range(4)])
    acc, P = compose_increments(d, C)
    ref = np.zeros(3)
    for di in d:
        ref = compose(ref, di)
    assert np.allclose(acc, ref)

    def f(flat):
        return compose_increments(flat.reshape(4, 3), np.zeros((4, 3, 3)))[0]
    J = numerical_jacobian(f, d.ravel())
    expect = sum(J[:, 3 * i:3 * i + 3] @ C[i] @ J[:, 3 * i:3 * i + 3].T for i in range(4))
    assert np.allclose(P, expect, atol=1e-9)


def test_decimated_keyframes_and_rows():
    # ODOM at 10 Hz, a scan every 5th step: 1 + 4 keyframes, one row per ODOM
    recs, t = [], 0.0
    for k in range(20):
        t = round(0.1 * (k + 1), 6)
        recs.append(Odom(t, np.array([0.1, 0.0, 0.02]), np.diag([1e-4, 1e-4, 1e-5])))
        if (k + 1) % 5 == 0:
            recs.append(Obs(t, 3.0, 0.1, 7))
    g = build_graph(recs, SlamSettings(association="known"))
    assert g.n_keys == 5 and g.row_t.size == 21 and len(g.scans) == 4
    assert np.array_equal(g.obs_key, [1, 2, 3, 4]) and np.all(g.obs_id == 7)
    d, P = compose_increments(np.tile([0.1, 0.0, 0.02], (5, 1)),
                              np.tile(np.diag([1e-4, 1e-4, 1e-5]), (5, 1, 1)))
    assert np.allclose(g.delta[0], d) and np.allclose(g.delta_cov[0], P)
    kp = np.zeros((5, 3))
    for k in range(4):
        kp[k + 1] = compose(kp[k], g.delta[k])
    poses, covs = row_estimates(g, kp, np.zeros((5, 3, 3)))
    dr = np.zeros((21, 3))
    for i in range(20):
        dr[i + 1] = compose(dr[i], [0.1, 0.0, 0.02])
    assert np.allclose(poses, dr)
    assert np.allclose(covs[5], 0) and covs[3, 0, 0] > 0     # keyframe rows are the keyframe


def test_tangent_maps_and_adjoint_match_gtsam():
    p = np.array([1.0, -2.0, 0.7])
    assert np.allclose(adjoint(p), gtsam.Pose2(*p).AdjointMap())
    C = np.array([[2.0, 0.3, 0.1], [0.3, 1.0, -0.2], [0.1, -0.2, 0.5]])
    assert np.allclose(tangent_to_vector(vector_to_tangent(C, 0.7), 0.7), C)
    # a small body-tangent step ξ moves (x, y) by R(θ) ξ_xy to first order
    xi = np.array([1e-6, 2e-6, 0.0])
    q = gtsam.Pose2(*p).retract(xi)
    R = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])
    assert np.allclose([q.x() - p[0], q.y() - p[1]], R @ xi[:2], atol=1e-11)


# ---------------------------------------------------------------- back-ends
def _huber(model):
    """GTSAM's Huber (k = 1.345, the back-ends' default kernel) around ``model``."""
    return gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Huber.Create(1.345), model)


def _independent_lm(records, sigma_r, sigma_b):
    """GTSAM LM on the same graph written without slamnav.smoothing (no sensor offset;
    range-bearing factors inside the default Huber kernel)."""
    from slamnav.models.noise import odometry_cov
    X = lambda k: gtsam.symbol("x", k)   # noqa: E731
    L = lambda j: gtsam.symbol("l", j)   # noqa: E731
    fg, vals = gtsam.NonlinearFactorGraph(), gtsam.Values()
    fg.add(gtsam.PriorFactorPose2(X(0), gtsam.Pose2(), gtsam.noiseModel.Isotropic.Sigma(3, 1e-6)))
    vals.insert(X(0), gtsam.Pose2())
    br = _huber(gtsam.noiseModel.Diagonal.Sigmas(np.array([sigma_b, sigma_r])))
    k, cur, seen, times = 0, gtsam.Pose2(), set(), {}
    for r in records:
        if isinstance(r, Odom):
            Pd = r.cov if r.cov is not None else odometry_cov(r.delta)
            c, s = np.cos(r.delta[2]), np.sin(r.delta[2])
            A = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1.0]])
            D = gtsam.Pose2(*r.delta)
            fg.add(gtsam.BetweenFactorPose2(X(k), X(k + 1), D,
                                            gtsam.noiseModel.Gaussian.Covariance(A @ Pd @ A.T)))
            cur = cur.compose(D)
            k += 1
            vals.insert(X(k), cur)
            times[k] = r.t
        elif isinstance(r, Obs) and r.id is not None:
            fg.add(gtsam.BearingRangeFactor2D(X(k), L(r.id), gtsam.Rot2(r.bearing), r.range, br))
            if r.id not in seen:
                seen.add(r.id)
                vals.insert(L(r.id), cur.transformFrom(
                    np.array([r.range * np.cos(r.bearing), r.range * np.sin(r.bearing)])))
    p = gtsam.LevenbergMarquardtParams()
    p.setRelativeErrorTol(1e-12)
    p.setAbsoluteErrorTol(0.0)
    res = gtsam.LevenbergMarquardtOptimizer(fg, vals, p).optimize()
    return np.array([[res.atPose2(X(i)).x(), res.atPose2(X(i)).y(), res.atPose2(X(i)).theta()]
                     for i in range(k + 1)])


def test_batch_and_isam2_reach_the_independent_optimum_known_ids():
    from slamnav.smoothing import run_backend
    sc, sim = _sim(seed=3, **{"slam.association": "known"})
    recs = sim.log_records(with_ids=True)
    ref = _independent_lm(recs, sc.sensor.sigma_range_m, sc.sensor.sigma_bearing_rad)
    runs = {b: run_backend(recs, sc.slam.model_copy(update={
        "backend": b, "sigma_range_m": sc.sensor.sigma_range_m,
        "sigma_bearing_rad": sc.sensor.sigma_bearing_rad})) for b in ("batch", "isam2")}
    true = sim.poses
    ate = {b: float(np.sqrt(np.mean(np.sum((r.poses[:, :2] - true[:, :2]) ** 2, 1))))
           for b, r in runs.items()}
    ate_ref = float(np.sqrt(np.mean(np.sum((ref[:, :2] - true[:, :2]) ** 2, 1))))
    assert np.allclose(runs["batch"].poses, ref, atol=1e-6)
    # the final LM polish of the isam2 estimate (smoother.polish) reaches the optimum too
    assert np.allclose(runs["isam2"].poses, ref, atol=1e-4)
    assert runs["isam2"].counts["polish"]["error_after"] <= runs["isam2"].counts["polish"][
        "error_before"]
    assert ate["batch"] <= 1.02 * ate_ref and ate["isam2"] <= 1.05 * ate_ref
    for r in runs.values():
        assert r.map_ids.size >= 10 and r.nis.size == 0
        ev = np.linalg.eigvalsh(r.pose_covs[1:])
        assert ev.min() > 0 and np.allclose(r.pose_covs, r.pose_covs.transpose(0, 2, 1))


NOISY = {"sensor.sigma_range_m": 0.1, "sensor.sigma_bearing_rad": 0.02,
         "sensor.max_range_m": 4.0}


@pytest.mark.slow
def test_pose_nees_and_isam2_vs_ekf_over_seeds():
    """One loop closure (130 s of thesis-40, σ 0.1 m / 0.02 rad, 4 m range), 6 seeds.

    Known ids: isam2's mean pose NEES ≤ 6 and in a band around 3; unknown ids (JCBB
    front-end): isam2's mean ATE ≤ 0.9× the EKF's on the same logs."""
    from slamnav.smoothing import run_backend
    nees, ate_e, ate_i = [], [], []
    for seed in range(6):
        sc, sim = _sim("thesis-40", seed=seed, duration=130.0, **NOISY)
        s = sc.slam.model_copy(update={"association": "known", "backend": "isam2"})
        m = _metrics(run_backend(sim.log_records(with_ids=True), s), sim, True)
        nees.append(m["mean_pose_nees"])
        recs = sim.log_records()
        s = sc.slam.model_copy(update={"association": "jcbb"})
        ate_e.append(_metrics(run_backend(recs, s), sim, False)["ate_rmse_m"])
        s = s.model_copy(update={"backend": "isam2"})
        ate_i.append(_metrics(run_backend(recs, s), sim, False)["ate_rmse_m"])
    print("nees", np.round(nees, 2), "ate ekf", np.round(ate_e, 4), "isam2", np.round(ate_i, 4))
    assert np.mean(nees) <= 6.0 and max(nees) < 12.0
    assert 1.0 < np.mean(nees) < 4.5
    assert np.mean(ate_i) <= 0.9 * np.mean(ate_e), (ate_i, ate_e)


def test_sensor_offset_is_handled_exactly():
    from slamnav.smoothing import run_backend
    over = {"sensor.offset_x_m": 0.6, "sensor.offset_y_m": -0.2, "sensor.offset_th_rad": 0.3,
            "slam.sensor_offset": [0.6, -0.2, 0.3], "slam.association": "known"}
    sc, sim = _sim(seed=1, duration=30.0, **over)
    recs = sim.log_records(with_ids=True)
    for b in ("batch", "isam2"):
        run = run_backend(recs, sc.slam.model_copy(update={"backend": b}))
        m = _metrics(run, sim, True)
        assert m["ate_rmse_m"] < 0.05 and m["map_rmse_m"] < 0.05, (b, m)
    wrong = run_backend(recs, sc.slam.model_copy(update={"backend": "batch",
                                                         "sensor_offset": (0, 0, 0)}))
    assert _metrics(wrong, sim, True)["map_rmse_m"] > 0.2


def test_robust_kernels_and_outlier_rejection_fix_a_wrong_association():
    from slamnav.smoothing import run_backend
    sc, sim = _sim(seed=2, duration=30.0, **{"slam.association": "known"})
    recs = list(sim.log_records(with_ids=True))
    # corrupt 20 observations: swap their id to another landmark
    idx = [i for i, r in enumerate(recs) if isinstance(r, Obs)][5::40][:20]
    for i in idx:
        r = recs[i]
        recs[i] = Obs(r.t, r.range, r.bearing, (r.id + 7) % 20)
    res = {}
    for name, sm in (("plain", {"kernel": "none"}), ("huber", {"kernel": "huber"}),
                     ("cauchy", {"kernel": "cauchy"}),
                     ("reject", {"kernel": "none", "reject_prob": 0.999})):
        s = sc.slam.model_copy(update={"backend": "batch",
                                       "smoother": sc.slam.smoother.model_copy(update=sm)})
        run = run_backend(recs, s)
        res[name] = _metrics(run, sim, True)["ate_rmse_m"]
        if name == "reject":
            assert run.counts["rejected"] >= 15
    assert res["cauchy"] < 0.5 * res["plain"] and res["huber"] < res["plain"]
    assert res["reject"] < 0.5 * res["plain"]
    # isam2 removes the same factors from its Bayes tree (removeFactorIndices)
    s = sc.slam.model_copy(update={"backend": "isam2", "smoother": sc.slam.smoother.model_copy(
        update={"reject_prob": 0.999})})
    run = run_backend(recs, s)
    assert run.counts["rejected"] >= 15
    assert _metrics(run, sim, True)["ate_rmse_m"] < 0.5 * res["plain"]


def test_batch_from_dead_reckoning_and_backend_gating():
    from slamnav.smoothing import run_backend
    sc, sim = _sim(seed=4, duration=30.0)
    recs = sim.log_records()
    s = sc.slam.model_copy(update={"backend": "batch", "smoother": sc.slam.smoother.model_copy(
        update={"init": "dead-reckoning"})})
    bad = s.model_copy(update={"association": "nn", "smoother": s.smoother.model_copy(
        update={"association": "backend"})})
    with pytest.raises(ConfigError, match="isam2"):
        run_backend(recs, bad)
    m_dr = _metrics(run_backend(sim.log_records(with_ids=True),
                                s.model_copy(update={"association": "known"})), sim, True)
    assert m_dr["ate_rmse_m"] < 0.05
    s = sc.slam.model_copy(update={"backend": "isam2", "smoother": sc.slam.smoother.model_copy(
        update={"association": "backend"})})
    m = _metrics(run_backend(recs, s), sim, False)
    fe = _metrics(run_backend(recs, sc.slam.model_copy(update={"backend": "isam2"})), sim, False)
    assert m["spurious_landmarks"] <= 1 and m["landmarks_matched"] >= fe["landmarks_matched"] - 1
    assert m["ate_rmse_m"] < 0.05 and fe["ate_rmse_m"] < 0.05


def test_isam2_reports_its_estimate_after_every_update():
    from slamnav.smoothing import run_smoother
    sc, sim = _sim(seed=5, duration=10.0, **{"slam.association": "known", "slam.backend": "isam2",
                                             "slam.smoother.update_every": 5})
    seen = []
    run = run_smoother(sim.log_records(with_ids=True), sc.slam,
                       on_update=lambda t, sm: seen.append((t, sm.pose())))
    assert 18 <= len(seen) <= 22
    assert np.all(np.diff([t for t, _ in seen]) > 0)
    assert np.allclose(seen[-1][1][:2], run.poses[-1, :2], atol=0.05)


def test_missing_gtsam_names_the_extra(monkeypatch, tmp_path, capsys):
    from slamnav.cli.main import main
    from slamnav.smoothing import run_backend
    monkeypatch.setitem(sys.modules, "gtsam", None)
    with pytest.raises(ConfigError, match=r"slamnav\[gtsam\]"):
        run_backend([Odom(0.1, np.zeros(3))], SlamSettings(backend="isam2"))
    log = tmp_path / "log.txt"
    log.write_text("ODOM 0.1 0.1 0 0\nOBS 0.1 2 0.1 1\n")
    assert main(["slam", str(log), "--out", str(tmp_path / "o"), "--backend", "batch"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "slamnav[gtsam]" in err[0]


# ---------------------------------------------------------------- CLI, g2o
@pytest.fixture(scope="module")
def simlog(tmp_path_factory):
    from slamnav.cli.main import main
    d = tmp_path_factory.mktemp("sim")
    assert main(["simulate", "thesis-20", "--out", str(d), "--seed", "2", "--with-ids",
                 "--set", "duration_s=30", "--no-figure", "-q"]) == 0
    return d


@pytest.mark.parametrize("backend", ["isam2", "batch"])
def test_cli_slam_backend_writes_the_same_files_byte_identically(simlog, tmp_path, backend):
    from slamnav.cli.main import main
    from slamnav.io.results import read_poses_csv
    for name in ("a", "b"):
        assert main(["slam", str(simlog / "log.txt"), "--out", str(tmp_path / name),
                     "--known-ids", "--backend", backend, "--truth", str(simlog / "truth.txt"),
                     "--no-figures", "-q"]) == 0
    for f in ("poses.csv", "map.csv", "summary.json", "trajectory.tum"):
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    t, p, c = read_poses_csv(tmp_path / "a" / "poses.csv")
    assert t.size == 301 and np.all(np.diff(t) > 0)
    s = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert s["settings"]["backend"] == backend and s["counts"]["keyframes"] == 301
    m = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert m["ate_rmse_m"] < 0.05 and 0.5 < m["mean_pose_nees"] < 6


def test_g2o_export_is_read_by_gtsam_and_gives_the_same_optimum(simlog, tmp_path):
    from slamnav.cli.main import main
    from slamnav.io.g2o import read_g2o
    xy, br = tmp_path / "g.g2o", tmp_path / "br.g2o"
    assert main(["convert", "log", str(simlog / "log.txt"), "--to", "g2o", "--out", str(xy)]) == 0
    assert main(["convert", "log", str(simlog / "log.txt"), "--to", "g2o", "--out", str(br),
                 "--g2o-landmarks", "br"]) == 0
    g = read_g2o(xy)
    assert len(g["poses"]) == 301 and len(g["edges"]) == 300 and len(g["points"]) >= 5
    assert len(g["point_edges"]) > 1000
    fg, vals = gtsam.readG2o(str(xy), False)
    assert fg.size() == 300 and vals.size() == 301 + len(g["points"])  # skips EDGE_SE2_XY
    fg, vals = gtsam.readG2o(str(br), False)
    assert fg.size() == 300 + len(g["point_edges"])
    for i in range(fg.size()):      # the back-ends' default kernel on GTSAM's own factors
        f = fg.at(i)
        if isinstance(f, gtsam.BearingRangeFactor2D):
            fg.replace(i, f.cloneWithNewNoiseModel(_huber(f.noiseModel())))
    fg.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(), gtsam.noiseModel.Isotropic.Sigma(3, 1e-6)))
    lp = gtsam.LevenbergMarquardtParams()
    lp.setRelativeErrorTol(1e-12)
    lp.setAbsoluteErrorTol(0.0)
    res = gtsam.LevenbergMarquardtOptimizer(fg, vals, lp).optimize()
    assert main(["slam", str(simlog / "log.txt"), "--out", str(tmp_path / "b"), "--known-ids",
                 "--backend", "batch", "-q"]) == 0
    from slamnav.io.results import read_poses_csv
    _, p, _ = read_poses_csv(tmp_path / "b" / "poses.csv")
    q = res.atPose2(300)
    assert np.allclose(p[-1], [q.x(), q.y(), q.theta()], atol=1e-6)


def test_g2o_reader_names_the_bad_line(tmp_path):
    from slamnav.io.g2o import read_g2o
    f = tmp_path / "bad.g2o"
    f.write_text("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1 1 0\n")
    with pytest.raises(LogFormatError, match=r"bad.g2o:2"):
        read_g2o(f)
    f.write_text("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n")
    with pytest.raises(LogFormatError, match="unknown g2o record"):
        read_g2o(f)


def test_sweep_over_backends(tmp_path, capsys):
    from slamnav.cli.main import main
    out = tmp_path / "s"
    assert main(["sweep", "small-loop", "--seeds", "0:1", "--set", "duration_s=5.0",
                 "--set", "slam.association=known", "--set", "slam.backend=[ekf,isam2,batch]",
                 "--workers", "1", "--no-progress", "--out", str(out)]) == 0
    text = (out / "runs.csv").read_text()
    assert "isam2" in text and "batch" in text


def test_cli_dataset_backend_and_nested_set(tmp_path, capsys):
    from conftest import need

    from slamnav.cli.main import main
    p = need("freiburg_ekf_slam")
    out = tmp_path / "fr"
    assert main(["dataset", "freiburg", str(p), "--known-ids", "--backend", "isam2",
                 "--set", "smoother.kernel=huber", "--out", str(out), "--no-figures",
                 "-q"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    s = json.loads((out / "summary.json").read_text())
    assert m["backend"] == "isam2" and s["settings"]["smoother"]["kernel"] == "huber"
    assert m["map_rmse_m"] < 0.5 and m["landmarks_mapped"] == 9
    assert main(["dataset", "freiburg", str(p), "--known-ids", "--set", "smoother.nope=1",
                 "--out", str(tmp_path / "x"), "-q"]) == 2
    assert "smoother.nope" in capsys.readouterr().err


def test_dataset_settings_merge_nested_overrides():
    from types import SimpleNamespace

    from slamnav.datasets.runner import dataset_settings
    ds = SimpleNamespace(name="x", start_pose=(0.0, 0.0, 0.0),
                         slam_defaults={"smoother": {"update_every": 5}})
    s = dataset_settings(ds, {"smoother": {"kernel": "cauchy"}, "backend": "isam2"})
    assert s.smoother.update_every == 5 and s.smoother.kernel == "cauchy"


def test_smoother_front_end_takes_the_banks_final_decisions():
    """hypotheses > 1: the factors' landmarks are the decisions of the hypothesis best
    at the end (the log of tests/test_slam_hypotheses.py: the single filter matches L2's
    sighting to L1 and stays at the origin; the bank's best took L2)."""
    from test_slam_hypotheses import _ambiguous_log, _settings
    from slamnav.smoothing import run_backend
    recs = _ambiguous_log()
    for backend in ("batch", "isam2"):
        one = run_backend(recs, _settings(backend=backend))
        bank = run_backend(recs, _settings(backend=backend, hypotheses=4))
        assert abs(one.poses[-1, 1]) < 0.3, backend
        assert bank.poses[-1, 1] == pytest.approx(-1.0, abs=0.1), backend
        assert bank.map_ids.size == 3
        assert bank.summary["counts"]["hypotheses"]["kept"] >= 1
        assert "hypotheses" not in one.summary["counts"]


def test_isam2_starts_again_with_qr_when_cholesky_meets_an_indeterminate_system(monkeypatch):
    """MRCLAM Dataset 2 robot 5 with unknown ids stopped with GTSAM's
    IndeterminateSystemException (near x4080) under Cholesky; QR solves it. The guard:
    the pass is run again with QR, and counts say so; other errors still raise."""
    from slamnav.smoothing import backend as B
    from slamnav.smoothing import run_smoother
    sc, sim = _sim(seed=5, duration=10.0, **{"slam.association": "known",
                                             "slam.backend": "isam2"})
    recs = sim.log_records(with_ids=True)
    ref = run_smoother(recs, sc.slam)
    assert ref.summary["counts"]["factorization"] == "cholesky"
    cholesky_indeterminate_at(monkeypatch, 7)
    run = run_smoother(recs, sc.slam)
    assert run.summary["counts"]["factorization"] == (
        "qr: cholesky met an indeterminate system near x7")
    assert run.summary["settings"]["smoother"]["factorization"] == "qr"
    assert np.allclose(run.poses, ref.poses, atol=1e-6)

    def broken(self):
        raise RuntimeError("something else")

    monkeypatch.setattr(B.Isam2Smoother, "update", broken)
    with pytest.raises(RuntimeError, match="something else"):
        run_smoother(recs, sc.slam)
