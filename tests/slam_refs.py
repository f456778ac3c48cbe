"""Shared by the tests of the filter's self-calibration states (range bias, turn
scale) and its forms (invariant): noisy sightings of known landmarks, a filter whose
landmarks are correlated with the pose, and ``slamnav slam`` on a written event log
with a ``--config`` TOML."""

import json

import numpy as np

from slamnav.geometry import wrap_angle


def observe(rng, L, x, vis, sigma=(0.1, 0.02), range_bias=0.0):
    """Range-bearing sightings (k, 2) of landmarks ``L[vis]`` from pose ``x``: ranges
    ``range_bias`` long, white noise ``sigma`` (ranges drawn first, then bearings)."""
    dx = L[vis] - x[:2]
    return np.c_[np.hypot(dx[:, 0], dx[:, 1]) + range_bias + rng.normal(0, sigma[0], len(vis)),
                 wrap_angle(np.arctan2(dx[:, 1], dx[:, 0]) - x[2]
                            + rng.normal(0, sigma[1], len(vis)))]


def slam_with_config(tmp_path, records, config_text, capsys=None):
    """Write ``records`` and ``config_text``, run ``slamnav slam --association known``.

    Returns (exit code, stderr lines or None without ``capsys``, summary.json or None).
    """
    from slamnav.cli.main import main
    from slamnav.io.eventlog import write_log
    log = tmp_path / "log.txt"
    write_log(log, records)
    cfg = tmp_path / "cfg.toml"
    cfg.write_text(config_text)
    out = tmp_path / "r"
    rc = main(["slam", str(log), "--out", str(out), "-q", "--association", "known",
               "--config", str(cfg)])
    err = capsys.readouterr().err.strip().splitlines() if capsys is not None else None
    summ = out / "summary.json"
    return rc, err, (json.loads(summ.read_text()) if summ.exists() else None)


def correlated_filter(rng, n=6, **settings):
    """An EKF (known ids) with n landmarks seen from a start σ (0.1, 0.1, 0.05), then
    four predictions each followed by sightings of landmarks 0, 2, 4: every block of P
    correlated, deferred predictions flushed, lower triangle mirrored."""
    from slamnav.config.slam import SlamSettings
    from slamnav.slam import EkfSlam
    from slamnav.types import Odom
    e = EkfSlam(SlamSettings(association="known", initial_pose_std=(0.1, 0.1, 0.05),
                             sigma_range_m=0.1, sigma_bearing_rad=0.02, **settings))
    e.update(0.0, np.column_stack([rng.uniform(1, 6, n), rng.uniform(-2, 2, n)]),
             list(range(n)))
    for t in range(4):
        e.predict(Odom(t + 1.0, np.array([0.3, 0.05, 0.3 * (-1) ** t]),
                       np.diag([0.01, 0.02, 0.003])))
        e.update(t + 1.0, np.column_stack([rng.uniform(1, 6, 3), rng.uniform(-1, 1, 3)]),
                 [0, 2, 4])
    e._flush()
    e._mirror()
    return e
