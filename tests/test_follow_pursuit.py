"""Pure-pursuit follower: geometry of the command, forward-only progress, closed loop."""

import math

import numpy as np
import pytest

from slamnav.config.planner import FollowSettings
from slamnav.planning.follow import PurePursuit, path_arclength, pursuit_step


def _drive(pp, path, pose, dt=0.05, steps=4000):
    poses = [pose.copy()]
    for _ in range(steps):
        v, w, done = pp.command(pose, path)
        if done:
            return np.array(poses), True
        # exact unicycle arc
        th = pose[2]
        if abs(w) > 1e-9:
            pose = pose + [v / w * (math.sin(th + w * dt) - math.sin(th)),
                           -v / w * (math.cos(th + w * dt) - math.cos(th)), w * dt]
        else:
            pose = pose + [v * math.cos(th) * dt, v * math.sin(th) * dt, 0.0]
        poses.append(pose.copy())
    return np.array(poses), False


def _dist_to_path(pts, path):
    a, b = path[:-1], path[1:]
    d = b - a
    out = []
    for p in pts:
        t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.einsum("ij,ij->i", d, d), 0, 1)
        out.append(np.min(np.hypot(*(a + t[:, None] * d - p).T)))
    return np.array(out)


def test_straight_ahead_gives_full_speed_and_no_turn():
    v, w, done = PurePursuit(speed_mps=0.4).command(np.zeros(3), np.array([[0, 0], [5, 0.0]]))
    assert v == pytest.approx(0.4) and w == pytest.approx(0.0) and not done


def test_target_on_the_left_turns_left_with_pure_pursuit_curvature():
    s = FollowSettings(lookahead_m=1.0, speed_mps=0.5, max_omega_radps=10.0)
    path = np.array([[0.0, 0.5], [5.0, 0.5]])
    v, w, done, prog = pursuit_step(np.zeros(3), path, 0.0, s)
    # target = point 1 m along the path from the nearest point (0, 0.5): (1, 0.5)
    d = math.hypot(1.0, 0.5)
    assert w > 0 and w == pytest.approx(v * 2 * 0.5 / d**2)


def test_turn_rate_limit_keeps_curvature_by_slowing_down():
    s = FollowSettings(lookahead_m=0.5, speed_mps=1.0, max_omega_radps=0.2)
    v, w, _, _ = pursuit_step(np.zeros(3), np.array([[0, 0], [0.3, 0.4], [0.3, 3.0]]), 0.0, s)
    assert abs(w) == pytest.approx(0.2) and v < 1.0


def test_target_behind_turns_in_place():
    v, w, done = PurePursuit(max_omega_radps=0.7).command(np.array([0, 0, 0.0]),
                                                          np.array([[0, 0], [-3, 0.1]]))
    assert v == 0.0 and abs(w) == pytest.approx(0.7) and not done


def test_follows_a_square_and_stops_at_the_end():
    path = np.array([[0, 0], [3, 0], [3, 3], [0, 3.0]])
    pp = PurePursuit(lookahead_m=0.4, speed_mps=0.3, max_omega_radps=1.5, goal_tolerance_m=0.1)
    poses, done = _drive(pp, path, np.zeros(3))
    assert done
    assert np.hypot(*(poses[-1, :2] - path[-1])) <= 0.1
    assert _dist_to_path(poses[:, :2], path).max() < 0.3
    assert pp.progress_s == pytest.approx(path_arclength(path)[-1], abs=0.2)


def test_hairpin_is_not_cut_short_and_progress_never_decreases():
    # the return leg passes 0.3 m from the start: a naive nearest-point follower jumps to it
    path = np.array([[0, 0], [4, 0], [4, 0.3], [0, 0.3]])
    pp = PurePursuit(lookahead_m=0.25, speed_mps=0.2, max_omega_radps=2.0,
                     goal_tolerance_m=0.08)
    pose = np.zeros(3)
    progs, xs = [], []
    for _ in range(6000):
        v, w, done = pp.command(pose, path)
        progs.append(pp.progress_s)
        if done:
            break
        xs.append(pose[0])
        pose = pose + 0.02 * np.array([v * math.cos(pose[2]), v * math.sin(pose[2]), w])
    assert done
    assert max(xs) > 3.7  # went round the far end
    assert np.all(np.diff(progs) >= -1e-12)


def test_loop_path_is_not_done_at_its_start():
    path = np.array([[0, 0], [2, 0], [2, 2], [0, 2], [0, 0.0]])
    v, w, done = PurePursuit().command(np.zeros(3), path)
    assert not done and v > 0


def test_new_path_restarts_progress_and_single_point_path():
    pp = PurePursuit(lookahead_m=0.3)
    pp.command(np.array([2.0, 0, 0]), np.array([[0, 0], [3, 0.0]]))
    assert pp.progress_s > 1.5
    v, w, done = pp.command(np.array([0.0, 0, 0]), np.array([[1.0, 1.0]]))
    assert pp.progress_s == 0.0 and w > 0 and not done
    assert pp.command(np.array([1.0, 1.0, 0]), np.array([[1.0, 1.0]]))[2]


def test_overrides_are_validated():
    with pytest.raises(Exception):
        PurePursuit(lookahead_m=-1.0)
