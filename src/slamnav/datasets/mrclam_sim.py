"""Simulated recordings in MRCLAM's file format, to test the loader on scales it cannot know.

:func:`write_mrclam_like` writes a folder the MRCLAM loader reads like a real one
(``Barcodes.dat``, ``Landmark_Groundtruth.dat``, ``Robot1_{Odometry,Measurement,
Groundtruth}.dat``, 0.02 s grid): one robot drives between random waypoints in a
15 × 8 m room with 15 tubes (one pair ``close_pair_m`` apart, as tubes 6 and 7 of the real
lab), its camera sees ±31° from ``min_range_m`` to ``max_range_m``, other robots drive
around, hide tubes behind them and are sighted themselves (with their own barcodes,
which the loader drops). The odometry file holds the COMMANDS; the robot actually moves
at ``omega_scale`` × the commanded turn rate and ``v_scale`` × the commanded speed (plus
noise), ``odom_lag_s`` after the command's stamp, through a first-order response with
time constant ``drive_tau_s``, losing ``v_turn_coef`` · |ω| of its speed in turns (as
MRCLAM's robots do) and turning ``curvature_rad_m`` per metre driven (unequal wheels),
none of which the file says. Range noise is heavy-tailed: Gaussian
plus a fraction ``gross_frac`` of gross errors (uniform ±``gross_m``). With
``range_is_depth`` the logged "range" is the depth along the camera axis, as MRCLAM's
camera logs it, and ``range_offset_m`` is a constant range error of the camera.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..geometry import wrap_angle

__all__ = ["write_mrclam_like", "write_drawn", "SIM_DEFAULTS", "STUDY_DRAWS"]

SIM_DEFAULTS = {
    "duration_s": 600.0,
    "omega_scale": 0.9,          # actual / commanded turn rate (unknown to the loader)
    "v_scale": 1.0,              # actual / commanded speed
    "room": (15.0, 8.0),
    "n_landmarks": 15,
    "close_pair_m": 0.7,
    "min_spacing_m": 1.5,
    "fov_rad": math.radians(31.0),
    "max_range_m": 5.0,
    # the camera's near limit: the shortest range logged in Datasets 1 and 2 is
    # 0.93-1.06 m on each of the ten robots (none closer; 0.3 m before this was measured)
    "min_range_m": 1.0,
    "frame_s": 0.2,              # camera frame period
    "p_detect": 0.8,
    "sigma_range_m": 0.05,       # + 2 % of the range
    "sigma_bearing_rad": 0.01,
    "gross_frac": 0.03,
    "gross_m": 1.5,
    "n_other_robots": 2,
    "robot_radius_m": 0.17,
    "sigma_v_frac": 0.05,        # actual speed noise, fraction of the command (per 1 s)
    "sigma_omega_frac": 0.05,
    "odom_lag_s": 0.0,           # a command acts this long after its time stamp
    "drive_tau_s": 0.0,          # first-order response of the drive to the commands
    "v_turn_coef": 0.0,          # speed lost in turns: v·max(0, 1 - c·|ω|)
    # a turn of this many rad per metre driven that the commands do not give (unequal
    # wheels; MRCLAM's robots, against Vicon, straight: -0.02…-0.07)
    "curvature_rad_m": 0.0,
    # 1 = log the depth along the camera axis, distance × cos(bearing), as MRCLAM's
    # camera does (a range from the barcode's apparent size); 0 = the distance
    "range_is_depth": 1.0,
    # the camera's constant range error (its size calibration), added to the distance
    "range_offset_m": 0.0,
}

#: Options drawn per seed in the simulated study (``benchmarks/bench_mrclam_sim.py``,
#: ``slamnav sweep --kind mrclam-sim``): key -> (low, high) of a uniform draw
STUDY_DRAWS = {"omega_scale": (0.75, 1.12), "v_scale": (0.9, 1.1), "odom_lag_s": (0.0, 0.4),
               # drive response and speed lost in turns, around what MRCLAM's robots show
               "drive_tau_s": (0.0, 0.5), "v_turn_coef": (0.9, 1.4),
               # the camera's range offset: MRCLAM's robots show +0.09..+0.22 m
               "range_offset_m": (0.0, 0.25)}

_DT = 0.02


def _layout(rng, o):
    W, H = o["room"]
    m = 1.0
    pts = []
    while len(pts) < o["n_landmarks"] - 1:
        p = rng.uniform([m, m], [W - m, H - m])
        if all(np.hypot(*(p - q)) >= o["min_spacing_m"] for q in pts):
            pts.append(p)
    a = rng.uniform(0, 2 * np.pi)
    pts.append(pts[0] + o["close_pair_m"] * np.array([math.cos(a), math.sin(a)]))
    return np.array(pts)


def _drive(rng, o, start, n):
    """Commanded (v, ω) and the true poses of a waypoint-following robot."""
    W, H = o["room"]
    x = np.array(start, float)
    cmd = np.zeros((n, 2))
    poses = np.zeros((n, 3))
    wp = rng.uniform([1, 1], [W - 1, H - 1])
    # command error: a slowly varying (1 s correlated) multiplicative noise
    ev = ew = 0.0
    a = math.exp(-_DT / 1.0)
    qv = o["sigma_v_frac"] * math.sqrt(1 - a * a)
    qw = o["sigma_omega_frac"] * math.sqrt(1 - a * a)
    lag = int(round(o["odom_lag_s"] / _DT))
    g = 1.0 - math.exp(-_DT / o["drive_tau_s"]) if o["drive_tau_s"] > 0 else 1.0
    ve = we = 0.0                                   # what the drive executes
    for k in range(n):
        poses[k] = x
        d = wp - x[:2]
        if np.hypot(*d) < 0.3:
            wp = rng.uniform([1, 1], [W - 1, H - 1])
            d = wp - x[:2]
        err = wrap_angle(math.atan2(d[1], d[0]) - x[2])
        w = float(np.clip(1.5 * err, -0.6, 0.6))
        v = 0.15 * max(0.0, math.cos(err)) ** 4
        cmd[k] = (v, w)
        ev = a * ev + qv * rng.standard_normal()
        ew = a * ew + qw * rng.standard_normal()
        v, w = cmd[k - lag] if k >= lag else (0.0, 0.0)
        ve, we = ve + g * (v - ve), we + g * (w - we)
        v, w = ve * max(0.0, 1.0 - o["v_turn_coef"] * abs(we)), we
        va, wa = v * o["v_scale"] * (1 + ev), w * o["omega_scale"] * (1 + ew)
        wa += o["curvature_rad_m"] * va
        x = x + np.array([va * math.cos(x[2] + 0.5 * wa * _DT) * _DT,
                          va * math.sin(x[2] + 0.5 * wa * _DT) * _DT, wa * _DT])
        x[2] = wrap_angle(x[2])
    return cmd, poses


def _others(rng, o, n):
    """Other robots: circles around random centres, (m, n, 2)."""
    W, H = o["room"]
    t = np.arange(n) * _DT
    out = []
    for _ in range(int(o["n_other_robots"])):
        c = rng.uniform([3, 2.5], [W - 3, H - 2.5])
        rad = rng.uniform(0.8, 2.0)
        w = rng.choice([-1, 1]) * 0.1 / rad
        ph = rng.uniform(0, 2 * np.pi)
        out.append(np.stack([c[0] + rad * np.cos(ph + w * t), c[1] + rad * np.sin(ph + w * t)],
                            axis=1))
    return np.array(out).reshape(-1, n, 2)


def write_mrclam_like(folder, rng: np.random.Generator, **options) -> dict:
    """Write one simulated robot's recording in MRCLAM's format.

    Parameters
    ----------
    folder : str or Path
        Created if missing; its MRCLAM files are overwritten.
    rng : numpy.random.Generator
        The only source of randomness.
    **options
        Overrides of :data:`SIM_DEFAULTS`.

    Returns
    -------
    dict
        The settings used plus counts (sightings, gross errors, occluded).
    """
    o = dict(SIM_DEFAULTS)
    unknown = set(options) - set(o)
    if unknown:
        raise ValueError(f"unknown option(s): {sorted(unknown)}")
    o.update(options)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    n = int(round(o["duration_s"] / _DT)) + 1
    lm = _layout(rng, o)
    W, H = o["room"]
    start = (W / 2, H / 2, rng.uniform(-np.pi, np.pi))
    cmd, poses = _drive(rng, o, start, n)
    others = _others(rng, o, n)
    t = np.arange(n) * _DT
    # subjects: 1..(1 + others) robots, then landmarks; barcodes arbitrary distinct
    n_rob = 1 + others.shape[0]
    subj_lm = np.arange(n_rob + 1, n_rob + 1 + len(lm))
    barcode = {s: 5 + 7 * s for s in range(1, n_rob + 1 + len(lm))}
    rows, counts = [], {"gross": 0, "occluded": 0}
    frame = max(1, int(round(o["frame_s"] / _DT)))
    for k in range(0, n, frame):
        x = poses[k]
        targets = [(s, lm[i]) for i, s in enumerate(subj_lm)]
        targets += [(r + 2, others[r, k]) for r in range(others.shape[0])]
        for s, p in targets:
            d = p - x[:2]
            rng_true = float(np.hypot(*d))
            b = wrap_angle(math.atan2(d[1], d[0]) - x[2])
            if rng_true > o["max_range_m"] or abs(b) > o["fov_rad"] \
                    or rng_true < o["min_range_m"]:
                continue
            # occluded by another robot nearer on the line of sight
            blocked = False
            for r in range(others.shape[0]):
                if s == r + 2:
                    continue
                q = others[r, k] - x[:2]
                along = float(q @ d) / rng_true
                if 0 < along < rng_true and abs(q[0] * d[1] - q[1] * d[0]) / rng_true \
                        < o["robot_radius_m"]:
                    blocked = True
            if blocked:
                counts["occluded"] += 1
                continue
            if rng.random() > o["p_detect"]:
                continue
            sr = o["sigma_range_m"] + 0.02 * rng_true
            z_r = rng_true + sr * rng.standard_normal()
            if rng.random() < o["gross_frac"]:
                z_r = rng_true + rng.uniform(-o["gross_m"], o["gross_m"])
                counts["gross"] += 1
            z_r += o["range_offset_m"]
            if o["range_is_depth"]:
                z_r *= math.cos(b)
            z_r = max(z_r, 0.3)
            z_b = wrap_angle(b + o["sigma_bearing_rad"] * rng.standard_normal())
            rows.append((t[k], barcode[s], z_r, z_b))
    counts["sightings"] = len(rows)
    np.savetxt(folder / "Robot1_Odometry.dat", np.column_stack([t, cmd]),
               fmt=["%.2f", "%.6f", "%.6f"])
    np.savetxt(folder / "Robot1_Groundtruth.dat", np.column_stack([t, poses]),
               fmt=["%.2f", "%.6f", "%.6f", "%.6f"])
    np.savetxt(folder / "Robot1_Measurement.dat", np.array(rows).reshape(-1, 4),
               fmt=["%.2f", "%d", "%.4f", "%.5f"])
    np.savetxt(folder / "Barcodes.dat", np.array(sorted(barcode.items())), fmt="%d")
    np.savetxt(folder / "Landmark_Groundtruth.dat",
               np.column_stack([subj_lm, lm, np.full((len(lm), 2), 1e-3)]),
               fmt=["%d", "%.6f", "%.6f", "%.6f", "%.6f"])
    o = {k: (list(v) if isinstance(v, tuple) else v) for k, v in o.items()}
    return {"settings": o, "counts": counts}


def write_drawn(folder, rng: np.random.Generator, draws=None, **options) -> dict:
    """Draw some options uniformly, then write a recording with the same generator.

    The draws are made first, in the order of :data:`SIM_DEFAULTS` (whatever the order
    of ``draws``), so a seed gives the same recording however the study is written down.

    Parameters
    ----------
    folder : str or Path
    rng : numpy.random.Generator
    draws : dict, optional
        Option -> (low, high); default :data:`STUDY_DRAWS`. A key also in
        ``options`` raises.
    **options
        Fixed overrides of :data:`SIM_DEFAULTS`.

    Returns
    -------
    dict
        :func:`write_mrclam_like`'s, plus ``drawn`` (option -> value drawn).
    """
    draws = dict(STUDY_DRAWS if draws is None else draws)
    bad = sorted(set(draws) - set(SIM_DEFAULTS))
    if bad:
        raise ValueError(f"unknown option(s) to draw: {bad}")
    both = sorted(set(draws) & set(options))
    if both:
        raise ValueError(f"option(s) both fixed and drawn: {both}")
    drawn = {k: float(rng.uniform(*draws[k])) for k in SIM_DEFAULTS if k in draws}
    out = write_mrclam_like(folder, rng, **options, **drawn)
    out["drawn"] = drawn
    return out
