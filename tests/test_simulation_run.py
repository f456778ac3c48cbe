"""The simulation loop: determinism, what is recorded, and that it is consistent."""

import numpy as np
import pytest

from slamnav.config.scenario import validate_scenario
from slamnav.errors import ConfigError
from slamnav.geometry import relative, wrap_angle
from slamnav.io.eventlog import read_log
from slamnav.models.range_bearing import h
from slamnav.scenarios import load_scenario
from slamnav.simulation import (ConstantController, Simulator, build_scenario_world, simulate,
                                write_simulation)
from slamnav.types import Landmark, Obs, Odom, Param, Truth


@pytest.fixture(scope="module")
def small():
    return simulate(load_scenario("small-loop"))


def test_same_seed_gives_byte_identical_files(tmp_path):
    sc = load_scenario("small-loop", overrides={"sensor.false_alarms_per_scan": 0.5,
                                                "sensor.p_detect": 0.8})
    a, b = tmp_path / "a", tmp_path / "b"
    write_simulation(a, simulate(sc, seed=5), with_ids=True)
    write_simulation(b, simulate(sc, seed=5), with_ids=True)
    for name in ("log.txt", "truth.txt", "scenario.toml", "simulation.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    write_simulation(tmp_path / "c", simulate(sc, seed=6), with_ids=True)
    assert (tmp_path / "c" / "log.txt").read_bytes() != (a / "log.txt").read_bytes()


def test_resolved_scenario_reproduces_the_run(tmp_path, small):
    write_simulation(tmp_path / "a", small)
    again = load_scenario(tmp_path / "a" / "scenario.toml")
    write_simulation(tmp_path / "b", simulate(again))
    assert (tmp_path / "a" / "log.txt").read_bytes() == \
        (tmp_path / "b" / "log.txt").read_bytes()


def test_log_structure_and_no_truth_in_it(tmp_path, small):
    paths = write_simulation(tmp_path, small)
    log = read_log(paths["log"])
    assert all(isinstance(r, (Param, Odom, Obs)) for r in log)
    assert all(r.id is None for r in log if isinstance(r, Obs))
    odoms = [r for r in log if isinstance(r, Odom)]
    assert len(odoms) == small.scenario.n_steps == 300
    assert all(r.cov is not None for r in odoms)
    np.testing.assert_allclose([r.t for r in odoms], 0.1 * np.arange(1, 301))
    params = {r.name: r.value for r in log if isinstance(r, Param)}
    assert params["sigma_range"] == small.scenario.sensor.sigma_range_m
    assert params["sigma_bearing"] == small.scenario.sensor.sigma_bearing_rad
    truth = read_log(paths["truth"])
    lms = [r for r in truth if isinstance(r, Landmark)]
    tr = [r for r in truth if isinstance(r, Truth)]
    assert len(lms) == len(small.world.landmarks) and len(tr) == 301
    assert tr[0].t == 0.0 and tr[-1].t == pytest.approx(30.0)


def test_with_ids_writes_true_ids_and_false_alarms_stay_without(tmp_path):
    sc = load_scenario("small-loop", overrides={"sensor.false_alarms_per_scan": 1.0,
                                                "duration_s": 5.0})
    run = simulate(sc)
    assert np.any(run.obs_true_ids < 0)
    obs = [r for r in read_log(write_simulation(tmp_path, run, with_ids=True)["log"])
           if isinstance(r, Obs)]
    got = np.array([-1 if r.id is None else r.id for r in obs])
    np.testing.assert_array_equal(got, run.obs_true_ids)


def test_odometry_is_consistent_with_its_covariance(small):
    """Measured increment minus the true relative pose: NEES ~ chi2(3), mean 3."""
    odoms = [r for r in small.records if isinstance(r, Odom)]
    nees = []
    for k, od in enumerate(odoms):
        true = relative(small.poses[k], small.poses[k + 1])
        e = od.delta - true
        e[2] = wrap_angle(e[2])
        nees.append(e @ np.linalg.solve(od.cov, e))
    assert 2.5 < np.mean(nees) < 3.5


def test_observations_are_consistent_with_the_truth(small):
    """z - h(true pose, true landmark): normalised error ~ chi2(2), mean 2."""
    s = small.scenario.sensor
    lm = dict(zip(small.world.landmark_ids.tolist(), small.world.landmarks))
    t_index = {round(t, 9): k for k, t in enumerate(small.times)}
    obs = [r for r in small.records if isinstance(r, Obs)]
    assert len(obs) == len(small.obs_true_ids) > 100
    d2 = []
    for r, lid in zip(obs, small.obs_true_ids):
        pose = small.poses[t_index[round(r.t, 9)]]
        zhat = h(pose, lm[int(lid)])
        e = np.array([r.range - zhat[0], wrap_angle(r.bearing - zhat[1])])
        d2.append((e[0] / s.sigma_range_m) ** 2 + (e[1] / s.sigma_bearing_rad) ** 2)
        assert r.range <= s.max_range_m + 5 * s.sigma_range_m
    assert 1.7 < np.mean(d2) < 2.3


def test_constant_control_drives_the_thesis_circle(small):
    c = small.scenario.controller
    radius = c.v_mps / c.omega_radps
    centre = np.array([0.0, radius])  # start at the origin heading +x, turning left
    r = np.hypot(*(small.poses[:, :2] - centre).T)
    np.testing.assert_allclose(r, radius, atol=1e-6)
    assert small.summary()["path_length_m"] == pytest.approx(c.v_mps * 30.0, rel=1e-4)


def test_waypoints_controller_reaches_the_end_and_stops(tmp_path):
    sc = validate_scenario({
        "duration_s": 120.0, "world": {"kind": "explicit", "landmarks": [[2.0, 2.0]]},
        "sensor": {"preset": "range_bearing"},
        "controller": {"kind": "waypoints", "points": [[3.0, 0.0], [3.0, 3.0]],
                       "speed_mps": 0.5}})
    run = simulate(sc)
    assert run.stopped_early and run.n_odom < sc.n_steps
    assert np.hypot(*(run.poses[-1, :2] - [3.0, 3.0])) < 0.2
    assert run.truth[-1].t == run.times[-1]


def test_waypoint_laps_revisit_the_start():
    sc = validate_scenario({
        "duration_s": 200.0, "world": {"kind": "explicit", "landmarks": [[1.0, 1.0]]},
        "sensor": {"preset": "range_bearing"},
        "controller": {"kind": "waypoints", "points": [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0],
                                                         [0.0, 4.0]], "laps": 2, "speed_mps": 0.6}})
    run = simulate(sc)
    near_start = np.hypot(*run.poses[:, :2].T) < 0.5
    # leaves the start, comes back (lap 1), leaves again, ends near it (lap 2)
    changes = np.count_nonzero(np.diff(near_start.astype(int)) != 0)
    assert changes >= 3 and near_start[-1]


