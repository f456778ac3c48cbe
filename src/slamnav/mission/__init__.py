"""Missions (layer 4): closed-loop runs over the simulator, EKF-SLAM and the planners.

``navigate``: potential-field navigation to a goal on the map EKF-SLAM is building.
``machine``, ``run``, ``dead_reckoning``: the whole mission (to the goal, plan home,
drive home) and its dead-reckoning baseline.
"""

from .run import MissionRun, run_mission, write_mission_result

__all__ = ["MissionRun", "run_mission", "write_mission_result"]
