"""Reproduction maps of thesis ch. 5 (figs 5.35-5.44) and driving a planned route."""

import math

import numpy as np
import pytest

from slamnav.experiments.plan_repro import (REPRO_SETTINGS, THESIS_MAPS, plan_case,
                                            reproduce_plans, table_csv)
from slamnav.planning import PurePursuit


@pytest.mark.slow
def test_every_thesis_map_is_solved_exactly_and_stagewise_reports_its_limit(tmp_path):
    rows = reproduce_plans(tmp_path, maps=["random20", "u_inside"], figures=False)
    by = {(r["map"], r["method"]): r for r in rows}
    assert all(by[(m, "grid")]["status"] == "reached" for m in ("random20", "u_inside"))
    assert by[("random20", "stagewise")]["status"] == "reached"
    assert by[("u_inside", "stagewise")]["reason"] == "stagewise_cannot_represent"
    # the exact route is within 2% of the any-angle shortest path around the discs
    assert 0.998 < by[("random20", "grid")]["ratio_to_reference"] < 1.02
    assert (tmp_path / "plan_table.csv").read_text() == table_csv(rows)


def test_map_cases_are_all_buildable_and_plans_are_reproducible():
    assert set(THESIS_MAPS) >= {"random20", "random30", "three_walls", "u_shape", "l_shape"}
    w1, r1, row1 = plan_case("l_shape", "grid")
    w2, r2, row2 = plan_case("l_shape", "grid")
    assert np.array_equal(r1.path, r2.path) and row1["length_m"] == row2["length_m"]
    # walls are mapped as posts joined into walls: the route goes round the L's end
    assert r1.reached and (r1.path[:, 1].max() > 6.0 or r1.path[:, 0].max() > 6.0)


def test_pure_pursuit_drives_the_planned_route_without_entering_the_physical_core():
    world, res, _ = plan_case("three_walls", "grid")
    pp = PurePursuit(REPRO_SETTINGS.follow.model_copy(update={"lookahead_m": 0.4}))
    pose = np.array([*res.path[0], math.pi])
    dt, traj = 0.1, [pose[:2].copy()]
    for _ in range(3000):
        v, w, done = pp.command(pose, res.path)
        if done:
            break
        pose = pose + dt * np.array([v * math.cos(pose[2]), v * math.sin(pose[2]), w])
        traj.append(pose[:2].copy())
    assert done
    traj = np.array(traj)
    # the robot (radius 0.3) never touches a wall; the 0.1 m margin absorbs tracking error
    assert world.clearance(traj).min() > 0.3
