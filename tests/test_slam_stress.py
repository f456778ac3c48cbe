"""No crash, ever (issue 13 item 1): long runs keep P symmetric PSD; a bad step is skipped.

The MRCLAM failure (batch update, FEJ on by the loader's default, a pure-rotation ODOM
with var_y ≈ 1e-7 then two sightings: "innovation covariance is not positive definite")
had two causes, both in the FEJ linearisation:

* the FEJ prediction Jacobian adds the last update's correction c back, which feeds
  ~|c|² P_θθ into the position covariance; with P_θθ > 1 rad² that loop diverged
  (P ~ 1e15 after ~2,400 steps of the blind wander below, then S lost PD numerically);
* a landmark's first estimate can end up under the robot's current estimate: the FEJ
  Jacobian there is unbounded (1/d → inf: NaN, or ZeroDivisionError in numba).

Both are fixed in ekf.py / the kernels; every factorisation is also checked before x
or P are written, and a failed update is skipped and counted.
"""

import math
import warnings

import numpy as np
import pytest

from kernel_refs import NB
from slamnav.config.slam import SlamSettings
from slamnav.slam import EkfSlam, run_slam
from slamnav.types import Obs, Odom

KERNELS = ["numpy"] + (["numba"] if NB is not None else [])
#: (update, form): form False = the standard EKF, True = FEJ, "invariant" = the
#: right-invariant form
CASES = [(u, f) for u in ("batch", "sequential") for f in (False, True, "invariant")]


def _check_psd(ekf):
    P = np.array(ekf.cov)
    assert np.array_equal(P, P.T)
    ev = np.linalg.eigvalsh(P)
    assert ev[0] >= -1e-9 * max(1.0, ev[-1]), (ev[0], ev[-1])
    assert np.isfinite(ekf.state).all()
    return ev[0] / max(ev[-1], 1e-300)


def _blind_wander(seed, update, fej, kernels, steps=2600):
    """The repro: half the steps pure rotations (var_y 1e-7), a small field of
    landmarks left behind, so the heading becomes unknown (σθ > 1 rad) between
    sightings. Failed at step 1,516-2,440 (seeds 0, 2, 5) with the batch FEJ update."""
    rng = np.random.default_rng(seed)
    lm = rng.uniform(-3, 3, (8, 2))
    ekf = EkfSlam(SlamSettings(association="known", sigma_range_m=0.15,
                               sigma_bearing_rad=0.035, fej=fej, update=update,
                               kernels=kernels))
    pose = np.zeros(3)
    for k in range(steps):
        if rng.random() < 0.5:
            d = np.array([0.0, 0.0, rng.normal(0, 0.1)])
            cov = np.diag([1e-8, 1e-7, (2 * abs(d[2])) ** 2 + 1e-8])
        else:
            d = np.array([rng.uniform(0, 0.1), 0, rng.normal(0, 0.05)])
            cov = np.diag([1e-4, 1e-7, 1e-3])
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose = np.array([pose[0] + c * d[0] - s * d[1], pose[1] + s * d[0] + c * d[1],
                         pose[2] + d[2]])
        ekf.predict(Odom(k * 0.1, d + rng.multivariate_normal(np.zeros(3), cov), cov))
        rel = lm - pose[:2]
        r = np.hypot(rel[:, 0], rel[:, 1])
        b = (np.arctan2(rel[:, 1], rel[:, 0]) - pose[2] + np.pi) % (2 * np.pi) - np.pi
        vis = np.flatnonzero((np.abs(b) < 0.6) & (r < 6))
        if vis.size:
            z = np.column_stack([np.abs(r[vis] + rng.normal(0, .15, vis.size)),
                                 b[vis] + rng.normal(0, .035, vis.size)])
            ekf.update(k * 0.1 + 0.05, z, ids=vis.tolist())
        if k % 100 == 0:
            _check_psd(ekf)
    _check_psd(ekf)
    return ekf


