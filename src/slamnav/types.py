"""Records that flow between layers (layer 0): the event log's vocabulary.

Every source of data — the simulator, a real-dataset loader, the event-log reader —
emits these, in non-decreasing time. Estimators read only ``Param``, ``Odom`` and
``Obs``; ``Truth`` and ``Landmark`` are ground truth and never reach an estimator.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

import numpy as np


@dataclass(frozen=True, slots=True)
class Param:
    """``PARAM name value``: a run default (e.g. ``sigma_range`` in metres)."""
    name: str
    value: float


@dataclass(frozen=True, slots=True)
class Odom:
    """``ODOM t dx dy dth [cov]``: odometry increment since the previous ODOM.

    Attributes
    ----------
    t : float
        Time, s.
    delta : ndarray, shape (3,)
        (dx, dy, dth) in the robot frame at the previous pose, m and rad.
    cov : ndarray, shape (3, 3) or None
        Its covariance P_delta; None means "use the configured noise model".
    """
    t: float
    delta: np.ndarray
    cov: np.ndarray | None = None


@dataclass(frozen=True, slots=True)
class Obs:
    """``OBS t range bearing [id]``: one range-bearing observation.

    Attributes
    ----------
    t : float
        Time, s.
    range : float
        Metres, > 0.
    bearing : float
        Radians, counter-clockwise from the robot heading, in [-pi, pi].
    id : int or None
        Known landmark id, when the association is given.
    """
    t: float
    range: float
    bearing: float
    id: int | None = None


@dataclass(frozen=True, slots=True)
class Truth:
    """``TRUTH t x y th``: the true robot pose (ground truth; never for an estimator)."""
    t: float
    x: float
    y: float
    th: float


@dataclass(frozen=True, slots=True)
class Landmark:
    """``LANDMARK id x y``: a true landmark position (ground truth)."""
    id: int
    x: float
    y: float


Record = Union[Param, Odom, Obs, Truth, Landmark]
