"""EKF-SLAM (layer 2): state, predict, update, augmentation, association, runs.

>>> from slamnav.slam import EkfSlam, run_slam
"""

from .ekf import Decision, EkfSlam
from .run import SlamRun, resolve_settings, run_slam

__all__ = ["EkfSlam", "Decision", "SlamRun", "run_slam", "resolve_settings"]
