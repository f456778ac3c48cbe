"""The issue's end-to-end check on the bundled small scenario."""

import json

import numpy as np
import pytest

from slamnav.config.scenario import load_scenario
from slamnav.mission import run_mission, write_mission_result


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("small-mission")


@pytest.fixture(scope="module")
def run(scenario):
    return run_mission(scenario, seed=0)


def test_reaches_the_goal_and_returns_within_half_a_metre(run):
    s = run.summary()
    assert s["states"] == ["to_goal", "plan", "to_home", "done"]
    assert s["reached_goal"] is True and s["returned_home"] is True
    assert s["final_distance_to_start_true_m"] < 0.5
    assert s["collisions"] == 0
    # the truth agrees with what the robot believes
    assert abs(s["final_distance_to_start_true_m"] -
               s["final_distance_to_start_estimated_m"]) < 0.2
    assert s["landmarks_mapped"] >= 10
    assert s["route_home_length_m"] >= 9.0  # the goal is 10 m away
    for key in ("path_length_to_goal_m", "path_length_home_m", "duration_s",
                "dead_reckoning_final_distance_to_start_true_m"):
        assert s[key] is not None and s[key] > 0


def test_the_route_home_starts_at_the_estimate_and_ends_at_home(run):
    d = run.slam
    route = d.route
    assert len(route) >= 2
    np.testing.assert_allclose(route[0], d.plan_poses[0][:2])
    np.testing.assert_allclose(route[-1], d.home_est)
    # the route was planned from the estimate, not from the true pose
    assert not np.allclose(route[0], d.goal_leg.true_poses[-1, :2])


def _group(scenario, seeds):
    slam, dr = [], []
    for s in seeds:
        m = run_mission(scenario, seed=s).summary()
        assert m["returned_home"], (s, m["state"])
        slam.append(m["final_distance_to_start_true_m"])
        dr.append(m["dead_reckoning_final_distance_to_start_true_m"])
    return np.array(slam), np.array(dr)


# ten seeds in two halves, so that pytest-xdist runs them on both cores
@pytest.mark.slow
@pytest.mark.parametrize("seeds", [range(0, 5), range(5, 10)], ids=["seeds0-4", "seeds5-9"])
def test_slam_brings_the_robot_closer_to_home_than_dead_reckoning(scenario, seeds):
    slam, dr = _group(scenario, seeds)
    assert np.all(slam < 0.5)
    assert slam.mean() < dr.mean()
    assert np.sum(slam < dr) >= 4


