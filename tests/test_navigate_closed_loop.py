"""Closed loop: simulator (truth) → EKF-SLAM (estimate) → potential field (acts on it)."""

import json

import numpy as np
import pytest

from slamnav.cli.main import main
from slamnav.config.scenario import load_scenario
from slamnav.mission import run_mission
from slamnav.mission.navigate import (CLOSED_LOOP_STATUSES, REACHED_STATUSES,
                                      navigate_closed_loop, navigate_scenario,
                                      truthful_status, write_navigation_result)
from slamnav.simulation import Simulator
from slamnav.simulation.run import build_scenario_world, log_params, scenario_rngs
from slamnav.slam import EkfSlam, resolve_settings, run_slam

FAST = {"slam.association": "known"}  # known ids keep these tests quick


def test_u_trap_closed_loop_none_stalls_and_auto_escapes():
    none = navigate_scenario(load_scenario("u-trap", overrides={**FAST, "duration_s": 80}))
    assert none.status == "local_minimum"
    assert none.nav.true_goal_error_m > 3.0
    assert none.nav.collisions == 0
    auto = navigate_scenario(load_scenario("u-trap", overrides={
        **FAST, "field.escape": "auto", "duration_s": 300}))
    assert auto.status == "reached"
    tol = auto.scenario.field.goal_tolerance_m
    assert auto.nav.est_goal_error_m <= tol
    assert auto.nav.true_goal_error_m <= tol  # "reached" is true, not just believed
    assert auto.nav.true_goal_error_m < 0.5  # the estimate it stopped on was close to truth
    assert auto.nav.collisions == 0 and auto.nav.min_clearance_m > 0
    assert auto.nav.escapes >= 1


def _blind_scenario(**extra):
    # one trunk on the straight line, and a sensor that never detects it: the field
    # has nothing to avoid, the TRUE world is hit
    ov = {**FAST, "duration_s": 60, "start_pose": [0.0, 0.0, 0.0], "goal": [8.0, 0.0],
          "world": {"kind": "explicit", "landmarks": [[4.0, 0.0]],
                    "landmark_radii": [0.3], "bounds": [-2.0, -4.0, 10.0, 4.0]},
          "sensor.p_detect": 0.0, **extra}
    return load_scenario("default-mission", overrides=ov)


def test_collisions_are_counted_against_the_true_world():
    run = navigate_scenario(_blind_scenario())
    assert run.status == "collision"
    assert run.nav.collisions == 1
    assert run.nav.min_clearance_m < 0
    x = run.nav.true_poses[-1, 0]
    assert 3.0 < x < 4.0  # stopped at the trunk
    assert len(run.final_map[0]) == 0  # it never mapped it


def _assert_truthful(nav):
    # "reached" only with the TRUE robot within the tolerance
    tol = nav.goal_tolerance_m
    if nav.status in REACHED_STATUSES:
        assert nav.est_goal_error_m <= tol
        assert nav.status == ("reached" if nav.true_goal_error_m <= tol
                              else "reached_estimate_only")
    assert not (nav.status == "reached" and nav.true_goal_error_m > tol)


@pytest.mark.parametrize("seed", [0, 1])
def test_seen_trunk_is_avoided(seed):
    run = navigate_scenario(_blind_scenario(**{"sensor.p_detect": 1.0}), seed=seed)
    assert run.status in REACHED_STATUSES
    _assert_truthful(run.nav)
    assert run.nav.collisions == 0 and run.nav.min_clearance_m > 0


def test_truthful_status():
    assert truthful_status("reached", 0.215, 0.2) == "reached_estimate_only"
    assert truthful_status("reached", 0.2, 0.2) == "reached"
    assert truthful_status("reached", float("nan"), 0.2) == "reached_estimate_only"
    for st in ("local_minimum", "collision", "timeout"):
        assert truthful_status(st, 5.0, 0.2) == st
    assert set(REACHED_STATUSES) <= set(CLOSED_LOOP_STATUSES)


class _Ahead:
    """An estimator that believes it is ``dx`` metres further along x than its filter."""

    def __init__(self, ekf, dx):
        self._ekf, self._dx = ekf, dx

    @property
    def pose(self):
        p = np.array(self._ekf.pose, float)
        p[0] += self._dx
        return p

    def __getattr__(self, name):
        return getattr(self._ekf, name)


