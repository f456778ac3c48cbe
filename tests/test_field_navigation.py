"""Fixed-map field runs: truthful termination, escapes, gains, the `field` command."""

import json

import numpy as np
import pytest

from slamnav.cli.main import main
from slamnav.config.field import FieldSettings
from slamnav.io.mapfile import write_map_csv
from slamnav.planning.potential_field import ProgressMonitor, run_field


def u_trap(x_base=6.0, depth=2.0, half_width=1.5, spacing=0.5):
    """Posts forming a U that opens toward -x (toward a robot coming from the left)."""
    pts = [(x_base, y) for y in np.arange(-half_width, half_width + 1e-9, spacing)]
    for x in np.arange(x_base - depth, x_base, spacing):
        pts += [(x, half_width), (x, -half_width)]
    return np.array(pts)


START, GOAL = np.array([0.0, 0.0]), np.array([10.0, 0.0])


def test_u_trap_ends_local_minimum_without_escape():
    run = run_field(u_trap(), START, GOAL, FieldSettings())
    assert run.status == "local_minimum"
    assert run.goal_error_m > 4.0          # stuck in the U, far from the goal
    assert run.min_clearance_m > 0
    assert run.stuck_events and run.escapes == 0


@pytest.mark.parametrize("depth,half_width,sy", [(2.0, 1.5, 0.0), (4.0, 2.5, 0.0),
                                                 (1.5, 1.0, 0.3), (4.0, 1.0, 0.0)])
def test_u_trap_is_escaped_with_auto(depth, half_width, sy):
    obs = u_trap(depth=depth, half_width=half_width)
    none = run_field(obs, START + [0, sy], GOAL, FieldSettings())
    auto = run_field(obs, START + [0, sy], GOAL, FieldSettings(escape="auto"))
    assert none.status == "local_minimum"
    assert auto.status == "reached"
    assert auto.goal_error_m <= FieldSettings().goal_tolerance_m
    assert auto.escapes >= 1
    assert auto.min_clearance_m > 0


@pytest.mark.parametrize("depth,half_width", [(2.0, 1.5), (4.0, 2.5), (4.0, 1.0)])
def test_u_trap_is_escaped_with_virtual_obstacles(depth, half_width):
    run = run_field(u_trap(depth=depth, half_width=half_width), START, GOAL,
                    FieldSettings(escape="virtual_obstacle"))
    assert run.status == "reached" and run.min_clearance_m > 0
    assert run.escapes >= 1 and len(run.virtual_obstacles) == run.escapes


def test_auto_falls_back_to_virtual_obstacles_without_a_route(monkeypatch):
    import slamnav.planning as planning
    real = planning.plan_route

    def no_route(*a, **k):
        res = real(*a, **k)
        return res.__class__(**{**res.__dict__, "status": "no_path"}) \
            if hasattr(res, "__dict__") else res._replace(status="no_path")

    monkeypatch.setattr(planning, "plan_route", no_route)
    run = run_field(u_trap(), START, GOAL, FieldSettings(escape="auto"))
    assert run.status == "reached"
    assert len(run.virtual_obstacles) >= 1
    assert run.escapes > len(run.virtual_obstacles)  # the planner was asked first


@pytest.mark.parametrize("eta", [5.0, 10.0, 20.0, 40.0])
@pytest.mark.parametrize("xi", [1.0, 2.0, 10.0, 15.0])
def test_open_field_is_reached_over_a_range_of_gains(eta, xi):
    rng = np.random.default_rng(7)
    # a sparse field of posts off the straight line
    obs = np.column_stack([rng.uniform(2, 8, 12), rng.choice([-1, 1], 12) *
                           rng.uniform(1.2, 3.0, 12)])
    run = run_field(obs, START, GOAL, FieldSettings(eta=eta, xi=xi))
    assert run.status == "reached", run.summary()
    assert run.goal_error_m <= 0.2
    assert run.min_clearance_m > 0
    assert 10.0 - 0.2 <= run.length_m < 14.0


def test_reached_only_at_the_goal_on_random_maps():
    rng = np.random.default_rng(11)
    s = FieldSettings(max_steps=1500)
    statuses = set()
    for _ in range(12):
        obs = rng.uniform(1, 9, size=(25, 2)) - [0, 5]
        obs = obs[np.hypot(*(obs - START).T) > 0.8]
        obs = obs[np.hypot(*(obs - GOAL).T) > 0.8]
        run = run_field(obs, START, GOAL, s)
        statuses.add(run.status)
        if run.status == "reached":
            assert run.goal_error_m <= s.goal_tolerance_m
        else:
            assert run.goal_error_m > s.goal_tolerance_m
    assert "reached" in statuses


