"""Metrics (layer 3): trajectory error, consistency (NEES, NIS, χ² bands), map quality.

All take plain arrays; angles are compared with :func:`slamnav.geometry.wrap_angle`.
"""

from .trajectory import align_to_start, ate_rmse, interpolate_poses, position_errors
from .consistency import (chi2_band, chi2_interval, invariant_pose_nees, map_nees, nis,
                          pose_nees)
from .mapping import LandmarkMatch, map_rmse, match_landmarks
from .evaluate import truth_arrays
from .association import association_scores
from .scores import (SCORE_KEYS, TRAJECTORY_KEYS, Evaluation, evaluate, relative_pose_errors,
                     rpe_pairs_by_path, trajectory_errors, trajectory_scores, truth_at,
                     umeyama_se2, unique_stamps)

__all__ = ["align_to_start", "ate_rmse", "interpolate_poses", "position_errors",
           "chi2_band", "chi2_interval", "invariant_pose_nees", "map_nees", "nis", "pose_nees",
           "LandmarkMatch", "map_rmse", "match_landmarks", "truth_arrays",
           "SCORE_KEYS", "TRAJECTORY_KEYS", "Evaluation", "evaluate", "relative_pose_errors",
           "rpe_pairs_by_path", "trajectory_errors", "trajectory_scores", "truth_at",
           "umeyama_se2", "unique_stamps", "association_scores"]
