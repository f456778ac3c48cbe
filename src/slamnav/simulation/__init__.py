"""The simulated world loop (layer 3).

:class:`Simulator` steps a robot through a world with a fixed time step;
:func:`simulate` runs a whole scenario open loop and returns a :class:`SimRun`
(event-log records, ground truth kept apart, true association per observation).
:func:`write_simulation` writes ``log.txt``, ``truth.txt`` and ``scenario.toml``.
"""

from .controllers import (ConstantController, Controller, StandStill, WaypointController,
                          make_controller)
from .output import write_simulation
from .run import SimRun, build_scenario_world, log_params, scenario_rngs, simulate
from .simulator import Scan, Simulator, Step, sensor_offset

__all__ = ["ConstantController", "Controller", "Scan", "SimRun", "Simulator", "StandStill",
           "Step", "WaypointController", "build_scenario_world", "log_params",
           "make_controller", "scenario_rngs", "sensor_offset", "simulate",
           "write_simulation"]
