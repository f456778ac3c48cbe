"""The simulated world loop: one fixed time step at a time.

Each :meth:`Simulator.step` moves the true robot by a (v, omega) command through
:func:`slamnav.models.motion.step_true` (the one way every drive model moves), reads
the noisy odometry increment with its covariance, then observes from the new pose:
range-bearing measurements directly, or a raw laser scan turned into point features.
The true association of every observation is kept apart (``obs_true_ids``); the
records themselves carry no ids.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..models.motion import step_true
from ..types import Obs, Odom, Truth


@dataclass(frozen=True)
class Scan:
    """A raw laser scan taken at time ``t``.

    Attributes
    ----------
    t : float
        s.
    angles : ndarray, shape (B,)
        Beam angles in the sensor frame, rad.
    ranges : ndarray, shape (B,)
        Measured ranges, m (inf where a beam has no return).
    """
    t: float
    angles: np.ndarray
    ranges: np.ndarray


@dataclass(frozen=True)
class Step:
    """What one simulation step produced.

    Attributes
    ----------
    t : float
        Time after the step, s.
    odom : Odom or None
        Measured odometry increment of the step with its covariance (None for the
        initial observation at t = 0).
    obs : list of Obs
        Observations from the new pose (``id=None``).
    obs_true_ids : ndarray, shape (k,), int
        True landmark id of each observation, -1 for a false alarm.
    truth : Truth
        True pose after the step.
    scan : Scan or None
        The raw scan (laser sensors only).
    collided : bool
        The robot's disc touches an obstacle at the new pose.
    """
    t: float
    odom: Odom | None
    obs: list
    obs_true_ids: np.ndarray
    truth: Truth
    scan: Scan | None = None
    collided: bool = False


def sensor_offset(sensor) -> np.ndarray | None:
    """The sensor pose in the robot frame, shape (3,), or None when at the origin."""
    off = np.array([float(getattr(sensor, "offset_x_m", 0.0) or 0.0),
                    float(getattr(sensor, "offset_y_m", 0.0) or 0.0),
                    float(getattr(sensor, "offset_th_rad", 0.0) or 0.0)])
    return off if np.any(off != 0.0) else None


class Simulator:
    """A robot driving in a world with a sensor, one fixed step at a time.

    Parameters
    ----------
    world : slamnav.world.World
    robot : RobotSettings
    sensor : SensorSettings
        ``kind = "range_bearing"`` or ``"laser"``.
    dt_s : float
        Time step, s.
    start_pose : ndarray, shape (3,)
        True start pose, metres and radians.
    rng : numpy.random.Generator
        The only source of noise (motion and sensing).

    Attributes
    ----------
    pose : ndarray, shape (3,)
        True pose now (a copy).
    t : float
        Time now, s.
    collided : bool
        The robot touched an obstacle at some step so far.
    """

    def __init__(self, world, robot, sensor, dt_s: float, start_pose, rng):
        if not dt_s > 0:
            raise ValueError("dt_s must be > 0")
        self.world = world
        self.robot = robot
        self.sensor = sensor
        self.dt_s = float(dt_s)
        self.rng = rng
        self._pose = np.asarray(start_pose, float).reshape(3).copy()
        self._t = 0.0
        self._k = 0
        self.offset = sensor_offset(sensor)
        self.collided = self._collides(self._pose)

    @property
    def pose(self) -> np.ndarray:
        return self._pose.copy()

    @property
    def t(self) -> float:
        return self._t

    def _collides(self, pose) -> bool:
        c = self.world.clearance(np.asarray(pose[:2], float).reshape(1, 2))
        return bool(np.asarray(c).reshape(-1)[0] < self.robot.radius_m)

    def _sense(self, pose):
        if getattr(self.sensor, "kind", "range_bearing") == "laser":
            from ..models.sensors import observe_laser
            z, ids, angles, ranges, _ = observe_laser(self.rng, pose, self.world, self.sensor)
            return (np.asarray(z, float).reshape(-1, 2), np.asarray(ids, int).reshape(-1),
                    Scan(self._t, np.asarray(angles, float), np.asarray(ranges, float)))
        from ..models.sensors import observe
        z, ids = observe(self.rng, pose, self.world, self.sensor)
        return np.asarray(z, float).reshape(-1, 2), np.asarray(ids, int).reshape(-1), None

    def _observation_step(self, odom) -> Step:
        z, ids, scan = self._sense(self._pose)
        t = self._t
        obs = [Obs(t, r, b) for r, b in z.tolist()]
        p = self._pose
        return Step(self._t, odom, obs, ids, Truth(self._t, float(p[0]), float(p[1]),
                                                   float(p[2])), scan,
                    self._collides(p))

    def observe_now(self) -> Step:
        """Observe from the current pose without moving (the t = 0 scan)."""
        return self._observation_step(None)

    def step(self, cmd) -> Step:
        """Move by ``cmd`` = (v m/s, omega rad/s) for ``dt_s``, then observe.

        Returns
        -------
        Step
        """
        new_pose, delta, cov = step_true(self.rng, self._pose, cmd, self.dt_s, self.robot)
        self._k += 1
        # t = k * dt (no drift of a running sum), to 12 digits so the log reads 0.3,
        # not 0.30000000000000004
        self._t = float(f"{self._k * self.dt_s:.12g}")
        self._pose = np.asarray(new_pose, float).reshape(3)
        odom = Odom(self._t, np.asarray(delta, float).reshape(3),
                    np.asarray(cov, float).reshape(3, 3))
        st = self._observation_step(odom)
        if st.collided:
            self.collided = True
        return st


__all__ = ["Scan", "Simulator", "Step", "sensor_offset"]