@pytest.mark.parametrize("kernels", KERNELS)
@pytest.mark.parametrize("seed", [0, 2, 5])
def test_fej_batch_blind_wander_no_longer_diverges(seed, kernels):
    with warnings.catch_warnings():
        warnings.simplefilter("error")              # no skipped update either
        ekf = _blind_wander(seed, "batch", True, kernels)
    assert ekf.counts["updates_skipped"] == 0
    assert ekf.counts["fej_standard"] > 0           # the regime that diverged was met
    # blind for long stretches the estimate may be tens of metres off, but it no
    # longer runs away (the old code reached ~1e9 m with P ~ 1e15)
    assert np.abs(ekf.pose[:2]).max() < 1e4 and np.sqrt(ekf.pose_cov[0, 0]) < 1e4


def _room_run(seed, update, fej, kernels, min_obs, check_every=500, **extra):
    """MRCLAM-like room (15 × 8 m, 12 landmarks, camera ±31°, ranges ≤ 6 m) driven in
    segments: drive, pure rotation in place (var_y 1e-7), parking at 0.3-0.8 m from a
    landmark with zero-motion ODOMs (covariance 1e-10 I) and repeated sightings, and
    blind stretches (no sightings) that let the heading uncertainty grow. Stops after
    ``min_obs`` fused observations; returns the filter and the worst λmin/λmax."""
    rng = np.random.default_rng(seed)
    lm = np.column_stack([rng.uniform(-7.5, 7.5, 12), rng.uniform(-4, 4, 12)])
    ekf = EkfSlam(SlamSettings(association="known", sigma_range_m=0.15,
                               sigma_bearing_rad=0.035, fej=fej is True,
                               invariant=fej == "invariant", update=update,
                               kernels=kernels, **extra))
    pose = np.zeros(3)
    worst = np.inf
    t, scans, mode, left, target = 0.0, 0, "drive", 0, 0
    noise = rng.standard_normal((4096, 3))
    zn = rng.standard_normal((4096, 2))
    q = 0
    while ekf.counts["matched"] < min_obs:
        if left <= 0:
            mode = rng.choice(["drive", "rotate", "park", "blind"], p=[0.4, 0.25, 0.2, 0.15])
            left = int(rng.integers(5, 60))
            target = int(rng.integers(0, len(lm)))
        left -= 1
        if mode == "park":
            # stand 0.3-0.8 m in front of a landmark, facing it
            rel = lm[target] - pose[:2]
            dist = float(np.hypot(*rel))
            want = math.atan2(rel[1], rel[0])
            turn = (want - pose[2] + np.pi) % (2 * np.pi) - np.pi
            step = max(0.0, min(0.2, dist - rng.uniform(0.3, 0.8)))
            if abs(turn) > 0.1:
                d = np.array([0.0, 0.0, float(np.clip(turn, -0.3, 0.3))])
                cov = np.diag([1e-8, 1e-7, (2 * abs(d[2])) ** 2 + 1e-8])
            elif step > 0:
                d = np.array([step, 0.0, 0.0])
                cov = np.diag([(0.05 * step) ** 2 + 1e-8, 1e-7, 1e-6])
            else:
                d = np.zeros(3)
                cov = np.eye(3) * 1e-10                  # near-singular: standing still
        elif mode == "rotate":
            d = np.array([0.0, 0.0, 0.08 * (1 if left % 7 else -1)])
            cov = np.diag([1e-8, 1e-7, (2 * 0.08) ** 2 + 1e-8])
        else:
            if abs(pose[0]) > 6.5 or abs(pose[1]) > 3.2:      # back into the room
                want = math.atan2(-pose[1], -pose[0])
                w = float(np.clip((want - pose[2] + np.pi) % (2 * np.pi) - np.pi, -0.4, 0.4))
            else:
                w = 0.1 * float(noise[q % 4096, 2])
            d = np.array([0.04 * math.cos(w / 2), 0.04 * math.sin(w / 2), w])
            cov = np.diag([(0.05 * 0.04) ** 2 + 1e-8, 1e-7, (2 * abs(w)) ** 2 + 1e-6])
        sd = np.sqrt(np.diag(cov))
        dn = d + sd * noise[q % 4096]
        q += 1
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pose = np.array([pose[0] + c * dn[0] - s * dn[1], pose[1] + s * dn[0] + c * dn[1],
                         pose[2] + dn[2]])
        t += 0.2
        ekf.predict(Odom(t, d, cov))
        if mode == "blind":
            continue
        rel = lm - pose[:2]
        r = np.hypot(rel[:, 0], rel[:, 1])
        b = (np.arctan2(rel[:, 1], rel[:, 0]) - pose[2] + np.pi) % (2 * np.pi) - np.pi
        vis = np.flatnonzero((np.abs(b) < 0.54) & (r < 6.0) & (r > 0.2))
        if vis.size == 0:
            continue
        e = zn[(q + np.arange(vis.size)) % 4096]
        z = np.column_stack([np.abs(r[vis] + 0.15 * e[:, 0]), b[vis] + 0.035 * e[:, 1]])
        ekf.update(t, z, vis.tolist())
        scans += 1
        if scans % check_every == 0:
            worst = min(worst, _check_psd(ekf))
    worst = min(worst, _check_psd(ekf))
    return ekf, worst


