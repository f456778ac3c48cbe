"""Khatib's potential: values, analytic gradient vs finite differences, grid, radii."""

import numpy as np
import pytest
from hypothesis import given, settings as hsettings, strategies as st

from slamnav.config.field import FieldSettings
from slamnav.errors import ConfigError
from slamnav.config import load_settings
from slamnav.geometry import numerical_jacobian
from slamnav.planning.potential_field import (effective_radii, field_command, field_grid,
                                              force, gradient, potential)

S = FieldSettings(eta=20.0, xi=2.0, rho0_m=1.0, robot_radius_m=0.3, obstacle_radius_m=0.15)


def test_attractive_is_quadratic_not_conic():
    goal = np.array([3.0, -1.0])
    q = np.array([[3.0 + 2.0, -1.0], [3.0, -1.0 + 4.0]])
    U = potential(q, goal, np.zeros((0, 2)), np.zeros(0), S)
    np.testing.assert_allclose(U, 0.5 * S.xi * np.array([4.0, 16.0]))


def test_repulsive_matches_formula_measured_from_the_robot_boundary():
    obs = np.array([[0.0, 0.0]])
    r = np.array([0.15])
    goal = np.array([0.0, 0.0])
    for d in (0.5, 0.8, 1.2, 1.44, 1.46, 3.0):
        q = np.array([[d, 0.0]])
        rho = d - 0.15 - 0.3
        want = 0.5 * S.xi * d * d
        if rho <= S.rho0_m:
            want += 0.5 * S.eta * (1 / rho - 1 / S.rho0_m) ** 2
        assert potential(q, goal, obs, r, S)[0] == pytest.approx(want, rel=1e-12)


def test_every_obstacle_in_range_counts_not_only_the_nearest():
    goal = np.array([10.0, 0.0])
    q = np.array([[0.0, 0.0]])
    one = np.array([[0.0, 1.0]])
    two = np.array([[0.0, 1.0], [0.0, -1.2]])
    u1 = potential(q, goal, one, 0.15, S)[0]
    u2 = potential(q, goal, two, 0.15, S)[0]
    u_far = potential(q, goal, np.array([[0.0, -1.2]]), 0.15, S)[0]
    u_att = potential(q, goal, np.zeros((0, 2)), np.zeros(0), S)[0]
    assert u2 == pytest.approx(u1 + u_far - u_att)
    assert u_far > u_att


def test_clamp_keeps_the_potential_finite_and_pushes_out():
    obs = np.array([[0.0, 0.0]])
    q = np.array([[0.05, 0.0]])  # deep inside the obstacle
    U = potential(q, np.array([5.0, 0.0]), obs, 0.15, S)
    assert np.isfinite(U).all()
    g = gradient(q, np.array([5.0, 0.0]), obs, np.array([0.15]), S)
    assert g[0, 0] < 0  # force −∇U points away from the centre (+x)


@hsettings(max_examples=60, deadline=None)
@given(qx=st.floats(-3, 3), qy=st.floats(-3, 3), seed=st.integers(0, 2**16))
def test_gradient_matches_finite_differences(qx, qy, seed):
    rng = np.random.default_rng(seed)
    obs = rng.uniform(-3, 3, size=(12, 2))
    radii = rng.uniform(0.0, 0.3, size=12)
    goal = rng.uniform(-3, 3, size=2)
    q = np.array([qx, qy])
    rho = np.hypot(*(q - obs).T) - radii - S.robot_radius_m
    # away from the two kinks of U: the clamp and the edge at rho0 (C1 there, not C2)
    if np.any(rho < 0.05) or np.any(np.abs(rho - S.rho0_m) < 1e-3):
        return
    f = lambda x: potential(x, goal, obs, radii, S)  # noqa: E731
    num = numerical_jacobian(f, q, eps=1e-7)[0]
    ana = gradient(q, goal, obs, radii, S)[0]
    np.testing.assert_allclose(ana, num, rtol=1e-5, atol=1e-5 * (1 + np.abs(num).max()))


def test_force_fast_path_equals_minus_gradient():
    rng = np.random.default_rng(3)
    obs = rng.uniform(-10, 10, size=(1000, 2))
    radii = rng.uniform(0.05, 0.3, size=1000)
    goal = np.array([9.0, 9.0])
    for q in rng.uniform(-10, 10, size=(50, 2)):
        np.testing.assert_allclose(force(q, goal, obs, radii, S),
                                   -gradient(q, goal, obs, radii, S)[0], rtol=1e-10,
                                   atol=1e-9)


