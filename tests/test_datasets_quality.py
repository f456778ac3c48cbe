"""Issue 4 quality targets on the shipped real data: per-robot MRCLAM bounds, car park
landmark management, and the car-park split-reflector merge (a pure function)."""

import numpy as np
import pytest

from slamnav.datasets import load_dataset
from slamnav.datasets.carpark import merge_close
from slamnav.datasets.runner import dataset_settings, run_dataset

from conftest import need  # the shared data-dir helper


_MRCLAM = {}


def mrclam(robot):
    """Robot ``robot`` of Dataset 1 with ids on the OBS, loaded once per worker (the
    filter ignores the ids unless the association is ``known``)."""
    if robot not in _MRCLAM:
        _MRCLAM[robot] = load_dataset("mrclam", need("mrclam_dataset1"), robot=robot,
                                      known_ids=True)
    return _MRCLAM[robot]


# ---------------------------------------------------------------- merge_close

def test_merge_close_joins_a_split_reflector_only():
    # two halves of one reflector 0.2 m apart, and a beacon 3 m away
    a, b = np.array([10.0, 0.1]), np.array([10.0, 0.12])
    z = np.array([a, b, [7.0, -0.3]])
    out = merge_close(z, 1.0)
    assert out.shape == (2, 2)
    pa = a[0] * np.array([np.cos(a[1]), np.sin(a[1])])
    pb = b[0] * np.array([np.cos(b[1]), np.sin(b[1])])
    m = 0.5 * (pa + pb)
    assert np.allclose(out[0], [np.hypot(*m), np.arctan2(m[1], m[0])])
    assert np.allclose(out[1], [7.0, -0.3])


def test_merge_close_chains_and_keeps_far_points():
    z = np.array([[5.0, 0.0], [5.0, 0.15], [5.0, 0.30], [5.0, 1.0]])
    # neighbours 0.75 m apart chain into one group; the last one is ~3.5 m away
    assert merge_close(z, 0.8).shape == (2, 2)
    assert merge_close(z, 0.5).shape == (4, 2)
    assert np.array_equal(merge_close(z[:1], 1.0), z[:1])


def test_carpark_loader_merges_split_detections():
    on = load_dataset("car-park", need("acfr_carpark"))
    off = load_dataset("car-park", need("acfr_carpark"), merge_within_m=0.0)
    # measured: 72 detections merged away on the shipped log
    assert on.counts["merged_split_detections"] >= 60
    assert off.n_obs - on.n_obs == on.counts["merged_split_detections"]
    assert off.counts["merged_split_detections"] == 0


@pytest.mark.slow
def test_carpark_fewer_spurious_landmarks():
    """Merging split reflectors and provisional landmarks (confirm_after=3).

    Measured: 29 landmarks (was 37), 13 of 15 beacons matched within 1.5 m, RMS 1.33 m
    (was 1.50; dead reckoning 2.13), final 3.1 m (was 4.6; DR 7.3).
    """
    ds = load_dataset("car-park", need("acfr_carpark"))
    m = run_dataset(ds, dataset_settings(ds)).metrics
    assert m["landmarks_mapped"] <= 32
    assert m["landmarks_matched"] >= 12
    assert m["ate_rmse_m"] < 0.8 * m["dead_reckoning"]["ate_rmse_m"]
    assert m["final_position_error_m"] < 0.6 * m["dead_reckoning"]["final_position_error_m"]


# ---------------------------------------------------------------- MRCLAM per robot

def test_mrclam_omega_scale_improves_dead_reckoning():
    """The robots turn ~10 % less than commanded; a scale of 0.9 (fitted to Vicon) and
    the default, estimated from the log without Vicon ("auto"), both bring dead
    reckoning closer to Vicon (robot 2, RMS 4.68 -> 2.70 m and 2.94 m)."""
    from slamnav.datasets.runner import dead_reckoning_track
    from slamnav.metrics import trajectory_errors

    errs = {}
    for scale in (1.0, 0.9, "auto"):
        ds = load_dataset("mrclam", need("mrclam_dataset1"), robot=2, omega_scale=scale)
        t, p = dead_reckoning_track(ds)
        _, e, _ = trajectory_errors(t, p, ds.truth.t, ds.truth.poses(), ds.truth.th is not None)
        errs[scale] = float(np.sqrt(np.nanmean(np.square(e))))
    assert errs[0.9] < 0.7 * errs[1.0]
    assert errs["auto"] < 0.7 * errs[1.0]


