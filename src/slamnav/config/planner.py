"""Settings of the dynamic-programming route planner and the path follower (thesis ch. 4)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from .base import Settings


class FollowSettings(Settings):
    """Pure-pursuit path follower.

    Attributes
    ----------
    lookahead_m : float
        Distance ahead along the path of the point the robot steers to, metres.
    speed_mps : float
        Cruise speed, m/s (slowed down over the last ``lookahead_m``).
    max_omega_radps : float
        Turn-rate limit, rad/s; the speed drops to keep the curvature when it binds.
    goal_tolerance_m : float
        Done when the robot is this close to the last point, metres.
    turn_in_place_rad : float
        Turn on the spot (v = 0) when the target point is more than this far off the
        heading, radians; ``pi`` disables it (for car-like robots).
    min_speed_mps : float
        Floor of the slowed-down speed near the end, m/s.
    """

    lookahead_m: float = Field(0.5, gt=0)
    speed_mps: float = Field(0.3, gt=0)
    max_omega_radps: float = Field(1.0, gt=0)
    goal_tolerance_m: float = Field(0.1, gt=0)
    turn_in_place_rad: float = Field(1.5707963267948966, gt=0, le=3.141592653589794)
    min_speed_mps: float = Field(0.05, ge=0)


class PlannerSettings(Settings):
    """Grid and dynamic-programming settings of the route home.

    Attributes
    ----------
    resolution_m : float
        Cell size, metres.
    robot_radius_m : float
        Robot radius, metres; part of every dead zone.
    margin_m : float
        Safety margin added to every dead zone, metres.
    sigma_k : float
        Dead zones grow by ``sigma_k`` times the largest standard deviation of each
        landmark's position covariance (0 = ignore the uncertainty).
    obstacle_radius_m : float
        Assumed physical radius of a mapped landmark, metres.
    unknown_space : {"free", "blocked"}
        Policy for cells never seen (see ``seen_radius_m``).
    seen_radius_m : float
        With ``seen`` positions given, a cell is seen when it lies within this distance
        of one of them (typically the sensor range), metres.
    connectivity : {8, 16}
        Moves of the exact grid DP: 8 neighbours, or 16 (adds knight moves).
    method : {"grid", "stagewise"}
        Exact grid DP, or the thesis' stage-wise formulation.
    stage_fan : int
        Stage-wise DP: a transition moves at most this many cells sideways per stage
        (1 = straight or diagonal, thesis fig. 4.4).
    smoothing : bool
        Shorten the grid route with line-of-sight shortcuts checked against the dead zones.
    padding_m : float
        The grid covers the landmarks, start and goal plus this border, metres.
    bounds : tuple, optional
        Fixed grid extent ``(xmin, ymin, xmax, ymax)``, metres (overrides padding).
    link_distance_m : float
        Landmarks closer than this are joined by an inferred wall (a dead capsule), so
        the posts of a mapped wall leave no gaps (0 = off), metres.
    endpoint_escape_m : float
        A start or goal inside a dead zone (but outside the physical obstacle) is joined
        by a straight step to the nearest free cell within this distance, metres
        (0 = such a start/goal gives ``no_path``).
    max_cells : int
        Refuse grids larger than this (a typo in the resolution is a user error).
    follow : FollowSettings
        Path follower used to drive the route.
    """

    resolution_m: float = Field(0.1, gt=0)
    robot_radius_m: float = Field(0.3, ge=0)
    margin_m: float = Field(0.1, ge=0)
    sigma_k: float = Field(0.0, ge=0)
    obstacle_radius_m: float = Field(0.0, ge=0)
    unknown_space: Literal["free", "blocked"] = "free"
    seen_radius_m: float = Field(8.0, gt=0)
    connectivity: Literal[8, 16] = 8
    method: Literal["grid", "stagewise"] = "grid"
    stage_fan: int = Field(1, ge=1, le=10)
    smoothing: bool = True
    padding_m: float = Field(2.0, ge=0)
    bounds: tuple[float, float, float, float] | None = None
    link_distance_m: float = Field(0.0, ge=0)
    endpoint_escape_m: float = Field(0.5, ge=0)
    max_cells: int = Field(25_000_000, gt=0)
    follow: FollowSettings = FollowSettings()

    @model_validator(mode="after")
    def _check_bounds(self):
        if self.bounds is not None:
            x0, y0, x1, y1 = self.bounds
            if not (x1 > x0 and y1 > y0):
                raise ValueError("bounds must be (xmin, ymin, xmax, ymax) with max > min")
        return self