def test_collision_is_detected_and_start_in_an_obstacle_is_refused():
    base = {"duration_s": 10.0, "sensor": {"preset": "range_bearing"},
            "world": {"kind": "explicit", "landmarks": [[3.0, 0.0]], "landmark_radii": [0.5]},
            "controller": {"kind": "constant", "v_mps": 0.5, "omega_radps": 0.0}}
    run = simulate(validate_scenario(base))
    assert run.collided
    # contact when the robot's disc (0.2625) meets the 0.5 m pole: x = 3 - 0.7625
    assert run.first_collision_t == pytest.approx((3.0 - 0.7625) / 0.5, abs=0.11)
    with pytest.raises(ConfigError, match="start_pose"):
        simulate(validate_scenario({**base, "start_pose": [3.1, 0.0, 0.0]}))
    with pytest.raises(ConfigError, match="goal.*outside"):
        simulate(validate_scenario({**base, "goal": [100.0, 0.0]}))


def test_simulator_step_api_and_external_controller():
    sc = load_scenario("small-loop")
    world = build_scenario_world(sc)
    sim = Simulator(world, sc.robot, sc.sensor, 0.1, np.zeros(3), np.random.default_rng(0))
    st = sim.step((0.3, 0.0))
    assert st.t == pytest.approx(0.1) and st.odom.t == st.t
    assert st.truth.x == pytest.approx(0.03) and not sim.collided
    assert len(st.obs) == len(st.obs_true_ids) and all(o.id is None for o in st.obs)
    assert sim.pose[0] == pytest.approx(0.03)
    run = simulate(sc, controller=ConstantController(0.2, 0.0))
    assert np.allclose(run.poses[:, 1], 0.0) and run.poses[-1, 0] == pytest.approx(6.0)


def test_progress_callback_reaches_the_end():
    seen = []
    simulate(load_scenario("small-loop", overrides={"duration_s": 5.0}),
             progress=lambda k, n: seen.append((k, n)))
    assert seen and seen[-1] == (50, 50)
    assert [k for k, _ in seen] == sorted(k for k, _ in seen)


def test_laser_scenario_records_scans_and_features(tmp_path):
    sc = load_scenario("laser-loop", overrides={"duration_s": 4.0})
    run = simulate(sc)
    assert len(run.scans) == run.n_odom + 1
    assert run.scans[0].angles.shape == (sc.sensor.n_beams,)
    assert run.n_obs > 0 and np.mean(run.obs_true_ids >= 0) > 0.9
    paths = write_simulation(tmp_path, run)
    with np.load(paths["scans"]) as z:
        assert z["ranges"].shape == (len(run.scans), sc.sensor.n_beams)
        np.testing.assert_array_equal(z["t"], [s.t for s in run.scans])
    again = tmp_path / "again"
    write_simulation(again, simulate(sc))
    assert (again / "scans.npz").read_bytes() == paths["scans"].read_bytes()


@pytest.mark.parametrize("name", ["thesis-80", "default-mission", "random-30", "three-walls",
                                  "u-trap", "l-shape", "u-shape", "laser-loop"])
def test_every_kind_of_bundled_scenario_is_deterministic(name, tmp_path):
    from slamnav.io.eventlog import format_log
    sc = load_scenario(name, overrides={"duration_s": 1.0})
    a, b = simulate(sc, seed=11), simulate(sc, seed=11)
    assert format_log(a.records) == format_log(b.records)
    assert format_log(a.truth) == format_log(b.truth)
    assert not a.collided  # the start is clear of every obstacle
