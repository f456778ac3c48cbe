"""Worlds: landmarks, circular obstacles, walls, polygons and their generators (layer 1)."""

from .core import World
from .generators import build_world, place_discs, posts_on_segments

__all__ = ["World", "build_world", "place_discs", "posts_on_segments"]
