"""Named robots and sensors: the thesis' B21r and SICK LMS 200, the Victoria Park car.

The preset values live with their settings classes (:mod:`slamnav.config.robot`,
:mod:`slamnav.config.sensor`) so that a settings file can say ``preset = "b21r"``;
this module gathers them and looks them up by name.
"""

from __future__ import annotations

import difflib

from ..config.robot import ROBOT_PRESETS, RobotSettings
from ..config.sensor import SENSOR_PRESETS, LaserSettings, RangeBearingSettings
from ..errors import ConfigError

__all__ = ["ROBOT_PRESETS", "SENSOR_PRESETS", "robot_preset", "sensor_preset"]


def _lookup(table: dict, name: str, what: str):
    try:
        return table[name]
    except KeyError:
        close = difflib.get_close_matches(name, list(table), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else f"; known: {', '.join(table)}"
        raise ConfigError(f"unknown {what} preset {name!r}{hint}", key="preset") from None


def robot_preset(name: str) -> RobotSettings:
    """The robot preset ``name`` ("b21r", "victoria_park_car").

    Raises
    ------
    ConfigError
        For an unknown name, with a "did you mean".
    """
    return _lookup(ROBOT_PRESETS, name, "robot")


def sensor_preset(name: str) -> RangeBearingSettings | LaserSettings:
    """The sensor preset ``name`` (see :data:`SENSOR_PRESETS`).

    Raises
    ------
    ConfigError
        For an unknown name, with a "did you mean".
    """
    return _lookup(SENSOR_PRESETS, name, "sensor")
