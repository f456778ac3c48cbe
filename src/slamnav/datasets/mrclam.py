"""UTIAS MRCLAM (the resampled release): any dataset folder, any robot.

Cite: K. Leung, Y. Halpern, T. Barfoot, H. Liu, "The UTIAS multi-robot cooperative
localization and mapping dataset", IJRR 30(8):969–974, 2011.

Files read: ``Barcodes.dat`` (subject, barcode), ``Landmark_Groundtruth.dat``
(subject, x, y, σx, σy), ``RobotN_Odometry.dat`` (t, v, ω), ``RobotN_Measurement.dat``
(t, barcode, range, bearing), ``RobotN_Groundtruth.dat`` (t, x, y, θ; Vicon).
Subjects that appear in ``Landmark_Groundtruth.dat`` are landmarks; every other
subject in ``Barcodes.dat`` is a robot. Landmark ids in the records are subject numbers.

Erratum check (documented for Dataset 1: the rows of subjects 11 and 17 swapped): every
landmark sighting of every robot in the folder is projected from the Vicon pose into
the world; a pair of landmarks whose sightings fall, in median, on each other's
surveyed position (and not on their own) is swapped back, and a note says so. No
subject numbers are hard-coded, so other datasets are checked the same way.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..types import Obs
from .options import merge_options
from .base import (Dataset, GroundTruth, check_increasing, merge_by_time, need_file,
                   need_folder, params_from, read_table)
from .calibration import response, turn_speed_factor
from .odometry import arc_increment, arc_increment_jac, fill_cuts, hold_grid, merge_steps

#: Odometry from the velocity COMMANDS (they are not measured).
#: * ``omega_scale`` (actual/commanded turn rate): ``"auto"`` = estimated from this
#:   robot's log by :func:`slamnav.datasets.calibration.calibrate` (short-term tracking
#:   of the sighted features' bearings through the turns, no ids, no ground truth).
#:   Robots and days differ: Vicon gives 0.86-0.97 on Datasets 1 and 2 (median over 1 s
#:   windows) and 0.61-0.66 on another MRCLAM recording, so no fixed value holds.
#: * ``v_scale`` (actual/commanded speed): 1 = the commands' nominal speed. ``"auto"``
#:   estimates it like the turn rate, from pairs of sightings on straight stretches
#:   (Vicon/commanded distance there: 1.02-1.05 on Datasets 1 and 2; estimated
#:   0.95-1.12). Not the default: with known ids on Dataset 1 the filter is better at 1
#:   than at the estimate for every robot measured (RMS 0.48/0.28/0.21/0.30 vs
#:   0.54/0.31/0.20/0.37 m, robots 1-4) — the map is in the camera's range units, and
#:   the ranges are 1.5-4 % short of Vicon's.
#:   A number instead of "auto" fixes a scale (``omega_scale=0.9`` was the old default).
#: * ``odom_lag_s``, ``odom_tau_s``: the drive's dead time and first-order time constant
#:   (a command acts ``odom_lag_s`` after its stamp and is reached to 63 % after
#:   ``odom_tau_s``); "auto" = both estimated together with the scales, as the pair that
#:   best explains the sightings (:func:`slamnav.datasets.calibration.calibrate`). On
#:   Datasets 1 and 2 they trade off along a ridge (dead time 0-0.1 s, tau 0.15-0.35 s).
#: * noise per 0.02 s sample, std = floor + frac·|command|: ``sigma_omega_frac`` 2.0 and
#:   ``sigma_v_frac`` 0.5 cover the command error's time correlation (measured on
#:   Dataset 1: heading NEES of 1/5/20 s increments median 0.45 at 1.5).
DEFAULTS = {
    "sigma_v_mps": 0.05,
    "sigma_v_frac": 0.5,
    "sigma_omega_radps": 0.05,
    "sigma_omega_frac": 2.0,      # turn noise, fraction of |ω|; "auto" = from the log
    "max_odom_interval_s": 0.5,
    "v_scale": 1.0,               # actual/commanded speed; "auto" = from the log
    "omega_scale": "auto",        # actual/commanded turn rate; "auto" = from the log
    "odom_lag_s": "auto",         # a command acts this much later; "auto" = from the log
    "odom_tau_s": "auto",         # the drive's time constant; "auto" = from the log
    "v_turn_coef": 1.14,          # speed lost in turns, v·(1 - c·|ω|), s/rad; "auto" = from the log
    "curvature_rad_m": 0.0,       # turn per metre driven the commands miss; "auto" = from the log
    "erratum_tol_m": 0.5,         # sightings this close (median) count as "on" a landmark
    "fix_erratum": 1.0,           # 0 = report only
    # the camera's "range" is a depth along its axis (a pinhole camera sees size ∝ 1/depth):
    # 1 = convert it to distance (depth_to_range); 0 = use it as logged
    "range_is_depth": 1.0,
    # the camera's constant range error, m, subtracted from every range (after the
    # conversion): a calibration the user knows; 0 = none (the log does not give it)
    "range_offset_m": 0.0,
}

#: Filter defaults (SlamSettings keys). Measured against Vicon in the data README:
#: range std ≈ 0.14 m, bearing std ≈ 1°, ~2 % outliers — inflated a little for them.
#: Not the standard EKF: the camera sees ±33°, so a robot often drives tens of
#: seconds without a landmark and meets new ones with its heading σ at 10–20°; the
#: standard EKF then gains false heading information from re-sighting a landmark it
#: just added (robot 5, known ids: heading NEES median 738, RMS 1.81 m; with FEJ 1.2
#: and 0.78 m, docs/benchmarks.md). The right-invariant form (below) keeps that
#: consistent too and, unlike FEJ, takes the scale states.
#: options that may be "auto" (estimated from the log)
_SCALE_KEYS = ("v_scale", "omega_scale", "odom_lag_s", "odom_tau_s", "v_turn_coef",
               "curvature_rad_m")
AUTO_KEYS = _SCALE_KEYS + ("sigma_omega_frac",)
#: ``sigma_omega_frac`` where the log has nothing to estimate it from (no sighting
#: pairs through a turn): the value measured against Vicon on Dataset 1 (heading NEES
#: of 1/5/20 s increments median 0.45 at 1.5; 2.0 to spare)
SIGMA_OMEGA_FRAC_NOMINAL = 2.0

#: Unknown association (the defaults without --known-ids): JCBB at a 95 % gate,
#: tentative landmarks promoted on their 2nd consistent sighting, then provisional until
#: two more, fused by the consider update (it moves nothing but the landmark, so a wrong
#: one leaves no trace) and never removed by time; a bank of 8 hypotheses (near-copies
#: merged). Why each: the camera's ranges have gross errors (each would start a
#: landmark: 41 for 15 tubes, median over 50 simulated recordings, with plain nearest
#: neighbour), it sees one to three tubes at a time after blind stretches of tens of
#: seconds (one wrong match then bends the map; the bank keeps the runner-up alive), and
#: the map is anchored by the start's first sightings (the earlier they count, the less
#: it turns). Measured on Datasets 1 and 2, their perturbed copies and 50 simulated
#: recordings (docs/real-data.md), with the ranges as logged: 9, 17 and 44 within
#: target, against 9, 17 and 39 with tracks of 3 and no provisional stage; with the
#: ranges converted from depths (the default since): 10, 19 and 34 of a harder
#: simulated study (a depth camera with an unknown offset; as logged 22); with the
#: range bias below, 10, 19 and 41. Ignored with known ids.
#: Range bias (known and unknown ids): the camera's range comes from the barcode's
#: apparent size, so a focal length or barcode size slightly off makes every range a
#: few centimetres to decimetres long (+0.09…+0.22 m on the ten robots against Vicon,
#: a diagnosis); the filter estimates it from the log as a state, prior σ 0.3 m (a
#: calibration known to no better than that; docs/real-data.md, "A range-bias state").
#: Range and speed scales (known and unknown ids): the same focal length or barcode
#: size off by a few per cent reads every range that much long (robot 2: +5 % on both
#: days against Vicon), and the commands' speed is not the robot's (Vicon: 1.02–1.04 ×
#: on all ten). Only their product is observable; each gets a prior σ of 5 % (a
#: calibration known to no better) and the scale gauge keeps their split where the
#: priors put it and the filter honest along it (docs/real-data.md, "Range and speed
#: scales").
#: The right-invariant form (known and unknown ids; FEJ does not take the scale
#: states): the heading is uncertain by 10–17° while the first tubes are mapped (the
#: first turns from rest), and the invariant error keeps that a rigid rotation of the
#: solution. Measured with the scales (docs/real-data.md): known ids ATE ≤ 0.5 m and
#: median pose NEES ≤ 6 on 10 of 10 real robots (8 before); unknown ids 10 of 10 real,
#: 20 of 20 perturbed copies (FEJ without the scales: 19), 47 and 46 of the simulated
#: seeds 0–49 and 50–99 (FEJ without them: 47 and 46).
SLAM_DEFAULTS = {"sigma_range_m": 0.15, "sigma_bearing_rad": 0.035, "invariant": True,
                 "association": "jcbb", "gate_prob": 0.95, "tentative_after": 2,
                 "confirm_after": 3, "confirm_window": 0, "provisional_update": "consider",
                 "hypotheses": 8, "range_bias_std_m": 0.3, "range_scale_std": 0.05,
                 "speed_scale_std": 0.05}
#: The ids are barcodes the camera reads, and it misreads some: on Datasets 1 and 2
#: 1–11 sightings per robot lie 1–4 m or 40–170° from the landmark their id names
#: (d² 490–4,600 to it; the right ones below 30). Fused, one moves the pose by
#: decimetres and leaves the filter overconfident for minutes, so a sighting beyond
#: χ²(2)'s 1 − 10⁻⁶ quantile (d² 27.6: what a consistent filter exceeds once in a
#: million) is not fused (``outlier_gate_prob``; docs/real-data.md, "Misread ids").
SLAM_DEFAULTS_KNOWN = {"outlier_gate_prob": 0.999999}


def nominal_noise(keys) -> dict:
    """The odometry noise options ``keys`` as numbers: the defaults, with the nominal
    turn noise where the default is estimated per log (the reference of the
    validation's "noise × N" copies, fixed so that they do not depend on the log)."""
    return {k: float(SIGMA_OMEGA_FRAC_NOMINAL if DEFAULTS[k] == "auto" else DEFAULTS[k])
            for k in keys}


def robots_in(folder) -> list[int]:
    """Robot numbers N with a ``RobotN_Odometry.dat`` in ``folder``."""
    out = []
    for p in Path(folder).glob("Robot*_Odometry.dat"):
        m = re.fullmatch(r"Robot(\d+)_Odometry\.dat", p.name)
        if m:
            out.append(int(m.group(1)))
    return sorted(out)


def read_subjects(folder):
    """Barcodes and the landmark survey.

    Returns
    -------
    barcode_to_subject : dict int -> int
    landmark_subjects : ndarray, shape (n,), int
    landmark_xy : ndarray, shape (n, 2)
    """
    f_bar = need_file(folder, "Barcodes.dat")
    f_lm = need_file(folder, "Landmark_Groundtruth.dat")
    bar = read_table(f_bar, 2, ("subject", "barcode"))
    lm = read_table(f_lm, 5, ("subject", "x", "y", "sx", "sy"))
    if len(lm) == 0:
        raise InputError("no landmarks", path=str(f_lm))
    b2s = {}
    for s, b in bar:
        if int(b) in b2s:
            raise InputError(f"barcode {int(b)} given twice", path=str(f_bar))
        b2s[int(b)] = int(s)
    return b2s, lm[:, 0].astype(int), lm[:, 1:3].copy()


def depth_to_range(depth, bearing):
    """Distance to a point seen at ``depth`` along the camera axis and ``bearing``.

    MRCLAM's range comes from the barcode's apparent size in the image, i.e. the
    DEPTH along the camera axis, z = r·cos(bearing), not the distance r. Against Vicon
    the logged value misses the distance by about −r(1 − cos b) on all ten robots of
    Datasets 1 and 2 (median +0.08..+0.18 m at |b| < 0.1, −0.16..−0.23 m at
    |b| > 0.4); z / cos(b) has no bearing dependence left and a spread of 0.03–0.09 m
    instead of 0.12–0.17 m. The loader applies it by default (``range_is_depth=1``;
    0 keeps the logged value): it is the camera's geometry, not a fit. Converted, the
    ranges still show a constant per-robot offset (+0.09 m robots 1, 3, 5; +0.17–0.20 m
    robots 2, 4, the same on both days) that the bearing error used to cancel on
    average; the log gives no estimate of it yet (docs/real-data.md, "Ranges are
    camera depths"; loader option ``range_offset_m`` for an offset the user knows).

    Parameters
    ----------
    depth : ndarray, shape (M,)
        Depth along the optical axis, m (what MRCLAM logs as "range").
    bearing : ndarray, shape (M,)
        Bearing from the camera axis, rad, |bearing| < π/2.

    Returns
    -------
    ndarray, shape (M,)
        Euclidean range ``depth / cos(bearing)``, m.
    """
    return np.asarray(depth, float) / np.cos(np.asarray(bearing, float))


def _read_robot(folder, n):
    f_odo = need_file(folder, f"Robot{n}_Odometry.dat")
    f_mea = need_file(folder, f"Robot{n}_Measurement.dat")
    f_gt = need_file(folder, f"Robot{n}_Groundtruth.dat")
    odo = read_table(f_odo, 3, ("t", "v", "omega"))
    mea = read_table(f_mea, 4, ("t", "barcode", "range", "bearing"))
    gt = read_table(f_gt, 4, ("t", "x", "y", "theta"))
    for arr, f in ((odo, f_odo), (gt, f_gt)):
        if len(arr) < 2:
            raise InputError("fewer than 2 rows", path=str(f))
        check_increasing(arr[:, 0], f, "t")
    check_increasing(mea[:, 0], f_mea, "t")
    return odo, mea, gt


def _interp_pose(gt, t):
    from ..metrics import interpolate_poses
    return interpolate_poses(gt[:, 0], gt[:, 1:4], t)


def detect_swaps(sightings, lm_subjects, lm_xy, tol_m):
    """Pairs of landmark subjects whose survey rows are swapped.

    Parameters
    ----------
    sightings : dict subject -> ndarray (k, 2)
        Sighting positions projected from ground truth, m.
    lm_subjects : ndarray, shape (n,)
    lm_xy : ndarray, shape (n, 2)
    tol_m : float

    Returns
    -------
    list of (int, int, float, float)
        (subject a, subject b, median miss before, median miss after), each pair once.
    """
    idx = {int(s): k for k, s in enumerate(lm_subjects)}
    med = {}
    for s, pts in sightings.items():
        if len(pts) >= 3 and s in idx:
            med[s] = np.median(np.hypot(*(pts[:, None, :] - lm_xy[None]).transpose(2, 0, 1)),
                               axis=0)
    pairs = []
    for a in sorted(med):
        ia = idx[a]
        if med[a][ia] <= tol_m:
            continue
        ib = int(np.argmin(med[a]))
        b = int(lm_subjects[ib])
        if b <= a or b not in med or med[a][ib] > tol_m:
            continue
        if med[b][ia] <= tol_m and med[b][ib] > tol_m:
            before = max(med[a][ia], med[b][ib])
            after = max(med[a][ib], med[b][ia])
            pairs.append((a, b, float(before), float(after)))
    return pairs


def resolve_scales(odo, sightings, opts) -> dict:
    """The odometry model to use: the given numbers, or estimated from the log.

    Parameters
    ----------
    odo : ndarray, shape (K, 3)
        (t, v, ω) commands.
    sightings : ndarray, shape (M, 3)
        (t, range, bearing) of landmark sightings (ids not used).
    opts : dict
        Loader options; ``"auto"`` values are estimated by
        :func:`slamnav.datasets.calibration.calibrate`.

    Returns
    -------
    dict
        ``omega_scale``, ``v_scale``, ``odom_lag_s``, ``odom_tau_s``, ``v_turn_coef``,
        ``sigma_omega_frac`` (floats), ``estimated`` (keys estimated), ``source`` per
        key, and the calibration's support counts when it ran.
    """
    auto = [k for k in _SCALE_KEYS if opts[k] == "auto"]
    out = {"estimated": auto, "source": {k: ("log" if k in auto else "option")
                                         for k in _SCALE_KEYS}}
    if auto:
        from .calibration import calibrate
        lag, tau = opts["odom_lag_s"], opts["odom_tau_s"]
        # the scales are fitted with the drive response the odometry gets; with no
        # response model at all they are fitted at the best dead time anyway (not
        # applied): at none, the fit sees less turn than commanded at every turn's start
        fit_only = lag == 0 and tau == 0
        c = calibrate(odo, sightings, lag_s="auto" if fit_only else lag, tau_s=tau,
                      turn_coef=opts["v_turn_coef"], curvature=opts["curvature_rad_m"],
                      fit_v=opts["v_scale"] == "auto")
        out["fitted_lag_s"], out["fitted_tau_s"] = c["lag_s"], c["tau_s"]
        out.update({k: c[k] for k in ("pairs", "inliers", "turning_inliers",
                                      "straight_inliers")})
        c["odom_lag_s"] = 0.0 if fit_only else c["lag_s"]
        c["odom_tau_s"] = c["tau_s"]
        for k in _SCALE_KEYS:
            if k in auto:
                # nothing seen to estimate from: the nominal model (no scale, no coupling)
                nominal = 1.0 if k.endswith("scale") else 0.0
                out[k] = float(c[k]) if c[k] is not None else nominal
                if c[k] is None:
                    out["source"][k] = "nominal (nothing to estimate from)"
    for k in _SCALE_KEYS:
        if k not in auto:
            out[k] = float(opts[k])
    if opts["sigma_omega_frac"] == "auto":
        from .calibration import fit_turn_noise
        n = fit_turn_noise(response(odo, out["odom_lag_s"], out["odom_tau_s"]), sightings,
                           omega_scale=out["omega_scale"], v_scale=out["v_scale"],
                           turn_coef=out["v_turn_coef"], curvature=out["curvature_rad_m"],
                           sigma_omega_radps=opts["sigma_omega_radps"])
        out.update({k: n[k] for k in ("sigma_pair_b_rad", "pair_inlier_fraction",
                                      "noise_pairs", "turning_noise_pairs")})
        out["estimated"] = list(out["estimated"]) + ["sigma_omega_frac"]
        if n["sigma_omega_frac"] is None:
            out["sigma_omega_frac"] = SIGMA_OMEGA_FRAC_NOMINAL
            out["source"]["sigma_omega_frac"] = "nominal (nothing to estimate from)"
        else:
            out["sigma_omega_frac"] = float(n["sigma_omega_frac"])
            out["source"]["sigma_omega_frac"] = "log"
    else:
        out["sigma_omega_frac"] = float(opts["sigma_omega_frac"])
        out["source"]["sigma_omega_frac"] = "option"
    return out


def load(path, *, robot: int = 1, known_ids: bool = False, **options) -> Dataset:
    """Load one robot of an MRCLAM dataset folder.

    Parameters
    ----------
    path : str or Path
        The dataset folder.
    robot : int
        Robot number N (``RobotN_*.dat``).
    known_ids : bool
        Put landmark subjects on the OBS records (known association).
    **options
        Overrides of :data:`DEFAULTS`.

    Returns
    -------
    Dataset
        Estimates are meant in the Vicon frame, starting at the robot's first
        ground-truth pose.
    """
    opts = merge_options(DEFAULTS, options, "MRCLAM", auto_keys=AUTO_KEYS)
    for k in ("v_scale", "omega_scale"):
        if opts[k] != "auto" and not opts[k] > 0:
            raise InputError(f"must be > 0 (got {opts[k]!r})", key=k)
    for k, hi in (("odom_lag_s", 5.0), ("odom_tau_s", 5.0), ("v_turn_coef", 10.0),
                  ("sigma_omega_frac", 100.0), ("sigma_v_frac", 100.0),
                  ("sigma_omega_radps", 100.0), ("sigma_v_mps", 100.0)):
        if opts[k] != "auto" and not 0 <= opts[k] <= hi:
            raise InputError(f"must be in [0, {hi:g}] (got {opts[k]!r})", key=k)
    for k in ("fix_erratum", "range_is_depth"):        # switches
        if opts[k] not in (0, 1):
            raise InputError(f"must be 0 or 1 (got {opts[k]!r})", key=k)
    if opts["curvature_rad_m"] != "auto" and not -1.0 <= opts["curvature_rad_m"] <= 1.0:
        raise InputError(f"must be in [-1, 1] rad/m (got {opts['curvature_rad_m']!r})",
                         key="curvature_rad_m")
    if not -1.0 <= opts["range_offset_m"] <= 1.0:
        raise InputError(f"must be in [-1, 1] m (got {opts['range_offset_m']!r})",
                         key="range_offset_m")
    folder = need_folder(path)
    robots = robots_in(folder)
    if not robots:
        raise InputError("no RobotN_Odometry.dat here: not an MRCLAM dataset folder",
                         path=str(folder))
    if robot not in robots:
        raise InputError(f"no robot {robot} here (robots found: "
                         f"{', '.join(map(str, robots)) or 'none'})", path=str(folder),
                         key="robot")
    b2s, lm_s, lm_xy = read_subjects(folder)
    lm_set = set(int(s) for s in lm_s)
    robot_subjects = set(s for s in b2s.values() if s not in lm_set)

    data = {n: _read_robot(folder, n) for n in robots}
    b_off = opts["range_offset_m"]
    for _, mea_n, _ in data.values():
        if opts["range_is_depth"]:
            # a depth at |bearing| >= 90° is no camera sighting: left for the check below
            front = np.abs(mea_n[:, 3]) < np.pi / 2
            mea_n[front, 2] = depth_to_range(mea_n[front, 2], mea_n[front, 3])
        mea_n[:, 2] -= b_off                   # a range now <= 0 is dropped below
    notes_depth = []
    if opts["range_is_depth"]:
        notes_depth.append("ranges: the logged depth along the camera axis converted to "
                           "distance, depth / cos(bearing) (range_is_depth=1)")
    if b_off:
        notes_depth.append(f"ranges: the camera's range offset {b_off:g} m subtracted "
                           "(range_offset_m)")
    # erratum check over every robot's landmark sightings
    sightings: dict[int, list] = {}
    for n, (_, mea, gt) in data.items():
        subj = np.array([b2s.get(int(b), -1) for b in mea[:, 1]], int)
        sel = np.isin(subj, list(lm_set)) & (mea[:, 0] >= gt[0, 0]) & (mea[:, 0] <= gt[-1, 0])
        if not np.any(sel):
            continue
        P = _interp_pose(gt, mea[sel, 0])
        a = P[:, 2] + mea[sel, 3]
        pts = np.stack([P[:, 0] + mea[sel, 2] * np.cos(a), P[:, 1] + mea[sel, 2] * np.sin(a)], 1)
        for s in np.unique(subj[sel]):
            sightings.setdefault(int(s), []).append(pts[subj[sel] == s])
    sightings = {s: np.concatenate(v) for s, v in sightings.items()}
    swaps = detect_swaps(sightings, lm_s, lm_xy, opts["erratum_tol_m"])
    notes = list(notes_depth)
    lm_xy = lm_xy.copy()
    for a, b, before, after in swaps:
        verb = "swapped back" if opts["fix_erratum"] else "NOT fixed (fix_erratum=0)"
        notes.append(f"erratum: Landmark_Groundtruth rows of subjects {a} and {b} are swapped "
                     f"(sightings miss by {before:.2f} m median; {after:.2f} m after the swap); "
                     f"{verb}")
        if opts["fix_erratum"]:
            ia, ib = int(np.flatnonzero(lm_s == a)[0]), int(np.flatnonzero(lm_s == b)[0])
            lm_xy[[ia, ib]] = lm_xy[[ib, ia]]

    odo, mea, gt = data[robot]
    t_start = float(gt[0, 0])
    t_end = float(min(odo[-1, 0], gt[-1, 0]))
    counts = {"odometry_samples": int(len(odo)), "measurements": int(len(mea)),
              "groundtruth_rows": int(len(gt))}
    subj = np.array([b2s.get(int(b), -1) for b in mea[:, 1]], int)
    is_robot = np.isin(subj, list(robot_subjects))
    unknown = subj < 0
    counts["dropped_other_robots"] = int(np.sum(is_robot))
    counts["dropped_unknown_barcodes"] = int(np.sum(unknown))
    counts["unknown_barcodes"] = sorted(set(int(b) for b in mea[unknown, 1]))
    ok = ~is_robot & ~unknown
    bad = ok & ~((mea[:, 2] > 0) & (np.abs(mea[:, 3]) <= np.pi))
    counts["dropped_invalid"] = int(np.sum(bad))
    ok &= ~bad
    if opts["range_is_depth"]:
        bad = ok & ~(np.abs(mea[:, 3]) < np.pi / 2)
        counts["dropped_invalid"] += int(np.sum(bad))
        ok &= ~bad
    outside = ok & ((mea[:, 0] <= t_start) | (mea[:, 0] > t_end))
    counts["dropped_outside_groundtruth"] = int(np.sum(outside))
    ok &= ~outside
    m = mea[ok]
    ms = subj[ok]
    counts["landmark_sightings"] = int(len(m))

    if odo[0, 0] > t_start:
        raise InputError(f"odometry starts at {odo[0, 0]} s, after the first ground-truth "
                         f"pose at {t_start} s", path=str(folder / f"Robot{robot}_Odometry.dat"))
    cal = resolve_scales(odo, m[:, [0, 2, 3]], opts)
    counts["calibration"] = cal
    if cal.get("estimated"):
        est = ", ".join(f"{k} {cal[k]:g}" for k in cal["estimated"])
        notes.append(f"odometry model from the log (no ground truth): {est} "
                     f"({cal.get('turning_inliers', 0)} feature pairs through turns)")
    executed = response(odo, cal["odom_lag_s"], cal["odom_tau_s"])
    # with a dead time nothing acts before the first command does
    odo = (np.vstack([[odo[0, 0], 0.0, 0.0], executed]) if cal["odom_lag_s"] > 0
           else executed)
    cuts = fill_cuts(np.unique(m[:, 0]), t_start, t_end, opts["max_odom_interval_s"])
    grid, idx = hold_grid(odo[:, 0], cuts, t_start, t_end)
    dt = np.diff(grid)
    v, w = odo[idx, 1] * cal["v_scale"], odo[idx, 2] * cal["omega_scale"]
    v = v * turn_speed_factor(odo[idx, 2], cal["v_turn_coef"])
    w = w + cal["curvature_rad_m"] * v / cal["v_scale"]     # κ per metre of command
    s, dth = v * dt, w * dt
    deltas = arc_increment(s, dth)
    period = float(np.median(np.diff(odo[:, 0])))
    sv = opts["sigma_v_mps"] + opts["sigma_v_frac"] * np.abs(v)
    # per-sample stds scaled to the step: variance ∝ dt
    Qu = np.zeros((len(dt), 2, 2))
    Qu[:, 0, 0] = (sv * period) ** 2 * dt / period
    sw = opts["sigma_omega_radps"] + cal["sigma_omega_frac"] * np.abs(w)
    Qu[:, 1, 1] = (sw * period) ** 2 * dt / period
    J = arc_increment_jac(s, dth)
    Q = J @ Qu @ J.transpose(0, 2, 1)
    odoms = merge_steps(grid, deltas, Q, cuts, floor_cov=np.diag([1e-8, 1e-8, 1e-8]))
    counts["odom_records"] = len(odoms)

    obs = [Obs(float(t), float(r), float(b), int(sj) if known_ids else None)
           for (t, _, r, b), sj in zip(m, ms)]
    records = params_from(SLAM_DEFAULTS) + merge_by_time(odoms, obs)
    # the true subject per OBS in record order, to score an unknown-ids run's decisions
    subj_of = {id(o): int(sj) for o, sj in zip(obs, ms)}
    obs_ids = None if known_ids else np.array(
        [subj_of[id(r)] for r in records if isinstance(r, Obs)], dtype=np.int64)
    gsel = (gt[:, 0] >= t_start) & (gt[:, 0] <= t_end)
    truth = GroundTruth(gt[gsel, 0], gt[gsel, 1:3], gt[gsel, 3], lm_s.copy(), lm_xy, "vicon")
    if not swaps:
        notes.append("erratum check: no swapped landmark rows found")
    return Dataset("mrclam", str(folder), records, truth, t_start, gt[0, 1:4].copy(),
                   slam_defaults=dict(SLAM_DEFAULTS),
                   slam_defaults_known=dict(SLAM_DEFAULTS_KNOWN), counts=counts,
                   notes=tuple(notes),
                   duration_s=t_end - t_start, distance_m=float(np.sum(np.abs(s))),
                   obs_ids=obs_ids)
