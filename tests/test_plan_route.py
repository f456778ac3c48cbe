"""plan_route: truthful status, routes outside the dead zones, near any-angle optimal."""

import math

import numpy as np
import pytest

from slamnav.config.planner import PlannerSettings
from slamnav.planning import any_angle_reference, plan_route


def _min_clearance(path, centers, radii, step=0.005):
    """Smallest (distance to a disc centre - its radius) along a polyline, sampled."""
    pts = [path[0]]
    for p, q in zip(path[:-1], path[1:]):
        n = max(int(np.hypot(*(q - p)) / step), 1)
        pts.append(p + np.linspace(0, 1, n + 1)[1:, None] * (q - p))
    pts = np.vstack(pts)
    if len(centers) == 0:
        return np.inf
    d = np.hypot(*(pts[:, None, :] - centers[None]).transpose(2, 0, 1)) - radii[None]
    return d.min()


def _random_map(rng, n, size=10.0):
    return rng.uniform(1.0, size - 1.0, (n, 2))


@pytest.mark.parametrize("seed", range(4))
def test_route_within_two_percent_of_any_angle_shortest_path_and_outside_dead_zones(seed):
    rng = np.random.default_rng(seed)
    M = _random_map(rng, 15)
    s = PlannerSettings(resolution_m=0.05, robot_radius_m=0.25, margin_m=0.05,
                        obstacle_radius_m=0.1, padding_m=1.0)
    start, goal = np.array([0.0, 0.0]), np.array([10.0, 10.0])
    r = plan_route(M, None, start, goal, s)
    ref, _ = any_angle_reference(M, r.grid.radii, start, goal, sides=32)
    if not math.isfinite(ref):
        assert r.status == "no_path"
        return
    assert r.status == "reached"
    assert np.allclose(r.path[0], start) and np.allclose(r.path[-1], goal)
    # not shorter than the true optimum (the reference is within 1/cos(pi/32) above it)
    lower = ref * math.cos(math.pi / 32)  # a lower bound of the true shortest length
    assert lower - 1e-9 <= r.length_m <= 1.02 * lower
    assert r.length_m <= r.raw_length_m + 1e-12
    assert _min_clearance(r.path, M, r.grid.radii) >= -1e-9
    assert _min_clearance(r.raw_path, M, r.grid.radii) >= -1e-9


def test_unreachable_goal_gives_no_path_and_no_route():
    ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    ring = 2.0 * np.stack([np.cos(ang), np.sin(ang)], axis=1)  # goal enclosed by posts
    s = PlannerSettings(resolution_m=0.05, robot_radius_m=0.3, margin_m=0.05)
    r = plan_route(ring, None, np.array([-4.0, 0.0]), np.array([0.0, 0.0]), s)
    assert r.status == "no_path" and r.reason == "unreachable"
    assert len(r.path) == 0 and math.isinf(r.length_m)
    assert r.summary()["length_m"] is None
    for m in ("grid", "stagewise"):
        rr = plan_route(ring, None, np.array([-4.0, 0.0]), np.array([0.0, 0.0]),
                        s.model_copy(update={"method": m}))
        assert rr.status == "no_path" and rr.reason == "unreachable"


def test_uncertainty_widens_dead_zones_and_the_route_keeps_away():
    M = np.array([[5.0, 0.3]])
    covs = np.array([np.eye(2) * 0.25])  # sigma 0.5 m
    start, goal = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    s = PlannerSettings(resolution_m=0.05, robot_radius_m=0.3, margin_m=0.0)
    r0 = plan_route(M, covs, start, goal, s)
    r2 = plan_route(M, covs, start, goal, s.model_copy(update={"sigma_k": 2.0}))
    assert r0.grid.radii[0] == pytest.approx(0.3) and r2.grid.radii[0] == pytest.approx(1.3)
    assert _min_clearance(r2.path, M, np.array([1.3])) >= -1e-9
    assert r2.length_m > r0.length_m


