"""Metrics (layer 3): trajectory error, consistency (NEES, NIS, χ² bands), map quality.

All take plain arrays; angles are compared with :func:`slamnav.geometry.wrap_angle`.
"""

from .trajectory import align_to_start, ate_rmse, interpolate_poses, position_errors
from .consistency import chi2_band, chi2_interval, map_nees, nis, pose_nees
from .mapping import LandmarkMatch, map_rmse, match_landmarks
from .evaluate import evaluate_slam, truth_arrays

__all__ = ["align_to_start", "ate_rmse", "interpolate_poses", "position_errors",
           "chi2_band", "chi2_interval", "map_nees", "nis", "pose_nees",
           "LandmarkMatch", "map_rmse", "match_landmarks", "evaluate_slam", "truth_arrays"]
