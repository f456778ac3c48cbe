"""Settings of the potential-field navigator (thesis chapter 3; Khatib 1986).

U_att = ½ ξ ρ_goal², U_rep = ½ η (1/ρ − 1/ρ₀)² for ρ ≤ ρ₀, 0 beyond, with ρ the gap
between the robot's boundary and each obstacle's boundary.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from .base import Settings

EscapeName = Literal["none", "auto", "virtual_obstacle", "random_walk", "plan"]

ESCAPES = ("none", "auto", "virtual_obstacle", "random_walk", "plan")
"""Names accepted by ``escape``."""

RECOMMENDED_ESCAPE = "plan+virtual_obstacle"
"""What ``auto`` does: hand over to the DP planner; virtual obstacles where it has no route."""


class FieldSettings(Settings):
    """Gains, geometry, controller limits and termination tests of the field navigator.

    Attributes
    ----------
    eta : float
        Repulsive gain η (m²·force units; thesis figs 5.31–5.34 use 10 or 20).
    xi : float
        Attractive gain ξ (per m²; the thesis uses 2, 10, 15).
    rho0_m : float
        Influence distance ρ₀ of an obstacle, m, measured from the robot's boundary.
    robot_radius_m : float
        Robot radius, m (B21r ≈ 0.26 m).
    obstacle_radius_m : float
        Assumed radius of a mapped point landmark, m.
    sigma_k : float
        Inflate each obstacle by k·σ, σ² the largest eigenvalue of its 2×2 covariance.
    rho_min_m : float
        Clamp of ρ, m, so that the repulsion stays finite inside an obstacle.
    goal_tolerance_m : float
        ``reached`` when the robot is this close to the goal, m.
    dt_s : float
        Control period of the fixed-map run, s (the closed loop uses the scenario's).
    max_steps : int
        ``timeout`` after this many control steps.
    max_speed_mps, max_omega_radps : float
        Command limits (the robot model's own limits apply on top in simulation).
    k_heading : float
        Heading gain: ω = k_heading · (heading error), 1/s.
    speed_gain : float
        v = min(max_speed, speed_gain·|F|)·max(cos e, 0), m/s per unit force.
    stall_window_s, stall_radius_m : float
        ``local_minimum`` when the robot stayed within ``stall_radius_m`` of its current
        position for ``stall_window_s`` (stagnation, small oscillation).
    progress_window_s, progress_m : float
        ``local_minimum`` when the best distance to the goal did not shrink by
        ``progress_m`` in ``progress_window_s`` (wide oscillation, limit cycles).
    escape : str
        "none" (the thesis' classical field), "auto" (recommended: "plan", falling back
        to "virtual_obstacle" where the planner finds no route), "virtual_obstacle",
        "random_walk", "plan" (hand-over to the DP planner).
    escape_max_tries : int
        Give up (``local_minimum``) after this many escape attempts.
    virtual_radius_m : float
        Radius of a virtual obstacle dropped at a local minimum, m.
    random_walk_s : float
        Duration of one random-walk escape, s.
    """

    eta: float = Field(20.0, ge=0.0)
    xi: float = Field(2.0, gt=0.0)
    rho0_m: float = Field(1.0, gt=0.0)
    robot_radius_m: float = Field(0.3, ge=0.0)
    obstacle_radius_m: float = Field(0.15, ge=0.0)
    sigma_k: float = Field(0.0, ge=0.0)
    rho_min_m: float = Field(0.01, gt=0.0)
    goal_tolerance_m: float = Field(0.2, gt=0.0)
    dt_s: float = Field(0.1, gt=0.0)
    max_steps: int = Field(5000, ge=1)
    max_speed_mps: float = Field(0.5, gt=0.0)
    max_omega_radps: float = Field(1.0, gt=0.0)
    k_heading: float = Field(2.0, gt=0.0)
    speed_gain: float = Field(1.0, gt=0.0)
    stall_window_s: float = Field(5.0, gt=0.0)
    stall_radius_m: float = Field(0.15, gt=0.0)
    progress_window_s: float = Field(30.0, gt=0.0)
    progress_m: float = Field(0.25, gt=0.0)
    escape: EscapeName = "none"
    escape_max_tries: int = Field(30, ge=0)
    virtual_radius_m: float = Field(0.3, gt=0.0)
    random_walk_s: float = Field(4.0, gt=0.0)

    @model_validator(mode="after")
    def _check(self):
        if self.rho_min_m >= self.rho0_m:
            raise ValueError("rho_min_m must be smaller than rho0_m")
        return self

    @property
    def escape_resolved(self) -> str:
        """The strategy, ``auto`` spelled out ("plan+virtual_obstacle")."""
        return RECOMMENDED_ESCAPE if self.escape == "auto" else self.escape
