"""Real-dataset loaders (layer 3): each turns a dataset folder into the project's records.

>>> from slamnav.datasets import load_dataset          # doctest: +SKIP
>>> ds = load_dataset("mrclam", "../shared/data/mrclam_dataset1", robot=2)  # doctest: +SKIP

Every loader returns a :class:`Dataset`: ``records`` for the filter (PARAM, ODOM with
covariance, OBS), ``truth`` kept apart, ``start_pose`` in the ground-truth frame,
per-dataset filter defaults and counts of everything dropped.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError
from .base import Dataset, GroundTruth

#: CLI name -> (module, one-line description)
DATASETS = {
    "victoria-park": ("victoria_park", "Victoria Park: car among trees, GPS truth (ACFR)"),
    "car-park": ("carpark", "ACFR car park: raw laser, reflective beacons, GPS truth"),
    "mrclam": ("mrclam", "UTIAS MRCLAM (resampled): any dataset folder, any robot, Vicon"),
    "freiburg": ("freiburg", "Freiburg robot-mapping EKF-SLAM exercise (synthetic)"),
    "rosbag": ("rosbag", "A ROS 1/2 bag: Odometry + LaserScan (+ /tf_static); no truth"),
}


#: Loader options that must be > 0 (a zero interval, range or scale is meaningless;
#: max_odom_interval_s = 0 would divide by zero); every other number must be >= 0
POSITIVE_OPTIONS = ("max_odom_interval_s", "max_range_m", "no_return_m", "v_scale",
                    "omega_scale")
#: Loader options with a sign (an offset or a bias; each loader checks its own range)
SIGNED_OPTIONS = ("range_offset_m", "curvature_rad_m")


def check_loader_options(options: dict) -> None:
    """Refuse a non-finite or negative loader option (and 0 for :data:`POSITIVE_OPTIONS`).

    Parameters
    ----------
    options : dict
        Loader option name → value (``strict`` and other flags are skipped).

    Raises
    ------
    InputError
        Naming the option and its value.
    """
    import math

    for k, v in options.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        if not math.isfinite(v):
            raise InputError(f"must be a finite number (got {v!r})", key=k)
        if k in POSITIVE_OPTIONS and not v > 0:
            raise InputError(f"must be > 0 (got {v!r})", key=k)
        if v < 0 and k not in SIGNED_OPTIONS:
            raise InputError(f"must be >= 0 (got {v!r})", key=k)


def load_dataset(name: str, path, *, robot: int | None = None, known_ids: bool = False,
                 **options) -> Dataset:
    """Load a dataset by its CLI name.

    Parameters
    ----------
    name : {"victoria-park", "car-park", "mrclam", "freiburg", "rosbag"}
    path : str or Path
        The dataset folder (rosbag: the ``.bag`` file or ROS 2 bag folder).
    robot : int, optional
        MRCLAM robot number (default 1); an error for the other datasets.
    known_ids : bool
        Keep the dataset's own landmark ids on OBS (MRCLAM, Freiburg).
    **options
        Loader options (see each module's ``DEFAULTS``); None values are ignored.

    Raises
    ------
    InputError
        Unknown name, bad folder/file, or an option the loader does not have.
    """
    import importlib

    if name not in DATASETS:
        import difflib
        close = difflib.get_close_matches(name, list(DATASETS), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise InputError(f"unknown dataset {name!r} (expected one of: "
                         f"{', '.join(DATASETS)}){hint}")
    mod = importlib.import_module(f"{__name__}.{DATASETS[name][0]}")
    options = {k: v for k, v in options.items() if v is not None}
    check_loader_options(options)
    if name == "mrclam":
        return mod.load(path, robot=1 if robot is None else int(robot), known_ids=known_ids,
                        **options)
    if robot is not None:
        raise InputError(f"--robot applies to mrclam only, not {name}", key="robot")
    if known_ids and name in ("victoria-park", "car-park", "rosbag"):
        raise InputError(f"{name} has no landmark ids (its association is unknown); "
                         f"leave out --known-ids", key="known-ids")
    return mod.load(path, known_ids=known_ids, **options)


def export_log(dataset: Dataset, path, *, with_truth: bool = True, with_ids: bool = True) -> int:
    """Write a dataset as an event log (docs/formats.md), atomically.

    Ground truth (LANDMARK, TRUTH) is included when ``with_truth``; GPS truth has no
    heading, so its TRUTH records carry 0 and a comment says so.

    Returns
    -------
    int
        Number of records written.
    """
    from ..io.eventlog import write_log

    recs = dataset.log_records(with_truth=with_truth)
    comments = [f"dataset {dataset.name} from {Path(dataset.path).name}",
                "start pose " + " ".join(f"{v:.6f}" for v in dataset.start_pose)
                + f" at t {dataset.start_t}"]
    if with_truth and dataset.truth.th is None and len(dataset.truth.t):
        from .runner import TRUTH_NO_HEADING
        comments.append(TRUTH_NO_HEADING)
    comments += [f"note: {n}" for n in dataset.notes]
    write_log(path, recs, with_ids=with_ids, comments=comments)
    return len(recs)


__all__ = ["DATASETS", "POSITIVE_OPTIONS", "check_loader_options", "Dataset", "GroundTruth", "export_log", "load_dataset"]