#: Unknown association with the loader's defaults (ranges converted from the camera's
#: depth, JCBB, tentative landmarks of 2 sightings, provisional for 2 more by the
#: consider update, a bank of 8 hypotheses with near-copies merged; the invariant form
#: with the range and speed scales and their gauge; the drive model), measured
#: 2026-12-18 night: 0.30/0.19/0.14/0.25/0.78 m with 15/15/15/14/15 landmarks (FEJ
#: without the scale states 0.34/0.25/0.13/0.20/0.74 m). (With the ranges as logged
#: robot 5 missed the issue's target: 1.42 m.)
#: Landmarks 6 and 7 stand 0.73 m apart: some decisions are close calls.
@pytest.mark.slow
@pytest.mark.parametrize("robot", [1, 2, 3, 4, 5])
def test_mrclam_unknown_ids_meet_the_target(robot):
    ds = mrclam(robot)
    m = run_dataset(ds, dataset_settings(ds)).metrics
    assert m["association"] == "jcbb"
    assert m["ate_rmse_m"] < 0.7 * m["dead_reckoning"]["ate_rmse_m"]
    assert m["ate_rmse_m"] <= 1.0 and m["landmarks_mapped"] <= 30, m


@pytest.mark.slow
@pytest.mark.parametrize("robot", [1, 2, 3, 4, 5])
def test_mrclam_dataset2_unknown_ids_meet_the_target(robot):
    """Issue 13 target on Dataset 2, which chose none of the association defaults but
    the bank's size (4 or 8 was decided on all three validation sets): ≤ 1.0 m and
    ≤ 30 landmarks for the 15 tubes on every robot (measured 2026-12-18 night, the
    invariant form with the scale states: 0.38/0.11/0.20/0.30/0.29 m with
    17/15/15/15/15 landmarks; 2026-12-17 night with FEJ 0.38/0.31/0.19/0.29/0.28 m;
    with the ranges as logged 0.38/0.18/0.17/0.32/0.28 m with 22/21/19/18/21)."""
    ds = load_dataset("mrclam", need("mrclam_dataset2"), robot=robot)
    res = run_dataset(ds, dataset_settings(ds))
    m = res.metrics
    assert m["association"] == "jcbb" and res.settings.hypotheses == 8
    assert m["ate_rmse_m"] <= 1.0 and m["landmarks_mapped"] <= 30, m
    assert res.run.summary["hypotheses"]["merged"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("robot", [1, 2, 3, 4, 5])
def test_mrclam_known_ids_meet_the_target_on_both_days(robot):
    """Issue 13's known-ids target on both recordings, loader defaults: ATE ≤ 0.5 m and
    median pose NEES ≤ 6 on every robot, well below dead reckoning, every tube mapped.
    Measured 2026-12-18 (night, the range and speed scales with the gauge): D1
    0.22/0.20/0.18/0.22/0.48 m, NEES 1.21/0.82/1.37/2.00/2.15; D2
    0.23/0.08/0.15/0.25/0.31 m, NEES 0.97/0.53/1.44/0.82/1.26. Without the scale states
    robot 2's NEES was 10.3 and 36.4 (its camera reads 5 % long). Dataset 2 set none of
    the drive model's fixed values (v_turn_coef is from Dataset 1's Vicon).

    The range bias the filter finds from each log alone is a property of the robot's
    camera: the two days agree within 0.05 m (measured +0.041/+0.034, −0.003/+0.001,
    +0.052/+0.058, +0.096/+0.126 m) and neither ran away. Robot 5 is left out of that:
    the EKF's first minute on Dataset 1 is linearised at a heading 10–17° off
    (docs/real-data.md, "A range-bias state")."""
    from slamnav.datasets.validation import validation_metrics
    b = []
    for d in ("mrclam_dataset1", "mrclam_dataset2"):
        ds = load_dataset("mrclam", need(d), robot=robot, known_ids=True)
        assert ds.counts["calibration"]["odom_tau_s"] > 0      # estimated from the log
        res = run_dataset(ds, dataset_settings(ds, known_ids=True))
        assert res.settings.range_scale_std > 0 and res.settings.scale_gauge
        m = validation_metrics(res)
        assert m["landmarks_matched"] == 15
        assert m["ate_rmse_m"] <= 0.5 and m["pose_nees_median"] <= 6, (d, m)
        assert m["ate_rmse_m"] < 0.4 * m["dead_reckoning.ate_rmse_m"]
        rb = res.run.summary["range_bias"]
        assert not rb["beyond_prior"] and rb["prior_std_m"] == 0.3
        b.append(rb["estimate_m"])
    if robot != 5:
        assert abs(b[0] - b[1]) < 0.05 and min(b) > -0.02, b


@pytest.mark.slow
def test_mrclam_fej_and_invariant_keep_the_heading_consistent():
    """Robot 5 meets new landmarks after 40 s blind (heading σ ≈ 20°): the standard EKF
    becomes sure of a heading 45° off; FEJ and the invariant form keep the heading NEES
    near its χ²(1) mean. Ranges as logged (measured 2026-12-18: FEJ median 2.2, invariant 0.6,
    standard 1104);
    converted, the default, FEJ gives 3.6: this robot's map then turns −13° about the
    start, against σθ 8.7° (docs/real-data.md)."""
    ds = load_dataset("mrclam", need("mrclam_dataset1"), robot=5, known_ids=True,
                      range_is_depth=0)
    med = {}
    forms = {False: {"fej": False, "invariant": False}, True: {"fej": True},
             "inv": {"invariant": True}}
    for fej, over in forms.items():
        run = run_dataset(ds, dataset_settings(ds, over, known_ids=True)).run
        tr = ds.truth
        th = np.interp(run.times, tr.t, np.unwrap(tr.th))
        e = (run.poses[:, 2] - th + np.pi) % (2 * np.pi) - np.pi
        var = run.pose_covs[:, 2, 2]
        ok = var > 0
        med[fej] = float(np.median(e[ok] ** 2 / var[ok]))
    assert max(med[True], med["inv"]) < 3.0 < 30.0 < med[False]


@pytest.mark.slow
def test_mrclam_misread_ids_are_gated_and_only_they():
    """Dataset 2 robot 3 (known ids): the camera misreads a barcode now and then, and
    the sighting lies metres or tens of degrees from the landmark its id names. The
    loader's gate (χ²(2) 1 − 10⁻⁶) refuses exactly those: every refused sighting is
    ≥ 0.75 m or ≥ 8° from Vicon's prediction for its id, and few gross ones are fused
    (Vicon's own glitches). Fused, they bend the run (measured 2026-12-18: ATE 0.35 →
    0.12 m, pose NEES median 9.99 → 1.84)."""
    from slamnav.datasets.validation import nees_summary, pose_nees
    from slamnav.geometry import wrap_angle
    from slamnav.metrics import ate_rmse
    from slamnav.slam.ekf import EkfSlam
    from slamnav.slam.run import PredictStep, ScanStep, iter_steps

    ds = load_dataset("mrclam", need("mrclam_dataset2"), robot=3, known_ids=True)
    s = dataset_settings(ds, known_ids=True)
    assert s.outlier_gate_prob == 0.999999
    lm = dict(zip(ds.truth.landmark_ids.tolist(), ds.truth.landmarks))
    tt, X = ds.truth.t, ds.truth.poses()
    e = EkfSlam(s)
    gross = []      # (refused, gross against Vicon) per sighting of a mapped landmark
    rows = []
    for st in iter_steps(ds.records):
        if type(st) is PredictStep:
            e.predict(st.odom)
        elif type(st) is ScanStep:
            x = X[min(np.searchsorted(tt, st.t), len(tt) - 1)]
            for d in e.update(st.t, st.z, st.ids):
                if d.kind not in ("matched", "outlier"):
                    continue
                v = lm[st.ids[d.index]] - x[:2]
                er = st.z[d.index, 0] - np.hypot(*v)
                eb = wrap_angle(st.z[d.index, 1] - np.arctan2(v[1], v[0]) + x[2])
                gross.append((d.kind == "outlier", abs(er) > 0.75 or abs(eb) > np.radians(8)))
        else:
            rows.append((st.t, e.pose, e.pose_cov))
    g = np.array(gross)
    assert g[:, 0].sum() >= 5 and g[g[:, 0], 1].all()        # refused: all gross
    assert (g[:, 1] & ~g[:, 0]).sum() <= 3                   # gross but fused: Vicon's
    assert e.counts["outlier"] == g[:, 0].sum()
    t = np.array([r[0] for r in rows])
    P = np.array([r[1] for r in rows])
    C = np.array([r[2] for r in rows])
    ate = ate_rmse(t, P, tt, X)
    nees = nees_summary(pose_nees(t, P, C, ds.truth))["median"]
    assert ate < 0.2 and nees <= 6, (ate, nees)


@pytest.mark.parametrize("key", ["omega_scale", "v_scale"])
def test_mrclam_scale_must_be_positive(key):
    from slamnav.errors import InputError
    with pytest.raises(InputError, match=key):
        load_dataset("mrclam", need("mrclam_dataset1"), robot=1, **{key: 0.0})


@pytest.mark.slow
def test_mrclam_isam2_unknown_ids_survive_an_indeterminate_cholesky():
    """Dataset 2 robot 5, isam2, unknown ids (the bank's decisions): GTSAM's Cholesky
    meets an indeterminate system near x4080 and used to end the run in a traceback;
    the smoother now starts again with QR (measured 0.35 m, 19 landmarks). The ranges
    as logged: the recording as it was when the event was found."""
    pytest.importorskip("gtsam", reason="the gtsam extra is not installed")
    ds = load_dataset("mrclam", need("mrclam_dataset2"), robot=5, range_is_depth=0)
    res = run_dataset(ds, dataset_settings(ds, {"backend": "isam2"}))
    c = res.run.summary["counts"]
    assert c["factorization"].startswith("qr: cholesky met an indeterminate system")
    assert c["hypotheses"]["kept"] > 0          # the front-end was the bank
    assert res.metrics["ate_rmse_m"] <= 1.0 and res.metrics["landmarks_mapped"] <= 30