def test_start_inside_the_margin_escapes_but_inside_the_obstacle_is_refused():
    M = np.array([[0.0, 0.0]])
    s = PlannerSettings(resolution_m=0.05, robot_radius_m=0.3, margin_m=0.3,
                        endpoint_escape_m=0.5)
    r = plan_route(M, None, np.array([0.45, 0.0]), np.array([5.0, 0.0]), s)
    assert r.status == "reached" and np.allclose(r.path[0], [0.45, 0.0])
    # the escape step leaves the dead zone outward, never crossing the obstacle core
    assert _min_clearance(r.path, M, np.array([0.3])) >= -1e-9
    r = plan_route(M, None, np.array([0.2, 0.0]), np.array([5.0, 0.0]), s)
    assert r.status == "no_path" and r.reason == "start_in_obstacle"
    r = plan_route(M, None, np.array([0.45, 0.0]), np.array([5.0, 0.0]),
                   s.model_copy(update={"endpoint_escape_m": 0.0}))
    assert r.status == "no_path" and r.reason == "start_in_dead_zone"


def test_unknown_space_blocked_keeps_the_route_where_the_robot_looked():
    seen = np.stack([np.linspace(0, 10, 50), np.zeros(50)], axis=1)
    M = np.array([[5.0, 0.0]])  # a landmark right on the straight line
    s = PlannerSettings(resolution_m=0.05, robot_radius_m=0.3, margin_m=0.1,
                        seen_radius_m=0.35, unknown_space="blocked")
    r = plan_route(M, None, np.array([0.0, 0.0]), np.array([10.0, 0.0]), s, seen=seen)
    assert r.status == "no_path"  # the seen band (0.35 m) lies inside the dead disc (0.4 m)
    r = plan_route(M, None, np.array([0.0, 0.0]), np.array([10.0, 0.0]),
                   s.model_copy(update={"seen_radius_m": 2.0}), seen=seen)
    assert r.status == "reached"
    assert np.abs(r.path[:, 1]).max() <= 2.0


def test_same_input_same_route_and_16_connectivity_is_no_longer():
    rng = np.random.default_rng(11)
    M = _random_map(rng, 12)
    s = PlannerSettings(resolution_m=0.1, robot_radius_m=0.25, smoothing=False)
    a = plan_route(M, None, np.zeros(2), np.array([10.0, 10.0]), s)
    b = plan_route(M, None, np.zeros(2), np.array([10.0, 10.0]), s)
    c = plan_route(M, None, np.zeros(2), np.array([10.0, 10.0]),
                   s.model_copy(update={"connectivity": 16}))
    assert np.array_equal(a.path, b.path)
    assert c.raw_length_m <= a.raw_length_m + 1e-9


def test_any_angle_reference_on_one_disc_matches_the_tangent_arc_formula():
    r, d = 1.0, 3.0
    L, _ = any_angle_reference(np.zeros((1, 2)), np.array([r]), np.array([-d, 0.0]),
                               np.array([d, 0.0]), sides=256)
    t = math.sqrt(d * d - r * r)
    exact = 2 * t + r * (math.pi - 2 * math.acos(r / d))
    assert exact <= L <= exact / math.cos(math.pi / 256) + 1e-9


from hypothesis import given, settings as hsettings, strategies as st  # noqa: E402


@hsettings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 25), conn=st.sampled_from([8, 16]),
       method=st.sampled_from(["grid", "stagewise"]), sigma_k=st.sampled_from([0.0, 2.0]),
       link=st.sampled_from([0.0, 1.2]))
def test_property_a_reached_route_never_enters_a_dead_zone(seed, n, conn, method, sigma_k,
                                                           link):
    rng = np.random.default_rng(seed)
    M = rng.uniform(0, 6, (n, 2))
    covs = np.array([np.eye(2) * v for v in rng.uniform(0, 0.01, n)]).reshape(n, 2, 2)
    s = PlannerSettings(resolution_m=0.1, robot_radius_m=0.2, margin_m=0.05, sigma_k=sigma_k,
                        connectivity=conn, method=method, stage_fan=2, link_distance_m=link,
                        endpoint_escape_m=0.0)
    start, goal = rng.uniform(-1, 7, 2), rng.uniform(-1, 7, 2)
    r = plan_route(M, covs, start, goal, s)
    if r.status == "no_path":
        assert len(r.path) == 0 and r.reason
        return
    for path in (r.path, r.raw_path):
        assert np.allclose(path[0], start) and np.allclose(path[-1], goal)
        assert _min_clearance(path, M, r.grid.radii, step=0.01) >= -1e-9
    assert r.length_m <= r.raw_length_m + 1e-9
    assert r.length_m >= np.hypot(*(goal - start)) - 1e-9