def _stress(kernels, per_case):
    total = 0
    for i, (update, fej) in enumerate(CASES):
        ekf, worst = _room_run(100 + i, update, fej, kernels, per_case)
        assert ekf.counts["updates_skipped"] == 0, (update, fej, ekf.skipped[:3])
        assert worst > -1e-9
        total += ekf.counts["matched"]
    return total


@pytest.mark.slow
@pytest.mark.skipif(NB is None, reason="numba not installed")
def test_million_updates_compiled_keep_P_symmetric_psd():
    # 6 cases (batch/sequential × standard/FEJ/invariant) × 170,000 fused observations
    assert _stress("numba", 170_000) >= 1_000_000


def test_numpy_twin_keeps_P_symmetric_psd():
    assert _stress("numpy", 3_000) >= 18_000


@pytest.mark.parametrize("update,fej", [("batch", "invariant"), ("sequential", False)])
def test_scale_states_and_their_gauge_keep_the_whole_P_psd(update, fej):
    """The same room with a range bias, both scales and the gauge (a Cholesky of P and
    a rank-one addition after every scan): the whole covariance, calibration states
    included, stays symmetric PSD and no update or gauge step is skipped; the truth
    has no scale error and the split stays even at 0.98. (Without the gauge it went to
    1.14 / 0.84; under FEJ every scale state ran away, range 0.40-0.78, so FEJ with
    them is refused.)"""
    ekf, worst = _room_run(7, update, fej, "numpy", 2_000, check_every=100,
                           range_bias_std_m=0.3, range_scale_std=0.05,
                           speed_scale_std=0.05)
    assert worst > -1e-9
    assert ekf.counts["updates_skipped"] == 0 and ekf.counts["gauge_skipped"] == 0
    ekf._mirror()
    P = ekf._P[:ekf._N, :ekf._N]
    assert np.array_equal(P, P.T) and np.isfinite(ekf._x[:ekf._N]).all()
    ev = np.linalg.eigvalsh(P)
    assert ev[0] > 0, ev[0]
    (k, sk), (kv, sv) = ekf.range_scale, ekf.speed_scale
    assert abs(k - kv) < 1e-9 and sk > 0.05 / math.sqrt(2) - 1e-3
    assert abs(k - 1.0) < 2 * sk
    with pytest.raises(ValueError, match="fej cannot be used with range_scale_std"):
        SlamSettings(fej=True, range_scale_std=0.05)


# --- the guard: a failed factorisation skips the update, never a traceback ---------------

