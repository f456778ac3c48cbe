"""Settings of the simulator's open-loop controllers (a discriminated union on ``kind``).

- ``constant``: the same (v, omega) every step, as in the thesis' map-building runs
  (a steady arc: with omega != 0 the robot drives a circle of radius v/omega and
  revisits its landmarks).
- ``waypoints``: pure pursuit through a list of points, optionally for several laps.
- ``none``: no open-loop controller; the robot stands still unless a navigator
  (``slamnav navigate`` / ``mission``) drives it.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field

from .base import Settings


class ConstantControl(Settings):
    """Constant command (v, omega).

    Attributes
    ----------
    v_mps : float
        Forward speed, m/s (negative reverses).
    omega_radps : float
        Turn rate, rad/s, counter-clockwise positive.
    """

    kind: Literal["constant"] = "constant"
    v_mps: float = 0.3
    omega_radps: float = 0.05


class WaypointControl(Settings):
    """Pure pursuit through ``points`` (uses :class:`slamnav.planning.PurePursuit`).

    Attributes
    ----------
    points : list of (x, y)
        Waypoints, metres (at least one).
    speed_mps : float
        Cruise speed, m/s.
    lookahead_m : float
        Pure-pursuit look-ahead distance, metres.
    goal_tolerance_m : float
        The last point counts as reached within this distance, metres.
    max_omega_radps : float, optional
        Turn-rate limit of the follower, rad/s; None = the robot's own limit.
    laps : int
        Drive the closed polygon (back to the first point) this many times; 0 = drive
        the open polyline once.
    stop_at_end : bool
        End the simulation when the path is done (else stand still until
        ``duration_s``).
    """

    kind: Literal["waypoints"] = "waypoints"
    points: list[tuple[float, float]] = Field(min_length=1)
    speed_mps: float = Field(0.3, gt=0)
    lookahead_m: float = Field(0.6, gt=0)
    goal_tolerance_m: float = Field(0.15, gt=0)
    max_omega_radps: float | None = Field(None, gt=0)
    laps: int = Field(0, ge=0, le=1000)
    stop_at_end: bool = True


class NoControl(Settings):
    """No open-loop controller (a navigator supplies the commands)."""

    kind: Literal["none"] = "none"


ControllerSettings = Annotated[Union[ConstantControl, WaypointControl, NoControl],
                               Field(discriminator="kind")]

__all__ = ["ConstantControl", "WaypointControl", "NoControl", "ControllerSettings"]