def test_stopping_on_a_wrong_estimate_is_not_reported_reached(tmp_path):
    sc = _blind_scenario(**{"world.landmarks": [[4.0, 2.0]], "sensor.p_detect": 1.0})
    ss = resolve_settings(log_params(sc), sc.slam)[0].model_copy(
        update={"initial_pose": tuple(sc.start_pose)})
    sim = Simulator(build_scenario_world(sc), sc.robot, sc.sensor, sc.dt_s,
                    np.asarray(sc.start_pose, float), scenario_rngs(sc.seed)[1])
    nav = navigate_closed_loop(sim, _Ahead(EkfSlam(ss), 0.4), sc.field, sc.goal, 60.0,
                               robot=sc.robot)
    tol = sc.field.goal_tolerance_m
    assert nav.est_goal_error_m <= tol < nav.true_goal_error_m
    assert nav.status == "reached_estimate_only"
    assert nav.summary()["true_goal_error_m"] > tol >= nav.summary()["est_goal_error_m"]
    assert nav.summary()["reached_estimate"] is True
    _assert_truthful(nav)


def test_mission_goes_on_after_reached_estimate_only_and_reports_the_truth(monkeypatch):
    import slamnav.slam as slam_pkg
    real = slam_pkg.EkfSlam
    monkeypatch.setattr(slam_pkg, "EkfSlam", lambda settings: _Ahead(real(settings), 0.4))
    sc = load_scenario("small-mission", overrides={"mission.dead_reckoning": False,
                                                   "mission.report": False})
    run = run_mission(sc, seed=0)
    s = run.summary()
    leg = run.slam.goal_leg
    assert leg.status == "reached_estimate_only"
    assert leg.true_goal_error_m > sc.field.goal_tolerance_m
    assert s["goal_leg_status"] == "reached_estimate_only"
    assert s["states"][:2] == ["to_goal", "plan"]  # it still plans home
    assert s["reached_goal_estimated"] is True
    assert s["reached_goal"] == (s["goal_error_true_m"] <= sc.mission.goal_success_m)
    assert s["navigation"]["status"] == "reached_estimate_only"
    if run.slam.home_legs and s["home_leg_status"] in REACHED_STATUSES:
        h = run.slam.home_legs[-1]
        assert (h.status == "reached") == (h.true_goal_error_m <= h.goal_tolerance_m)


def test_online_filter_equals_a_replay_of_the_written_log(tmp_path):
    run = navigate_scenario(load_scenario("u-trap", overrides={"duration_s": 15}))
    assert run.status == "timeout"
    rep = run_slam(run.log_records, run.slam_settings)
    on = run.slam_run
    np.testing.assert_array_equal(on.times, rep.times)
    np.testing.assert_array_equal(on.poses, rep.poses)
    np.testing.assert_array_equal(on.pose_covs, rep.pose_covs)
    np.testing.assert_array_equal(on.map_means, rep.map_means)
    write_navigation_result(tmp_path, run)
    from slamnav.io.eventlog import read_log
    rep2 = run_slam(read_log(tmp_path / "log.txt"), run.slam_settings)
    np.testing.assert_allclose(rep2.poses, on.poses, rtol=0, atol=1e-12)


def test_navigate_command_writes_the_result_directory(tmp_path, capsys):
    out = tmp_path / "nav"
    args = ["navigate", "u-trap", "--set", "slam.association='known'", "--set",
            "duration_s=30", "--out", str(out)]
    assert main(args) == 0
    names = {p.name for p in out.iterdir()}
    assert {"log.txt", "truth.txt", "poses.csv", "map.csv", "summary.json",
            "trajectory.tum", "map_history.npz", "path_to_goal.csv", "field.npz",
            "navigate.png"} <= names
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] in CLOSED_LOOP_STATUSES
    assert s["navigation"]["status"] == s["status"]
    nv = s["navigation"]
    assert nv["goal_tolerance_m"] == 0.2 and "true_goal_error_m" in nv
    assert not (s["status"] == "reached" and nv["true_goal_error_m"] > 0.2)
    assert (out / "path_to_goal.csv").read_text().splitlines()[0] == "x,y"
    with np.load(out / "field.npz") as z:
        assert z["U"].shape == (len(z["ys"]), len(z["xs"]))
    out2 = tmp_path / "nav2"
    assert main(args[:-1] + [str(out2)]) == 0
    for name in ("log.txt", "truth.txt", "poses.csv", "map.csv", "path_to_goal.csv",
                 "field.npz", "navigate.png"):
        assert (out / name).read_bytes() == (out2 / name).read_bytes(), name


@pytest.mark.parametrize("args,needle", [
    (["u-trap", "--set", "field.etta=2"], "did you mean 'eta'"),
    (["small-loop"], "goal"),
    (["u-trap", "--max-time", "-1"], "--max-time"),
])
def test_navigate_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, needle):
    rc = main(["navigate", *args, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0]