def _landmark_under_robot(kernels, update, joseph):
    """A filter whose only landmark estimate sits on the sensor: H = inf there."""
    ekf = EkfSlam(SlamSettings(association="known", kernels=kernels, update=update,
                               joseph=joseph, initial_pose_std=(0.1, 0.1, 0.05)))
    ekf.update(0.0, np.array([[2.0, 0.1], [3.0, -0.2]]), [1, 2])
    ekf.predict(Odom(1.0, np.array([0.1, 0.0, 0.02]), np.diag([1e-4, 1e-4, 1e-5])))
    ekf._x[3:5] = ekf._x[:2]          # landmark 1 on the robot (no valid log does this)
    return ekf


@pytest.mark.parametrize("kernels", KERNELS)
@pytest.mark.parametrize("update,joseph", [("batch", False), ("sequential", False),
                                           ("batch", True)])
def test_failed_update_is_skipped_counted_and_leaves_the_state(kernels, update, joseph):
    ekf = _landmark_under_robot(kernels, update, joseph)
    ekf._flush()
    x0, P0 = ekf.state.copy(), np.array(ekf.cov).copy()
    with pytest.warns(RuntimeWarning, match="skipped"):
        d = ekf.update(1.0, np.array([[2.0, 0.1], [3.0, -0.2]]), [1, 2])
    assert [x.kind for x in d] == ["matched", "matched"]
    if update == "batch":             # the whole scan is one update
        assert ekf.counts["updates_skipped"] == 1 and ekf.counts["obs_skipped"] == 2
        assert np.array_equal(ekf.state, x0)
        assert np.array_equal(np.array(ekf.cov), P0)
    else:                             # only the bad observation's update
        assert ekf.counts["updates_skipped"] == 1 and ekf.counts["obs_skipped"] == 1
        assert not np.array_equal(ekf.state, x0)
    assert np.isnan(ekf.nis[-2]) and len(ekf.skipped) == 1
    _check_psd(ekf)
    # and the filter goes on
    ekf.predict(Odom(2.0, np.array([0.1, 0.0, 0.0]), np.diag([1e-4, 1e-4, 1e-5])))
    ekf.update(2.0, np.array([[2.9, -0.2]]), [2])
    assert ekf.counts["updates_skipped"] == 1


def test_run_slam_reports_skipped_updates_in_the_summary(monkeypatch):
    from slamnav.slam import ekf as ekf_mod
    calls = {"n": 0}
    real = ekf_mod.EkfSlam._correct

    def flaky(self, z, pairs):
        # the 3rd scan's factorisation fails (as S not PD would)
        calls["n"] += 1
        if calls["n"] == 3:
            def boom(*a, **k):
                raise np.linalg.LinAlgError("innovation covariance is not positive definite")
            kb = self._kb
            try:
                self._kb = type("B", (), {k: getattr(kb, k) for k in kb.__slots__})()
                self._kb.fused_update_upper = boom
                return real(self, z, pairs)
            finally:
                self._kb = kb
        return real(self, z, pairs)

    monkeypatch.setattr(ekf_mod.EkfSlam, "_correct", flaky)
    recs = []
    for k in range(6):
        recs.append(Odom(float(k), np.array([0.1, 0.0, 0.0]), np.diag([1e-4, 1e-4, 1e-5])))
        recs += [Obs(float(k), 2.0 - 0.1 * k, 0.1, 1), Obs(float(k), 3.0 - 0.1 * k, -0.2, 2)]
    with pytest.warns(RuntimeWarning, match="skipped"):
        run = run_slam(recs, SlamSettings(association="known", kernels="numpy"))
    assert run.summary["counts"]["updates_skipped"] == 1
    assert run.summary["counts"]["obs_skipped"] == 2
    assert len(run.summary["skipped_updates"]) == 1
    assert "t=3" in run.summary["skipped_updates"][0]     # the 3rd update (t=0 only adds)
    assert math.isfinite(run.summary["mean_nis"])