def test_collision_is_checked_against_the_true_world():
    # the map misses a post that is really there on the straight line
    true_obs = np.array([[5.0, 0.0]])
    run = run_field(np.zeros((0, 2)), START, GOAL, FieldSettings(),
                    true_obstacles=true_obs, true_radii=np.array([0.2]))
    assert run.status == "collision"
    assert run.min_clearance_m < 0
    assert run.poses[-1, 0] < 5.0


def test_timeout():
    run = run_field(np.zeros((0, 2)), START, GOAL, FieldSettings(max_steps=20))
    assert run.status == "timeout" and run.steps == 20


def test_progress_monitor_detects_stagnation_and_oscillation():
    s = FieldSettings(stall_window_s=2.0, stall_radius_m=0.1, progress_window_s=10.0,
                      progress_m=0.2)
    m = ProgressMonitor(s, np.array([10.0, 0.0]))
    out = [m.update(0.1 * k, (0.0, 0.0)) for k in range(25)]
    assert out[:20] == [None] * 20 and out[-1] == "stall"
    m = ProgressMonitor(s, np.array([10.0, 0.0]))
    # a wide oscillation that never gets closer: caught by the progress test
    res = [m.update(0.1 * k, (0.5 * np.sin(0.3 * k), 0.0)) for k in range(150)]
    assert "no_progress" in res and "stall" not in res
    m = ProgressMonitor(s, np.array([10.0, 0.0]))
    res = [m.update(0.1 * k, (0.04 * k, 0.0)) for k in range(250)]
    assert set(res) == {None}  # steady progress is never stuck


def test_random_walk_is_reproducible_and_bounded_by_its_tries():
    s = FieldSettings(escape="random_walk", escape_max_tries=3, max_steps=3000)
    a = run_field(u_trap(), START, GOAL, s, rng=np.random.default_rng(5))
    b = run_field(u_trap(), START, GOAL, s, rng=np.random.default_rng(5))
    np.testing.assert_array_equal(a.poses, b.poses)
    assert a.escapes <= 3
    if a.status != "reached":
        assert a.goal_error_m > s.goal_tolerance_m


def test_plan_escape_hands_over_to_the_dp_planner():
    planning = pytest.importorskip("slamnav.planning")
    if not hasattr(planning, "plan_route"):
        pytest.skip("plan_route not available yet")
    run = run_field(u_trap(), START, GOAL, FieldSettings(escape="plan"))
    assert run.status == "reached"
    assert run.escapes >= 1


def test_field_command_writes_path_summary_and_figure(tmp_path):
    obs = u_trap()
    mp = tmp_path / "u.csv"
    write_map_csv(mp, np.arange(len(obs)), obs, np.zeros((len(obs), 2, 2)))
    out = tmp_path / "out"
    rc = main(["field", str(mp), "--start", "0,0", "--goal", "10,0", "--eta", "20",
               "--xi", "2", "--rho0", "1", "--robot-radius", "0.3", "--escape", "auto",
               "--grid-cells", "120", "--out", str(out)])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "reached"
    assert {"path_length_m", "min_clearance_m", "steps"} <= set(s)
    lines = (out / "path.csv").read_text().splitlines()
    assert lines[0] == "x,y" and len(lines) == s["steps"] + 2
    assert (out / "field.png").stat().st_size > 10_000
    with np.load(out / "field.npz") as z:
        assert z["U"].shape == (len(z["ys"]), len(z["xs"]))
    # same inputs, same bytes
    out2 = tmp_path / "out2"
    main(["field", str(mp), "--start", "0,0", "--goal", "10,0", "--escape", "auto",
          "--grid-cells", "120", "--out", str(out2)])
    for name in ("path.csv", "field.npz", "field.png"):
        assert (out / name).read_bytes() == (out2 / name).read_bytes(), name


@pytest.mark.parametrize("args,needle", [
    (["--start", "0,x", "--goal", "1,1"], "--start"),
    (["--start", "0,0", "--goal", "1"], "--goal"),
    (["--start", "0,0", "--goal", "1,1", "--rho0", "0"], "rho0_m"),
])
def test_field_command_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, needle):
    mp = tmp_path / "m.csv"
    write_map_csv(mp, [1], [[3.0, 3.0]], [np.zeros((2, 2))])
    rc = main(["field", str(mp), *args, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and needle in err[0]


def test_field_command_bad_map_names_file_and_line(tmp_path, capsys):
    mp = tmp_path / "m.csv"
    mp.write_text("id,x,y,var_x,cov_xy,var_y\n1,0,0,0,0,0\n2,nan,1,0,0,0\n")
    rc = main(["field", str(mp), "--start", "5,5", "--goal", "9,9", "--out",
               str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "m.csv:3" in err
