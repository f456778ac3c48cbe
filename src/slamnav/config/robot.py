"""Robot settings (contract C2): drive kind, size, limits, odometry noise, presets.

A ``preset`` fills in every field the user did not give, so
``{"preset": "b21r", "max_speed_mps": 0.5}`` is the B21r slowed down.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import Field, model_validator

from .base import Settings

RobotKind = Literal["synchro", "unicycle", "diff_drive", "bicycle"]

# Field values of the presets (a dict, so the "before" validator can merge them).
_PRESET_FIELDS: dict[str, dict[str, Any]] = {
    # RWI B21r (thesis table 5.2): synchro drive, 0.525 m diameter, <= 1 m/s.
    # The turn-rate limit is an assumed value (the table is not in our copy).
    "b21r": dict(kind="synchro", radius_m=0.2625, max_speed_mps=1.0, max_omega_radps=1.5,
                 sigma_xy_per_m=0.05, sigma_th_per_rad=0.05, sigma_th_per_m=0.01),
    # The ACFR utility car of Victoria Park / the car park (data/README.md): rear-axle
    # centre is the robot origin; encoder wheel H = 0.76 m left of the centreline.
    # radius_m is a disc bounding the car's footprint near the rear axle (approximate).
    "victoria_park_car": dict(kind="bicycle", radius_m=1.2, max_speed_mps=8.0,
                              max_omega_radps=1.0, wheelbase_m=2.83, max_steer_rad=0.55,
                              encoder_offset_m=0.76, sigma_wheel_per_m=0.02,
                              sigma_steer_rad=0.01),
}

PresetName = Literal["b21r", "victoria_park_car"]


class RobotSettings(Settings):
    """A robot: drive kind, footprint, limits and odometry noise.

    Attributes
    ----------
    preset : {"b21r", "victoria_park_car"}, optional
        Start from this preset; fields given explicitly override it.
    kind : {"synchro", "unicycle", "diff_drive", "bicycle"}
        Drive model. "synchro" and "unicycle" move by (v, omega) directly; "diff_drive"
        by two wheel speeds; "bicycle" is a car (rear-axle centre, steering angle).
    radius_m : float
        Radius of the disc bounding the robot, m (collisions).
    max_speed_mps : float
        Speed limit, m/s (also the wheel-speed limit of a differential drive).
    max_omega_radps : float
        Turn-rate limit, rad/s.
    axle_track_m : float
        Differential drive: distance between the wheels, m.
    wheelbase_m : float
        Car: distance rear axle to front axle, m (L).
    max_steer_rad : float
        Car: steering-angle limit, rad, in (0, pi/2).
    encoder_offset_m : float
        Car: lateral offset of the odometry wheel, m, positive to the left (H).
    sigma_xy_per_m, sigma_th_per_rad, sigma_th_per_m, floor_xy_m, floor_th_rad : float
        Synchro / unicycle odometry noise (keywords of
        :func:`slamnav.models.noise.odometry_cov`).
    sigma_wheel_per_m : float
        Differential drive and car: std of each wheel encoder's distance, per metre.
    floor_wheel_m : float
        Std floor of each wheel distance, m.
    sigma_steer_rad : float
        Car: std of the measured steering angle, rad.
    """

    preset: PresetName | None = None
    kind: RobotKind = "synchro"
    radius_m: float = Field(0.2625, gt=0)
    max_speed_mps: float = Field(1.0, gt=0)
    max_omega_radps: float = Field(1.5, gt=0)
    axle_track_m: float = Field(0.5, gt=0)
    wheelbase_m: float = Field(2.83, gt=0)
    max_steer_rad: float = Field(0.55, gt=0, lt=1.5707963267948966)
    encoder_offset_m: float = 0.0
    sigma_xy_per_m: float = Field(0.05, ge=0)
    sigma_th_per_rad: float = Field(0.05, ge=0)
    sigma_th_per_m: float = Field(0.01, ge=0)
    floor_xy_m: float = Field(1e-4, gt=0)
    floor_th_rad: float = Field(1e-4, gt=0)
    sigma_wheel_per_m: float = Field(0.02, ge=0)
    floor_wheel_m: float = Field(1e-4, gt=0)
    sigma_steer_rad: float = Field(0.01, ge=0)

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data):
        if isinstance(data, dict) and data.get("preset") in _PRESET_FIELDS:
            return {**_PRESET_FIELDS[data["preset"]], **data}
        return data  # an unknown preset fails on the Literal, naming the key

    @model_validator(mode="after")
    def _check_car(self):
        if self.kind == "bicycle" and \
                abs(self.encoder_offset_m) * math.tan(self.max_steer_rad) >= self.wheelbase_m:
            raise ValueError("encoder_offset_m too large for wheelbase_m and max_steer_rad "
                             "(1 - tan(steer)*H/L must stay positive)")
        return self

    def noise_kwargs(self) -> dict[str, float]:
        """The keyword arguments of :func:`slamnav.models.noise.odometry_cov`."""
        return dict(sigma_xy_per_m=self.sigma_xy_per_m, sigma_th_per_rad=self.sigma_th_per_rad,
                    sigma_th_per_m=self.sigma_th_per_m, floor_xy_m=self.floor_xy_m,
                    floor_th_rad=self.floor_th_rad)


ROBOT_PRESETS: dict[str, RobotSettings] = {name: RobotSettings(preset=name)
                                           for name in _PRESET_FIELDS}
"""Ready-made robots: ``"b21r"`` (the thesis' RWI B21r) and ``"victoria_park_car"``."""

__all__ = ["RobotSettings", "ROBOT_PRESETS", "RobotKind"]