def test_field_grid_equals_pointwise_evaluation():
    rng = np.random.default_rng(4)
    obs = rng.uniform(0, 10, size=(40, 2))
    radii = rng.uniform(0.05, 0.3, size=40)
    goal = np.array([8.0, 2.0])
    xs = np.linspace(-1, 11, 61)
    ys = np.linspace(-1, 11, 47)
    U, G = field_grid(xs, ys, goal, obs, radii, S, with_gradient=True)
    X, Y = np.meshgrid(xs, ys)
    q = np.column_stack([X.ravel(), Y.ravel()])
    np.testing.assert_allclose(U.ravel(), potential(q, goal, obs, radii, S), rtol=1e-12)
    np.testing.assert_allclose(G.reshape(-1, 2), gradient(q, goal, obs, radii, S),
                               rtol=1e-9, atol=1e-9)
    assert U.shape == (47, 61)


def test_effective_radii_inflate_by_k_sigma_of_largest_eigenvalue():
    s = FieldSettings(obstacle_radius_m=0.1, sigma_k=2.0)
    covs = np.array([[[0.04, 0.0], [0.0, 0.01]], [[0.0, 0.0], [0.0, 0.0]],
                     [[0.02, 0.01], [0.01, 0.02]]])
    r = effective_radii(3, s, covs)
    np.testing.assert_allclose(r, [0.1 + 2 * 0.2, 0.1, 0.1 + 2 * np.sqrt(0.03)])
    r2 = effective_radii(3, s, covs, radii=np.array([0.5, 0.0, 0.2]))
    np.testing.assert_allclose(r2 - r, [0.4, -0.1, 0.1])
    np.testing.assert_allclose(effective_radii(3, FieldSettings(obstacle_radius_m=0.1),
                                               covs), 0.1)


def test_command_respects_limits_and_turns_toward_the_force():
    s = FieldSettings(max_speed_mps=0.4, max_omega_radps=0.8)
    v, w = field_command(np.array([0, 0, 0.0]), np.array([100.0, 0.0]), s)
    assert v == pytest.approx(0.4) and w == 0.0
    v, w = field_command(np.array([0, 0, 0.0]), np.array([0.0, 100.0]), s)
    assert v == pytest.approx(0.0, abs=1e-12) and w == pytest.approx(0.8)
    v, w = field_command(np.array([0, 0, 0.0]), np.array([-1.0, -0.01]), s)
    assert v == 0.0 and w == pytest.approx(-0.8)  # never drives backwards
    v, w = field_command(np.array([0, 0, 0.0]), np.array([1.0, 0.0]), s,
                         max_speed_mps=0.1, max_omega_radps=0.1)
    assert v == pytest.approx(0.1)
    assert field_command(np.zeros(3), np.zeros(2), s) == (0.0, 0.0)


def test_settings_reject_bad_values_with_the_key():
    with pytest.raises(ConfigError, match="rho0_m"):
        load_settings(FieldSettings, {"rho0_m": -1.0}, source="f.toml")
    with pytest.raises(ConfigError, match="did you mean 'eta'"):
        load_settings(FieldSettings, {"etta": 1.0}, source="f.toml")
    with pytest.raises(ConfigError, match="escape"):
        load_settings(FieldSettings, {"escape": "teleport"})
    assert FieldSettings(escape="auto").escape_resolved == "plan+virtual_obstacle"


def test_compiled_and_numpy_force_agree():
    from slamnav.planning.potential_field import ObstacleSet
    rng = np.random.default_rng(9)
    obs = rng.uniform(-10, 10, size=(500, 2))
    radii = rng.uniform(0.05, 0.3, size=500)
    P = ObstacleSet(obs, radii, S)
    goal = np.array([3.0, -2.0])
    for q in rng.uniform(-10, 10, size=(100, 2)):
        a = P.force(q, goal)                   # numba when installed
        b = P.force(q, goal, compiled=False)   # numpy
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(a, -gradient(q, goal, obs, radii, S)[0], rtol=1e-10,
                                   atol=1e-9)
