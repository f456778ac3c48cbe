"""iSAM2 as the online estimator of the closed loop (issue 16 item 3): OnlineIsam2,
``slam.backend = "isam2"`` in ``navigate`` and ``mission``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import cholesky_indeterminate_at

from slamnav.config.scenario import load_scenario
from slamnav.errors import ConfigError
from slamnav.types import Obs, Odom

pytest.importorskip("gtsam", reason="the gtsam extra is not installed")


def _feed(est, records, known: bool):
    """Drive an estimator through a log as the closed loop does: predict per ODOM, one
    update per scan; the pose after each update."""
    out, scan_t, z, ids = [], None, [], []

    def flush():
        if scan_t is not None:
            est.update(scan_t, np.array(z, float).reshape(-1, 2),
                       np.array(ids, int) if known else None)
            out.append((scan_t, est.pose))

    for r in records:
        if isinstance(r, Odom):
            flush()
            scan_t, z, ids = None, [], []
            est.predict(r)
        elif isinstance(r, Obs):
            if scan_t is not None and r.t != scan_t:
                flush()
                z, ids = [], []
            scan_t = float(r.t)
            z.append((r.range, r.bearing))
            ids.append(-1 if r.id is None else r.id)
    flush()
    return out


@pytest.mark.parametrize("association", ["known", "jcbb"])
def test_online_poses_are_the_offline_isam2_estimates_after_each_update(association):
    from slamnav.simulation import simulate
    from slamnav.slam import resolve_settings
    from slamnav.smoothing import run_smoother
    from slamnav.smoothing.online import OnlineIsam2
    sc = load_scenario("thesis-20", {"duration_s": 12.0, "slam.association": association,
                                     "slam.backend": "isam2",
                                     "slam.smoother.reanchor_every": 1})
    sim = simulate(sc, seed=3)
    recs = list(sim.log_records(with_ids=True))
    offline = []
    run_smoother(recs, sc.slam, on_update=lambda t, sm: offline.append((t, sm.pose())))
    s, _ = resolve_settings(recs, sc.slam)
    est = OnlineIsam2(s)
    online = _feed(est, recs, association == "known")
    assert len(online) == len(offline) > 50
    t_on = np.array([t for t, _ in online])
    t_off = np.array([t for t, _ in offline])
    assert np.array_equal(t_on, t_off)
    p_on = np.array([p for _, p in online])
    p_off = np.array([p for _, p in offline])
    assert np.abs(p_on[:, :2] - p_off[:, :2]).max() < 1e-6
    assert est.counts["scans"] == len(online)
    ids, means, covs = est.landmarks()
    assert ids.size == means.shape[0] == covs.shape[0] > 0
    assert np.all(np.linalg.eigvalsh(covs) > 0)


def test_online_pose_between_scans_composes_the_odometry_and_grows_its_covariance():
    from slamnav.simulation import simulate
    from slamnav.slam import resolve_settings
    from slamnav.smoothing.online import OnlineIsam2
    sc = load_scenario("thesis-20", {"duration_s": 5.0, "slam.association": "known",
                                     "slam.backend": "isam2"})
    sim = simulate(sc, seed=1)
    recs = list(sim.log_records(with_ids=True))
    s, _ = resolve_settings(recs, sc.slam)
    est = OnlineIsam2(s)
    _feed(est, recs, True)
    x0, P0 = est.pose, est.pose_cov
    est.predict(Odom(est.t + 0.1, np.array([0.1, 0.0, 0.05]), None))
    x1, P1 = est.pose, est.pose_cov
    assert np.allclose(x1[:2], x0[:2] + 0.1 * np.array([np.cos(x0[2]), np.sin(x0[2])]))
    assert np.isclose(x1[2], x0[2] + 0.05)
    assert np.all(np.linalg.eigvalsh(P1 - P0) > -1e-12) and np.trace(P1) > np.trace(P0)


def test_mission_drives_home_on_the_isam2_estimate(tmp_path):
    from slamnav.mission import run_mission
    sc = load_scenario("small-mission", {"slam.backend": "isam2"})
    m = run_mission(sc, seed=0, dead_reckoning=False)
    s = m.slam.summary(sc.mission)
    assert s["estimator"] == "isam2"
    assert s["returned_home"] and s["reached_goal"]
    assert m.slam_run.summary["backend"] == "isam2"
    assert "iSAM2" in m.slam_run.summary["source"]
    # the online covariances stay consistent with the true error (3 dof, mean NEES)
    e = m.slam.est_poses - m.slam.true_poses
    e[:, 2] = np.angle(np.exp(1j * e[:, 2]))
    nees = [float(v @ np.linalg.solve(C, v)) for v, C in zip(e[1:], m.slam.est_covs[1:])]
    assert np.mean(nees) < 6.0


def test_cli_mission_backend_isam2_and_batch_refused(tmp_path, capsys):
    from slamnav.cli.main import main
    out = tmp_path / "m"
    assert main(["mission", "small-mission", "--set", "slam.backend=isam2", "--out", str(out),
                 "--no-animation", "--no-report", "--no-dead-reckoning", "-q"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["estimator"] == "isam2" and s["backend"] == "isam2"
    capsys.readouterr()
    assert main(["mission", "small-mission", "--set", "slam.backend=batch",
                 "--out", str(tmp_path / "b"), "--no-report", "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "slam.backend" in err[0] and "online" in err[0]


def test_navigate_refuses_batch_before_driving():
    from slamnav.mission.navigate import navigate_scenario
    sc = load_scenario("small-mission", {"slam.backend": "batch"})
    with pytest.raises(ConfigError, match="online estimator"):
        navigate_scenario(sc)


def test_isam2_online_refuses_a_bank_of_hypotheses():
    from slamnav.mission.navigate import navigate_scenario
    sc = load_scenario("small-mission", {"slam.backend": "isam2", "slam.hypotheses": 4,
                                         "slam.association": "jcbb"})
    with pytest.raises(ConfigError, match="hypotheses"):
        navigate_scenario(sc)


def test_online_isam2_goes_on_with_qr_when_cholesky_meets_an_indeterminate_system(monkeypatch):
    """A valid run never ends in GTSAM's IndeterminateSystemException: the scans so far
    are replayed into an iSAM2 with QR; other errors still raise."""
    from slamnav.simulation import simulate
    from slamnav.slam import resolve_settings
    from slamnav.smoothing import backend as B
    from slamnav.smoothing.online import OnlineIsam2
    sc = load_scenario("thesis-20", {"duration_s": 8.0, "slam.association": "known",
                                     "slam.backend": "isam2"})
    recs = list(simulate(sc, seed=2).log_records(with_ids=True))
    s, _ = resolve_settings(recs, sc.slam)
    ref = _feed(OnlineIsam2(s), recs, True)
    cholesky_indeterminate_at(monkeypatch, 7)
    est = OnlineIsam2(s)
    got = _feed(est, recs, True)
    assert est.counts["factorization"] == "qr: cholesky met an indeterminate system near x7"
    assert est.sm.s.smoother.factorization == "qr"
    assert len(got) == len(ref)
    assert np.abs(np.array([p for _, p in got]) - np.array([p for _, p in ref])).max() < 1e-6

    def broken(self):
        raise RuntimeError("something else")

    monkeypatch.setattr(B.Isam2Smoother, "update", broken)
    with pytest.raises(RuntimeError, match="something else"):
        _feed(OnlineIsam2(s), recs, True)
