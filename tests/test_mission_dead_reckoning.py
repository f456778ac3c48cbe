"""Dead reckoning: odometry composition, covariance growth, projected map."""

import numpy as np

from slamnav.geometry import compose, numerical_jacobian
from slamnav.mission.dead_reckoning import DeadReckoner
from slamnav.models.range_bearing import h
from slamnav.types import Odom


def test_pose_is_the_composition_of_the_increments():
    rng = np.random.default_rng(0)
    dr = DeadReckoner([1.0, -2.0, 0.3])
    x = np.array([1.0, -2.0, 0.3])
    for k in range(50):
        d = rng.normal([0.1, 0.0, 0.02], [0.02, 0.01, 0.05])
        dr.predict(Odom(0.1 * (k + 1), d, np.diag([1e-4, 1e-4, 1e-5])))
        x = compose(x, d)
    np.testing.assert_allclose(dr.pose[:2], x[:2], atol=1e-12)
    assert abs(np.angle(np.exp(1j * (dr.pose[2] - x[2])))) < 1e-12


def test_covariance_grows_and_matches_first_order_propagation():
    dr = DeadReckoner([0.0, 0.0, 0.0])
    Pd = np.diag([1e-3, 2e-3, 1e-4])
    d = np.array([0.5, 0.1, 0.2])
    traces = []
    for k in range(5):
        x0, P0 = dr.pose, dr.pose_cov
        dr.predict(Odom(k + 1.0, d, Pd))
        Gx = numerical_jacobian(lambda x: compose(x, d), x0)
        Gd = numerical_jacobian(lambda u: compose(x0, u), d)
        np.testing.assert_allclose(dr.pose_cov, Gx @ P0 @ Gx.T + Gd @ Pd @ Gd.T, atol=1e-8)
        traces.append(np.trace(dr.pose_cov))
    assert np.all(np.diff(traces) > 0)


def test_map_is_projected_from_the_dead_reckoned_pose_without_correction():
    lm = np.array([[3.0, 1.0], [4.0, -2.0], [6.0, 0.5]])
    dr = DeadReckoner([0.0, 0.0, 0.0], merge_m=0.5)
    # the robot believes it is at the origin, but observes from (0.3, 0, 0)
    true_pose = np.array([0.3, 0.0, 0.0])
    z = np.array([h(true_pose, m) for m in lm])
    dr.update(0.0, z)
    dr.update(0.1, z)  # merged into the same points (running mean)
    ids, means, covs = dr.landmarks()
    assert len(ids) == 3
    np.testing.assert_allclose(means, lm - [0.3, 0.0], atol=1e-12)
    assert np.all(covs == 0)
    assert dr.counts["matched"] == 3 and dr.counts["new"] == 3


def test_known_ids_are_kept_apart_and_far_points_start_new_ones():
    dr = DeadReckoner([0.0, 0.0, 0.0], merge_m=0.5)
    z = np.array([[2.0, 0.0], [2.1, 0.0]])
    dr.update(0.0, z, ids=np.array([7, 9]))
    ids, means, _ = dr.landmarks()
    assert ids.tolist() == [7, 9]
    dr.update(0.1, np.array([[5.0, 0.0]]))
    assert len(dr.landmarks()[0]) == 3
