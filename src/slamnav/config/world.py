"""World settings (contract C1): a discriminated union on ``kind``.

- ``random_landmarks``: n point landmarks (optionally poles/trunks with a radius) in an
  area with a minimum separation — the thesis' 20, 40 and 80 landmark maps.
- ``random_obstacles``: k circular obstacles (each is a landmark with a radius) — the
  thesis' random maps with 20 and 30 obstacles.
- ``three_walls``, ``u_shape``, ``l_shape``: the thesis' wall maps.
- ``explicit``: landmarks, walls and polygons given as lists.

Walls and polygon edges carry detectable posts every ``post_spacing_m`` so the robot can
map them. Lengths in metres, angles in radians.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, model_validator

from .base import Settings

Area = tuple[float, float, float, float]
Point = tuple[float, float]


def _check_area(area, name="area"):
    if not (area[2] > area[0] and area[3] > area[1]):
        raise ValueError(f"{name} must be (xmin, ymin, xmax, ymax) with xmax > xmin, ymax > ymin")


class _WorldBase(Settings):
    """Fields every world kind has.

    Attributes
    ----------
    post_spacing_m : float
        Spacing of the detectable posts along walls and polygon edges, m.
    bounds : (xmin, ymin, xmax, ymax), optional
        The world's extent, m; None = the area (random kinds) or the content's bounding
        box grown by ``margin_m``.
    margin_m : float
        Growth of the bounding box when ``bounds`` is None, m.
    """

    post_spacing_m: float = Field(1.0, gt=0)
    bounds: Area | None = None
    margin_m: float = Field(5.0, ge=0)

    @model_validator(mode="after")
    def _check_bounds(self):
        if self.bounds is not None:
            _check_area(self.bounds, "bounds")
        return self


class _RandomBase(_WorldBase):
    area: Area = (-10.0, -10.0, 10.0, 10.0)
    keepout: list[Point] = Field(default_factory=list)
    keepout_radius_m: float = Field(1.0, ge=0)

    @model_validator(mode="after")
    def _check_random(self):
        _check_area(self.area)
        lo, hi = self.radius_range_m
        if not 0 <= lo <= hi:
            raise ValueError("radius_range_m must be (lo, hi) with 0 <= lo <= hi")
        return self


class RandomLandmarksWorld(_RandomBase):
    """N random landmarks in ``area`` (rejection sampling, seeded).

    Attributes
    ----------
    n : int
        Number of landmarks (the thesis used 20, 40, 80).
    area : (xmin, ymin, xmax, ymax)
        Where the landmark centres go, m.
    min_separation_m : float
        Minimum gap between two landmarks' surfaces (centres when radii are 0), m.
    radius_range_m : (lo, hi)
        Radii drawn uniformly in [lo, hi], m; (0, 0) = point landmarks.
    keepout : list of (x, y)
        Points to keep clear (start, goal), m.
    keepout_radius_m : float
        Clear distance around each keepout point, m (to the landmark's surface).
    """

    kind: Literal["random_landmarks"] = "random_landmarks"
    n: int = Field(20, ge=0, le=100_000)
    min_separation_m: float = Field(1.0, ge=0)
    radius_range_m: tuple[float, float] = (0.0, 0.0)


class RandomObstaclesWorld(_RandomBase):
    """K random circular obstacles; each is a landmark with a radius (its centre).

    Attributes
    ----------
    k : int
        Number of obstacles (the thesis used 20 and 30).
    radius_range_m : (lo, hi)
        Radii drawn uniformly in [lo, hi], m.
    min_gap_m : float
        Minimum gap between two obstacles' surfaces, m.
    """

    kind: Literal["random_obstacles"] = "random_obstacles"
    k: int = Field(20, ge=0, le=100_000)
    radius_range_m: tuple[float, float] = (0.3, 1.0)
    min_gap_m: float = Field(0.5, ge=0)


class ThreeWallsWorld(_WorldBase):
    """Three parallel walls across ``area``, alternately from the bottom and the top.

    Attributes
    ----------
    area : (xmin, ymin, xmax, ymax)
        The walls stand at x = xmin + w/4, w/2, 3w/4 (w the width), m.
    wall_fraction : float
        Length of each wall as a fraction of the area's height, in (0, 1).
    """

    kind: Literal["three_walls"] = "three_walls"
    area: Area = (-10.0, -10.0, 10.0, 10.0)
    wall_fraction: float = Field(0.6, gt=0, lt=1)

    @model_validator(mode="after")
    def _check(self):
        _check_area(self.area)
        return self


class UShapeWorld(_WorldBase):
    """A U (a cup, the potential field's classic trap) of three walls.

    Attributes
    ----------
    centre : (x, y)
        Centre of the U's bottom wall, m.
    width_m : float
        Inner width (length of the bottom wall), m.
    depth_m : float
        Length of the two side walls, m.
    opening_rad : float
        Direction the open side faces, rad (pi: opens towards -x).
    """

    kind: Literal["u_shape"] = "u_shape"
    centre: Point = (0.0, 0.0)
    width_m: float = Field(6.0, gt=0)
    depth_m: float = Field(4.0, gt=0)
    opening_rad: float = 3.141592653589793


class LShapeWorld(_WorldBase):
    """An L of two walls meeting at ``corner``.

    Attributes
    ----------
    corner : (x, y)
        m.
    leg_a_m, leg_b_m : float
        Lengths of the legs along ``heading_rad`` and ``heading_rad + pi/2``, m.
    heading_rad : float
        Direction of the first leg, rad.
    """

    kind: Literal["l_shape"] = "l_shape"
    corner: Point = (0.0, 0.0)
    leg_a_m: float = Field(6.0, gt=0)
    leg_b_m: float = Field(6.0, gt=0)
    heading_rad: float = 0.0


class ExplicitWorld(_WorldBase):
    """Everything listed.

    Attributes
    ----------
    landmarks : list of (x, y)
        Landmark (or circular obstacle centre) positions, m.
    landmark_radii : list of float, optional
        One per landmark, m (0 = point); None = all points.
    landmark_ids : list of int, optional
        One per landmark, distinct; None = 0, 1, ...
    segments : list of (x1, y1, x2, y2)
        Walls, m.
    polygons : list of list of (x, y)
        Solid polygons (at least 3 vertices each), m.
    posts : bool
        Put posts on walls and polygon edges (ids after the listed landmarks).
    """

    kind: Literal["explicit"] = "explicit"
    landmarks: list[Point] = Field(default_factory=list)
    landmark_radii: list[Annotated[float, Field(ge=0)]] | None = None
    landmark_ids: list[int] | None = None
    segments: list[tuple[float, float, float, float]] = Field(default_factory=list)
    polygons: list[Annotated[list[Point], Field(min_length=3)]] = Field(default_factory=list)
    posts: bool = True

    @model_validator(mode="after")
    def _check(self):
        n = len(self.landmarks)
        if self.landmark_radii is not None and len(self.landmark_radii) != n:
            raise ValueError(f"landmark_radii has {len(self.landmark_radii)} entries "
                             f"for {n} landmarks")
        if self.landmark_ids is not None:
            if len(self.landmark_ids) != n:
                raise ValueError(f"landmark_ids has {len(self.landmark_ids)} entries "
                                 f"for {n} landmarks")
            if len(set(self.landmark_ids)) != n:
                raise ValueError("landmark_ids must be distinct")
        return self


WorldSettings = Annotated[Union[RandomLandmarksWorld, RandomObstaclesWorld, ThreeWallsWorld,
                                UShapeWorld, LShapeWorld, ExplicitWorld],
                          Field(discriminator="kind")]
"""Any world kind, chosen by ``kind``."""

WORLD_KINDS = ("random_landmarks", "random_obstacles", "three_walls", "u_shape", "l_shape",
               "explicit")

__all__ = ["WorldSettings", "WORLD_KINDS", "RandomLandmarksWorld", "RandomObstaclesWorld",
           "ThreeWallsWorld", "UShapeWorld", "LShapeWorld", "ExplicitWorld"]
