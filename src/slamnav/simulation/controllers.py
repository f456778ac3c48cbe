"""Open-loop controllers of the simulator: a command (v, omega) per step.

A controller is any object with ``command(t, pose) -> (v, omega) or None``; ``None``
ends the run (the path is done). The waypoint controller steers on the TRUE pose: it
stands for a perfect driver producing data, not for navigation (a navigator that uses
only the estimate plugs into :class:`~slamnav.simulation.Simulator` directly).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from ..config.controller import ConstantControl, NoControl, WaypointControl
from ..config.planner import FollowSettings
from ..config.robot import RobotSettings
from ..planning.follow import PurePursuit


class Controller(Protocol):
    """Gives the command of the next step."""

    def command(self, t: float, pose: np.ndarray) -> tuple[float, float] | None:
        """(v m/s, omega rad/s) at time ``t`` s for the true ``pose`` (3,); None = stop."""


class ConstantController:
    """The same (v, omega) every step (the thesis' "constant control")."""

    def __init__(self, v_mps: float, omega_radps: float):
        self.cmd = (float(v_mps), float(omega_radps))

    def command(self, t, pose):
        return self.cmd


class StandStill:
    """v = omega = 0 (``controller.kind = "none"``)."""

    def command(self, t, pose):
        return (0.0, 0.0)


class WaypointController:
    """Pure pursuit through waypoints (optionally for ``laps`` closed laps).

    Parameters
    ----------
    settings : WaypointControl
    robot : RobotSettings
        Its turn-rate limit caps the follower's; a car gets no turning on the spot.
    start : ndarray, shape (2,)
        Start position, metres: the path begins there.
    """

    def __init__(self, settings: WaypointControl, robot: RobotSettings, start):
        pts = np.asarray(settings.points, float).reshape(-1, 2)
        if settings.laps > 0:
            lap = np.vstack([pts, pts[:1]])
            pts = np.vstack([lap] * settings.laps)
        path = np.vstack([np.asarray(start, float).reshape(1, 2), pts])
        keep = np.concatenate([[True], np.any(np.diff(path, axis=0) != 0, axis=1)])
        self.path = path[keep]  # no zero-length segments
        w_max = settings.max_omega_radps or robot.max_omega_radps
        follow = FollowSettings(
            lookahead_m=settings.lookahead_m, speed_mps=settings.speed_mps,
            max_omega_radps=min(w_max, robot.max_omega_radps),
            goal_tolerance_m=settings.goal_tolerance_m,
            turn_in_place_rad=math.pi if robot.kind == "bicycle" else math.pi / 2)
        self.pursuit = PurePursuit(follow)
        self.stop_at_end = settings.stop_at_end
        self.done = False

    def command(self, t, pose):
        if self.done:
            return None if self.stop_at_end else (0.0, 0.0)
        v, w, done = self.pursuit.command(np.asarray(pose, float), self.path)
        if done:
            self.done = True
            return None if self.stop_at_end else (0.0, 0.0)
        return (v, w)


def make_controller(settings, robot: RobotSettings, start_pose) -> Controller:
    """The controller described by ``settings`` (a ``ControllerSettings`` member)."""
    if isinstance(settings, ConstantControl):
        return ConstantController(settings.v_mps, settings.omega_radps)
    if isinstance(settings, WaypointControl):
        return WaypointController(settings, robot, np.asarray(start_pose, float)[:2])
    if isinstance(settings, NoControl):
        return StandStill()
    raise TypeError(f"not a controller setting: {type(settings).__name__}")


__all__ = ["Controller", "ConstantController", "StandStill", "WaypointController",
           "make_controller"]
