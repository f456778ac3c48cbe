"""The mission plans its way home on its own run's laser grid (`[mission] home_map`)."""

import json

import numpy as np
import pytest

from slamnav.cli.main import main

SCENARIO = """
description = "laser mission in a walled room with poles, home on the run's own grid"
seed = 0
duration_s = 200.0
dt_s = 0.2
start_pose = [0.0, 0.0, 0.0]
goal = [9.0, -0.5]

[world]
kind = "explicit"
landmarks = [[1.5, 1.0], [4.0, 3.8], [6.5, 1.2], [9.0, 5.6], [2.5, 5.4], [7.5, 5.6],
             [10.8, 0.2], [-0.8, 3.0], [4.5, 0.6]]
landmark_radii = [0.12, 0.1, 0.15, 0.12, 0.1, 0.12, 0.1, 0.12, 0.15]
segments = [[-2.0, -2.0, 12.0, -2.0], [12.0, -2.0, 12.0, 7.0], [12.0, 7.0, -2.0, 7.0],
            [-2.0, 7.0, -2.0, -2.0]]
posts = false

[robot]
preset = "b21r"

[sensor]
kind = "laser"
range_mode_m = 8
sigma_range_m = 0.01
offset_x_m = 0.15

[controller]
kind = "none"

[field]
robot_radius_m = 0.2625
obstacle_radius_m = 0.15
escape = "auto"

[planner]
robot_radius_m = 0.2625
obstacle_radius_m = 0.15
resolution_m = 0.1

[mission]
home_map = "grid"
dead_reckoning = false
animation = false
"""


@pytest.fixture(scope="module")
def room(tmp_path_factory):
    """(scenario file, result folder with the report) of the room mission, run once."""
    d = tmp_path_factory.mktemp("room")
    sc_path = d / "room.toml"
    sc_path.write_text(SCENARIO)
    out = d / "m"
    assert main(["mission", str(sc_path), "--out", str(out), "-q"]) == 0
    return sc_path, out


@pytest.mark.slow
def test_mission_goes_home_on_its_own_grid(room):
    from slamnav.metrics.occupancy import route_clearance
    from slamnav.simulation.run import build_scenario_world
    from slamnav.config.scenario import load_scenario

    sc_path, out = room
    s = json.loads((out / "summary.json").read_text())
    assert s["state"] == "done" and s["collisions"] == 0 and s["returned_home"]
    route = np.loadtxt(out / "route_home.csv", delimiter=",", skiprows=1, ndmin=2)
    world = build_scenario_world(load_scenario(sc_path))
    assert route_clearance(route, world) >= 0.2625
    # the dead zones came from the grid: occupied cells along the walls (no landmark
    # map holds the walls), so cells next to the wall at y = -2 are dead
    z = np.load(out / "plan.npz")
    xs, ys, dead = z["xs"], z["ys"], z["dead"]
    row = int(np.argmin(np.abs(ys - (-1.85))))
    cols = (xs > 1.0) & (xs < 9.0)
    assert dead[row, cols].mean() > 0.9


@pytest.mark.slow
def test_mission_writes_the_grid_it_planned_home_on(room, tmp_path):
    from slamnav.io.occmap import read_map_yaml
    from slamnav.mapping.occupancy import logodds
    from slamnav.viz.viewer import build_payload, load_run

    _, out = room
    s = json.loads((out / "summary.json").read_text())
    assert {"map.yaml", "map.pgm", "grid.npz"} <= set(s["files"])
    m = read_map_yaml(out / "map.yaml")
    assert m.occupied.sum() > 100 and m.free.sum() > 1000 and m.unknown.sum() > 0
    # the ROS pair says what the log-odds say
    z = np.load(out / "grid.npz")
    assert str(z["frame"]) == "estimate" and z["logodds"].shape == m.shape
    np.testing.assert_array_equal(m.occupied, z["logodds"] > logodds(0.65))
    np.testing.assert_array_equal(m.free, z["logodds"] < logodds(0.196))
    # `slamnav plan --grid` on it, from where the mission planned, with the mission's
    # planner settings, finds the mission's route and the same dead cells
    p = s["plans"][-1]
    plan = tmp_path / "p"
    assert main(["plan", "--grid", str(out / "map.yaml"), "--config", str(out / "scenario.toml"),
                 "--start", ",".join(map(repr, p["start"])),
                 "--goal", ",".join(map(repr, p["goal"])), "--unknown", "free",
                 "--no-figures", "--out", str(plan)]) == 0
    assert (plan / "path.csv").read_bytes() == (out / "route_home.csv").read_bytes()
    a, b = np.load(plan / "plan.npz"), np.load(out / "plan.npz")
    np.testing.assert_array_equal(a["dead"], b["dead"])
    np.testing.assert_array_equal(a["value"], b["value"])
    # the report lists it and the viewer draws it
    assert "[map.yaml](map.yaml)" in (out / "index.md").read_text()
    run = load_run(out, rays=False)
    assert "map.yaml" in run.files_used
    g = build_payload(run)["grids"]["occupancy"]
    assert (g["w"], g["h"]) == (m.shape[1], m.shape[0]) and g["kind"] == "occupancy"
    assert (g["x0"], g["dx"]) == (round(m.origin[0], 3), m.resolution)


def test_home_map_grid_needs_a_laser(tmp_path, capsys):
    rc = main(["mission", "small-mission", "--out", str(tmp_path / "m"), "--no-report",
               "--set", 'mission.home_map="grid"', "-q"])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "needs a laser sensor" in err[0]