def test_same_seed_gives_byte_identical_files(scenario, run, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    write_mission_result(a, run)
    write_mission_result(b, run_mission(scenario, seed=0))
    names = sorted(p.name for p in a.iterdir())
    assert names == sorted(p.name for p in b.iterdir())
    assert "map.yaml" not in names  # home_map = "landmarks": no occupancy grid
    for n in names:
        if n != "timing.json":
            assert (a / n).read_bytes() == (b / n).read_bytes(), n
    for n in ("poses.csv", "map.csv", "summary.json", "trajectory.tum", "log.txt",
              "truth.txt", "path_to_goal.csv", "route_home.csv", "path_home.csv",
              "field.npz", "plan.npz", "map_history.npz", "dead_reckoning.csv",
              "scenario.toml"):
        assert n in names
    s = json.loads((a / "summary.json").read_text())
    assert s["seed"] == 0 and s["scenario_settings"]["seed"] == 0
    assert s["scenario_settings"]["mission"]["home_success_m"] == 0.5
    assert "wall_s" not in s


def test_result_files_follow_the_formats(run, tmp_path):
    from slamnav.io.eventlog import read_log
    from slamnav.io.results import read_poses_csv
    from slamnav.types import Odom, Truth
    write_mission_result(tmp_path, run)
    t, poses, covs = read_poses_csv(tmp_path / "poses.csv")
    recs = read_log(tmp_path / "log.txt")
    n_odom = sum(isinstance(r, Odom) for r in recs)
    assert len(t) == n_odom + 1  # the start, then one per ODOM
    assert not any(isinstance(r, Truth) for r in recs)
    assert (tmp_path / "route_home.csv").read_text().startswith("x,y\n")
    with np.load(tmp_path / "plan.npz") as z:
        assert z["value"].shape == z["dead"].shape == (len(z["ys"]), len(z["xs"]))
        assert z["dead"].dtype == bool
    with np.load(tmp_path / "field.npz") as z:
        assert z["U"].shape == (len(z["ys"]), len(z["xs"]))
    # a replay of the log with the recorded settings gives the online filter's numbers
    from slamnav.slam import run_slam
    rep = run_slam(recs, run.slam_settings)
    np.testing.assert_allclose(rep.poses[-1], poses[-1], atol=1e-6)


def test_failed_leg_ends_the_mission_with_its_reason(scenario):
    sc = scenario.model_copy(update={"mission": scenario.mission.model_copy(
        update={"goal_time_s": 2.0})})
    r = run_mission(sc, seed=0, dead_reckoning=False)
    s = r.summary()
    assert s["state"] == "failed(to_goal: timeout)"
    assert s["reached_goal"] is False and s["returned_home"] is False
    assert s["dead_reckoning"] is None
    assert s["dead_reckoning_final_distance_to_start_true_m"] is None


def test_replanning_follows_the_newest_route(scenario):
    sc = scenario.model_copy(update={"mission": scenario.mission.model_copy(
        update={"replan_every_s": 10.0})})
    r = run_mission(sc, seed=0, dead_reckoning=False)
    s = r.summary()
    assert s["replans"] >= 1
    assert s["states"][:3] == ["to_goal", "plan", "to_home"]
    assert s["states"].count("plan") == s["replans"] + 1
    assert s["returned_home"] is True


def test_the_planner_reads_only_the_estimated_map_and_pose(scenario, monkeypatch):
    import slamnav.planning as planning
    calls = []
    real = planning.plan_route

    def spy(means, covs, start, goal, settings=None, seen=None, **kw):
        calls.append((np.array(means), np.array(start), np.array(goal), kw))
        return real(means, covs, start, goal, settings, seen=seen, **kw)

    monkeypatch.setattr(planning, "plan_route", spy)
    r = run_mission(scenario, seed=0, dead_reckoning=False)
    d = r.slam
    # the field's escape may plan too (toward the goal); the route home is the call to home
    home_calls = [c for c in calls if np.array_equal(c[2], d.home_est)]
    assert len(home_calls) == 1
    means, start, goal, kw = home_calls[0]
    np.testing.assert_array_equal(means, d.goal_map[1])  # the filter's map at the goal
    np.testing.assert_array_equal(start, d.goal_leg.est_poses[-1, :2])
    np.testing.assert_array_equal(goal, d.home_est)
    assert "obstacle_radii" not in kw  # no true radii either
    # the estimated map is not the true one (it is an estimate)
    assert not np.array_equal(np.sort(means, axis=0), np.sort(r.world.landmarks, axis=0))


def test_a_bank_of_hypotheses_drives_the_mission_when_asked():
    """``slam.hypotheses > 1`` is not ignored in the closed loop: the bank is the
    estimator and the loop reads its best hypothesis."""
    from slamnav.slam.hypotheses import HypothesisBank
    sc = load_scenario("small-mission", {"slam.hypotheses": 4, "slam.association": "jcbb"})
    r = run_mission(sc, seed=0, dead_reckoning=False)
    est = r.slam.est
    assert isinstance(est, HypothesisBank)
    assert 1 <= len(est.hyps) <= 4
    np.testing.assert_array_equal(r.slam.est_poses[-1], est.best.pose)
    s = r.slam.summary(sc.mission)
    assert s["returned_home"] and s["reached_goal"]
    ids, _, _ = est.landmarks()
    assert ids.size == r.slam_run.map_ids.size
