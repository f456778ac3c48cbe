"""Shared by the tests of the filter's self-calibration states (range bias and
scale, turn and speed scale) and its forms (invariant): noisy sightings of known landmarks, a filter whose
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


def circling_drive(rng, e, L, steps, step_truth, max_range=5.0, sight=observe):
    """Drive filter ``e`` (known ids) round a circle among landmarks ``L``: logged
    increments (0.1, 0, 0.04 sin(k/40) + 0.03) with noise Q = diag(1e-4, 2.5e-5, 1e-4),
    the truth moved by ``step_truth(x, d, w)``; every third step, ``sight(rng, L, x,
    vis)`` of the landmarks within ``max_range`` and ±0.6 rad (a ±34° camera).

    Returns (e, final pose error with the heading wrapped)."""
    from slamnav.types import Odom
    x = np.zeros(3)
    Q = np.diag([1e-4, 2.5e-5, 1e-4])
    for k in range(steps):
        d = np.array([0.1, 0.0, 0.04 * np.sin(k / 40.0) + 0.03])
        w = rng.multivariate_normal(np.zeros(3), Q)
        x = step_truth(x, d, w)
        e.predict(Odom(k * 0.1, d, Q))
        if k % 3:
            continue
        dx = L - x[:2]
        vis = np.flatnonzero((np.hypot(dx[:, 0], dx[:, 1]) < max_range) & (np.abs(wrap_angle(
            np.arctan2(dx[:, 1], dx[:, 0]) - x[2])) < 0.6))
        e.update(k * 0.1, sight(rng, L, x, vis), ids=vis.tolist())
    err = e.pose - x
    err[2] = wrap_angle(err[2])
    return e, err


def check_update_against_dense(e, slots, zp, H, rng, atol=1e-12):
    """``e._predict_obs(slots)`` against the dense zp and H (2k, N), then one
    ``_correct`` against the dense gain P Hᵀ S⁻¹ (the lower triangle of P poisoned
    first: the kernels read the upper one only)."""
    from slamnav.geometry import wrap_angle as _w
    N = e._N
    P = e._P[:N, :N].copy()
    k = len(slots)
    S = H @ P @ H.T + np.kron(np.eye(k), e.R)
    zp2, S2, _, _ = e._predict_obs(slots)
    assert np.allclose(zp2, zp, atol=atol)
    for q in range(k):
        assert np.allclose(S2[q], S[2 * q:2 * q + 2, 2 * q:2 * q + 2], atol=atol)
    z = zp + rng.normal(0, [0.1, 0.02], zp.shape)
    nu = (z - zp).ravel()
    nu[1::2] = _w(nu[1::2])
    K = P @ H.T @ np.linalg.inv(S)
    x_ref, P_ref = e._x[:N] + K @ nu, P - K @ S @ K.T
    if not e.settings.joseph:
        il = np.tril_indices(N, -1)
        keep = (il[0] < 3) & (il[1] < 3)
        e._P[il[0][~keep], il[1][~keep]] = 1e6
        e._lower_ok = False
    e._correct(z, [(q, int(s), 0.0) for q, s in enumerate(slots)])
    e._mirror()
    assert np.allclose(e._x[:N], x_ref, atol=max(atol, 1e-11))
    assert np.allclose(e._P[:N, :N], P_ref, atol=max(atol, 1e-11))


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
