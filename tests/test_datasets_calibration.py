"""Odometry scales from the log itself (issue 13): simulated MRCLAM recordings whose
scales the loader cannot know, the `calibrate` command, the loader's "auto" default."""

import json

import numpy as np
import pytest

from slamnav.cli.main import main
from slamnav.datasets import load_dataset
from slamnav.datasets.calibration import calibrate
from slamnav.datasets.mrclam import read_subjects, _read_robot
from slamnav.datasets.mrclam_sim import write_mrclam_like
from slamnav.datasets.validation import perturbed_mrclam_copy
from slamnav.errors import InputError

from conftest import need

SCALES = [(0.75, 1.0, 11), (1.12, 0.9, 12), (0.6, 1.1, 13)]


@pytest.fixture(scope="module")
def sims(tmp_path_factory):
    out = {}
    for kw, kv, seed in SCALES:
        d = tmp_path_factory.mktemp(f"sim{seed}")
        write_mrclam_like(d, np.random.default_rng(seed), omega_scale=kw, v_scale=kv,
                          duration_s=300.0)
        out[(kw, kv)] = d
    return out


def _sightings(folder, robot=1):
    b2s, lm_s, _ = read_subjects(folder)
    odo, mea, _ = _read_robot(folder, robot)
    subj = np.array([b2s.get(int(b), -1) for b in mea[:, 1]])
    return odo, mea[np.isin(subj, lm_s)][:, [0, 2, 3]]


@pytest.mark.parametrize("kw,kv,seed", SCALES)
def test_calibrate_recovers_scales_unknown_to_the_file(sims, kw, kv, seed):
    odo, sg = _sightings(sims[(kw, kv)])
    c = calibrate(odo, sg)
    assert abs(c["omega_scale"] / kw - 1) < 0.03, c
    assert abs(c["v_scale"] / kv - 1) < 0.05, c
    assert c["turning_inliers"] > 100 and c["straight_inliers"] > 100


def _obj(c, lag, tau):
    return c["response_objective"][f"{lag:g},{tau:g}"]


def test_calibrate_finds_the_command_lag(tmp_path):
    # the recording this test was written on: the camera sees tubes down to 0.3 m
    write_mrclam_like(tmp_path, np.random.default_rng(8), omega_scale=0.85, duration_s=300.0,
                      odom_lag_s=0.3, min_range_m=0.3)
    c = calibrate(*_sightings(tmp_path))
    # weakly determined here (the simulated controller's commands change smoothly)
    assert 0.15 <= c["lag_s"] <= 0.4, c
    assert _obj(c, 0, 0) > _obj(c, c["lag_s"], 0)
    assert abs(c["omega_scale"] / 0.85 - 1) < 0.04, c
    # the loader's default searches dead time and time constant together: their sum is
    # the delay (they trade off along a ridge), applied; one fixed when asked
    cal = load_dataset("mrclam", tmp_path, robot=1).counts["calibration"]
    assert 0.15 <= cal["odom_lag_s"] + cal["odom_tau_s"] <= 0.5, cal
    cal = load_dataset("mrclam", tmp_path, robot=1, odom_lag_s="auto",
                       odom_tau_s=0).counts["calibration"]
    assert cal["odom_lag_s"] == c["lag_s"] and cal["odom_tau_s"] == 0.0


@pytest.fixture(scope="module")
def drive_sim(tmp_path_factory):
    """A recording whose drive responds with tau = 0.4 s and loses speed in turns."""
    d = tmp_path_factory.mktemp("drive")
    write_mrclam_like(d, np.random.default_rng(21), omega_scale=0.9, duration_s=400.0,
                      drive_tau_s=0.4, v_turn_coef=1.2)
    return d


def test_calibrate_finds_the_drive_time_constant(drive_sim):
    c = calibrate(*_sightings(drive_sim), lag_s=0.0, tau_s="auto")
    assert 0.25 <= c["tau_s"] <= 0.55, c
    assert _obj(c, 0, 0) > _obj(c, 0, c["tau_s"])
    assert abs(c["omega_scale"] / 0.9 - 1) < 0.03, c
    both = calibrate(*_sightings(drive_sim), lag_s="auto", tau_s="auto")
    assert both["lag_s"] <= 0.15 and 0.25 <= both["tau_s"] <= 0.55, both


def test_dead_time_and_time_constant_together_make_the_odometry_closer(tmp_path):
    """A drive with both (0.35 s dead time, 0.1 s time constant): searching both gives
    ODOM increments nearer the true motion than the time constant alone."""
    write_mrclam_like(tmp_path, np.random.default_rng(40), omega_scale=1.0, duration_s=400.0,
                      odom_lag_s=0.35, drive_tau_s=0.1)
    both, tau_only = _odom_error(tmp_path), _odom_error(tmp_path, odom_lag_s=0)
    assert both[1] < 0.8 * tau_only[1], (both, tau_only)


def test_calibrate_turn_coefficient_is_found_roughly(drive_sim):
    # weakly determined (noisy on real data: the loader's default is a fixed value)
    c = calibrate(*_sightings(drive_sim), lag_s=0.0, tau_s=0.4, turn_coef="auto")
    assert 0.6 <= c["v_turn_coef"] <= 1.8, c
    fixed = calibrate(*_sightings(drive_sim), lag_s=0.0, tau_s=0.4, turn_coef=0.5)
    assert fixed["v_turn_coef"] == 0.5


def _odom_error(folder, **o):
    """Squared error of the loader's ODOM increments against the truth: (xy, θ)."""
    from slamnav.geometry import interpolate_poses, wrap_angle
    ds = load_dataset("mrclam", folder, robot=1, **o)
    od = [r for r in ds.records if hasattr(r, "delta")]
    t = np.array([ds.start_t] + [r.t for r in od])
    T = interpolate_poses(ds.truth.t, np.column_stack([ds.truth.xy, ds.truth.th]), t)
    d = np.diff(T[:, :2], axis=0)
    c, s_ = np.cos(T[:-1, 2]), np.sin(T[:-1, 2])
    true = np.column_stack([c * d[:, 0] + s_ * d[:, 1], -s_ * d[:, 0] + c * d[:, 1]])
    D = np.array([r.delta for r in od])
    e_xy = np.sum((D[:, :2] - true) ** 2)
    e_th = np.sum(wrap_angle(D[:, 2] - np.diff(T[:, 2])) ** 2)
    return e_xy, e_th


def test_drive_model_makes_the_odometry_closer(drive_sim):
    """The loader's drive model (tau from the log, the turn coefficient) gives ODOM
    increments nearer the true motion than the bare commands do."""
    bare = _odom_error(drive_sim, odom_lag_s=0, odom_tau_s=0, v_turn_coef=0)
    model = _odom_error(drive_sim, v_turn_coef=1.2)
    assert model[0] < 0.8 * bare[0] and model[1] < 0.8 * bare[1], (model, bare)


def test_calibrate_ignores_gross_range_errors(tmp_path):
    write_mrclam_like(tmp_path, np.random.default_rng(5), omega_scale=0.8, duration_s=300.0,
                      gross_frac=0.10)
    c = calibrate(*_sightings(tmp_path))
    assert abs(c["omega_scale"] / 0.8 - 1) < 0.03, c


def test_calibrate_without_turns_says_so():
    t = np.arange(0, 60, 0.02)
    odo = np.column_stack([t, np.full_like(t, 0.1), np.zeros_like(t)])
    # a feature straight ahead, approached
    ts = np.arange(1, 59, 0.5)
    sg = np.column_stack([ts, 8.0 - 0.1 * ts, np.zeros_like(ts)])
    c = calibrate(odo, sg)
    assert c["omega_scale"] is None
    assert c["v_scale"] == pytest.approx(1.0, abs=0.02)


def test_loader_auto_default_records_the_calibration(sims):
    d = sims[(0.75, 1.0)]
    ds = load_dataset("mrclam", d, robot=1)
    cal = ds.counts["calibration"]
    assert cal["v_scale"] == 1.0
    both = load_dataset("mrclam", d, robot=1, v_scale="auto").counts["calibration"]
    assert both["estimated"] == ["v_scale", "omega_scale", "odom_lag_s", "odom_tau_s"]
    assert both["v_scale"] != 1.0
    assert cal["estimated"] == ["omega_scale", "odom_lag_s", "odom_tau_s"]
    assert cal["odom_tau_s"] <= 0.1          # the simulation has no delay
    assert cal["odom_lag_s"] == 0.0          # not applied unless asked
    assert abs(cal["omega_scale"] / 0.75 - 1) < 0.03
    assert any("odometry model from the log" in n for n in ds.notes)
    fixed = load_dataset("mrclam", d, robot=1, omega_scale=0.9, v_scale=1.0, odom_lag_s=0,
                         odom_tau_s=0)
    assert fixed.counts["calibration"]["estimated"] == []
    assert fixed.counts["calibration"]["omega_scale"] == 0.9


@pytest.mark.parametrize("bad", ["abc", -1.0, 0.0])
def test_loader_rejects_bad_scale(sims, bad):
    with pytest.raises(InputError, match="omega_scale"):
        load_dataset("mrclam", sims[(0.75, 1.0)], robot=1, omega_scale=bad)


@pytest.mark.parametrize("bad", ["abc", -1.0, float("nan"), 1e3])
def test_loader_rejects_bad_noise(sims, bad):
    with pytest.raises(InputError, match="sigma_omega_frac"):
        load_dataset("mrclam", sims[(0.75, 1.0)], robot=1, sigma_omega_frac=bad)


@pytest.fixture(scope="module")
def curved_sim(tmp_path_factory):
    """A drive that turns -0.05 rad per metre driven beyond its commands (unequal
    wheels; MRCLAM's robots show -0.02…-0.07 driving straight, against Vicon)."""
    d = tmp_path_factory.mktemp("curved")
    write_mrclam_like(d, np.random.default_rng(11), omega_scale=0.9, duration_s=300.0,
                      curvature_rad_m=-0.05)
    return d


def test_calibrate_finds_the_curvature_bias(curved_sim, sims):
    c = calibrate(*_sightings(curved_sim), curvature="auto")
    assert abs(c["curvature_rad_m"] + 0.05) < 0.008, c
    assert abs(c["omega_scale"] / 0.9 - 1) < 0.03, c
    # none where none is: the same search on a straight-driving robot
    flat = calibrate(*_sightings(sims[(1.12, 0.9)]), curvature="auto")
    assert abs(flat["curvature_rad_m"]) < 0.008, flat
    # a given value is kept; the default (0) changes nothing in the other estimates
    assert calibrate(*_sightings(curved_sim), curvature=-0.05)["curvature_rad_m"] == -0.05


def test_loader_curvature_from_the_log_makes_the_odometry_closer(curved_sim):
    auto = _odom_error(curved_sim, curvature_rad_m="auto")
    none = _odom_error(curved_sim)                 # the default: 0
    assert auto[1] < 0.9 * none[1], (auto, none)
    cal = load_dataset("mrclam", curved_sim, robot=1,
                       curvature_rad_m="auto").counts["calibration"]
    assert "curvature_rad_m" in cal["estimated"] and abs(cal["curvature_rad_m"] + 0.05) < 0.008
    given = load_dataset("mrclam", curved_sim, robot=1, curvature_rad_m=-0.05)
    assert given.counts["calibration"]["curvature_rad_m"] == -0.05


@pytest.mark.parametrize("bad", ["abc", 2.0, -1.5, float("inf")])
def test_loader_rejects_bad_curvature(curved_sim, bad):
    with pytest.raises(InputError, match="curvature_rad_m"):
        load_dataset("mrclam", curved_sim, robot=1, curvature_rad_m=bad)


def test_turn_noise_is_estimated_from_the_log(tmp_path):
    """sigma_omega_frac="auto": the turn noise of the loader's model (white, std per
    sample floor + f·|ω|) by maximum likelihood on the sighting pairs. A recording
    with exact commands, then copies with white command noise of known f added: each
    is found within 25 % (at the true turn scale: fitted on such copies the scale
    itself comes out low, regression dilution, the noise being in the commands); the
    default stays the nominal 2.0."""
    from slamnav.datasets.validation import perturb_mrclam
    clean = tmp_path / "clean"
    write_mrclam_like(clean, np.random.default_rng(5), omega_scale=1.0, duration_s=300.0,
                      sigma_omega_frac=0.0, sigma_v_frac=0.0)
    opts = dict(odom_tau_s=0, odom_lag_s=0, omega_scale=1.0)
    cal = load_dataset("mrclam", clean, robot=1, sigma_omega_frac="auto", **opts
                       ).counts["calibration"]
    assert cal["sigma_omega_frac"] < 0.1 and cal["source"]["sigma_omega_frac"] == "log"
    assert cal["turning_noise_pairs"] > 500
    for n, f in ((5, 0.5), (17, 1.0)):
        info = perturb_mrclam(clean, tmp_path / f"n{n}", noise_factor=n, robots=[1],
                              rng=np.random.default_rng(1),
                              noise_model={"sigma_omega_radps": 0.025,
                                           "sigma_omega_frac": 0.25})
        ds = load_dataset("mrclam", info["folder"], robot=1, sigma_omega_frac="auto", **opts)
        est = ds.counts["calibration"]["sigma_omega_frac"]
        assert abs(est / f - 1) < 0.25, (n, est)
        assert any("sigma_omega_frac" in note for note in ds.notes)
    fixed = load_dataset("mrclam", clean, robot=1, **opts).counts["calibration"]
    assert fixed["sigma_omega_frac"] == 2.0 and fixed["source"]["sigma_omega_frac"] == "option"


def test_turn_scale_is_not_clipped_by_the_first_guess_window(tmp_path):
    """The lag/τ search fits the turn scale in a window around a first guess made at
    a short delay; a drive with a long one (simulated seed 9 of the study: dead time
    0.24 s, τ 0.39 s, scale 1.07) has its scale outside that window, and the estimate
    used to stop on the window's edge (0.94). It is searched over the whole range then."""
    from slamnav.experiments.dataset_kind import resolve_mrclam_sim
    from slamnav.datasets.mrclam_sim import write_drawn
    study = resolve_mrclam_sim(None, {})
    info = write_drawn(tmp_path, np.random.default_rng(9), study.draw,
                       **{k: (tuple(v) if isinstance(v, list) else v)
                          for k, v in (study.sim or {}).items()})
    true = info["drawn"]["omega_scale"]
    cal = load_dataset("mrclam", tmp_path, robot=1).counts["calibration"]
    assert abs(cal["omega_scale"] / true - 1) < 0.03, (cal["omega_scale"], true)


def test_turn_noise_without_turns_says_so():
    """No sighting pairs through a turn: nothing to estimate the turn noise from (the
    loader then keeps the nominal value and says so in the calibration's source)."""
    from slamnav.datasets.calibration import fit_turn_noise
    t = np.arange(0, 20, 0.02)
    odo = np.column_stack([t, np.full(t.size, 0.1), np.zeros(t.size)])
    sg = np.column_stack([np.arange(0.5, 19, 0.5), 3.0 - 0.1 * np.arange(0.5, 19, 0.5) / 2,
                          np.zeros(37)])
    out = fit_turn_noise(odo, sg, omega_scale=1.0)
    assert out["sigma_omega_frac"] is None and out["turning_noise_pairs"] == 0
    assert fit_turn_noise(odo[:1], sg[:1], omega_scale=1.0)["sigma_omega_frac"] is None


def test_scaled_copy_of_a_real_recording_scales_the_estimate(tmp_path):
    src = need("mrclam_dataset1")
    odo, sg = _sightings(src, 4)
    base = calibrate(odo, sg)["omega_scale"]
    d = perturbed_mrclam_copy(src, tmp_path / "p", omega_factor=0.65, v_factor=0.9)
    c = calibrate(*_sightings(d, 4))
    # the robot turns the same: the commands are 0.65 of before, the scale 1/0.65 of it
    assert c["omega_scale"] == pytest.approx(base / 0.65, rel=0.02)
    assert 0.8 < base < 1.0     # Vicon: 0.84-0.97 depending on the window (docs)


def test_calibrate_command(sims, tmp_path, capsys):
    out = tmp_path / "cal.json"
    assert main(["calibrate", "mrclam", str(sims[(1.12, 0.9)]), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "robot1: omega_scale" in text and "--loader omega_scale=" in text
    assert "odom_tau_s" in text and "--loader odom_lag_s=" in text
    res = json.loads(out.read_text())["results"]["robot1"]
    assert abs(res["omega_scale"] / 1.12 - 1) < 0.03
    # and the turn noise (the simulated drive's command error is small: 5 %, 1 s)
    assert f"turn noise sigma_omega_frac {res['sigma_omega_frac']}" in text
    assert 0 < res["sigma_omega_frac"] < 1.0
    # and the curvature bias (none simulated)
    assert f"curvature bias curvature_rad_m {res['curvature_rad_m']}" in text
    assert abs(res["curvature_rad_m"]) < 0.01


def test_calibrate_command_bad_input_exit_2(tmp_path, capsys):
    assert main(["calibrate", "mrclam", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not an MRCLAM dataset folder" in err[0]
    assert main(["calibrate", "mrclam"]) == 2


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 3])
def test_simulated_recording_unknown_association_option_set(tmp_path, seed):
    """benchmarks/bench_mrclam_sim.py's recordings (seed -> scales as there): with JCBB,
    gate 0.95 and tentative tracks, RMS <= 0.5 m and <= 20 landmarks for the 15 tubes.
    Measured: 33 of 50 seeds meet this (docs/real-data.md); these two guard it."""
    from slamnav.datasets.runner import dataset_settings, run_dataset

    rng = np.random.default_rng(seed)
    kw, kv, lag = rng.uniform(0.75, 1.12), rng.uniform(0.9, 1.1), rng.uniform(0, 0.4)
    write_mrclam_like(tmp_path, rng, omega_scale=kw, v_scale=kv, odom_lag_s=lag)
    ds = load_dataset("mrclam", tmp_path, robot=1)
    m = run_dataset(ds, dataset_settings(ds, {"association": "jcbb", "gate_prob": 0.95,
                                              "tentative_after": 3})).metrics
    assert m["ate_rmse_m"] <= 0.5
    assert m["landmarks_mapped"] <= 20
    assert m["ate_rmse_m"] < 0.5 * m["dead_reckoning"]["ate_rmse_m"]


def test_calibrate_log_names_a_malformed_line_and_api_matches_the_command(tmp_path, capsys):
    """`slamnav calibrate LOG` reads the log strictly (a bad line is named, exit 2) and
    prints what `slamnav.api.calibrate` returns."""
    import json

    import slamnav.api as sn
    from slamnav.cli.main import main
    bad = tmp_path / "bad.txt"
    bad.write_text("ODOM 0.1 0.01 0 0\nJUNK 1 2 3\n")
    assert main(["calibrate", str(bad)]) == 2
    assert f"{bad}:2: unknown record kind" in capsys.readouterr().err
    log = tmp_path / "sim"
    assert main(["simulate", "small-loop", "--out", str(log), "-q", "--no-figures"]) == 0
    capsys.readouterr()
    out = tmp_path / "cal.json"
    assert main(["calibrate", str(log / "log.txt"), "--out", str(out)]) == 0
    res = sn.calibrate(str(log / "log.txt"))
    assert json.loads(out.read_text())["results"] == json.loads(json.dumps(res))
    assert f"omega_scale {res['log']['omega_scale']}" in capsys.readouterr().out


def test_first_order_response_step_and_uneven_sampling():
    from slamnav.datasets.odometry import first_order_response
    t = np.arange(0, 3, 0.02)
    u = np.where(t >= 1.0, 0.4, 0.0)
    y = first_order_response(t, u, 0.3)
    # held step from t = 1: 0.4 (1 - exp(-(t - 1) / tau)) at the sample times
    k = t > 1.0 + 1e-9
    assert np.allclose(y[k], 0.4 * (1 - np.exp(-(t[k] - 1.0) / 0.3)), atol=1e-12)
    assert np.all(y[t <= 1.0] == 0.0)
    # uneven sampling goes through the recursion and agrees with the even filter
    t2 = t.copy()
    t2[10] += 1e-4
    y2 = first_order_response(t2, np.column_stack([u, -u]), 0.3)
    assert np.allclose(y2[:, 0], y, atol=1e-3) and np.allclose(y2[:, 1], -y, atol=1e-3)
    assert np.array_equal(first_order_response(t, u, 0.0), u)


def test_drive_starts_at_rest_when_the_log_begins(tmp_path):
    """The first command acts through the response from rest (as the dead time has
    nothing act before it): a robot commanded to turn from its first record reaches
    the rate after τ, and the loader's first increments say so."""
    from slamnav.datasets.calibration import response
    from slamnav.datasets.odometry import first_order_response
    t = np.arange(0, 2, 0.02)
    u = np.full(t.size, -0.6)
    y = first_order_response(t, u, 0.4, initial=0.0)
    assert np.allclose(y, -0.6 * (1 - np.exp(-t / 0.4)), atol=1e-12)
    assert np.array_equal(first_order_response(t, u, 0.4), u)     # default: executing it
    o = response(np.column_stack([t, 0 * t, u]), 0.0, 0.4)
    assert o[0, 2] == 0.0 and np.allclose(o[:, 2], y)
    # end to end: simulated recordings start at rest with a turn toward the first
    # waypoint (drive τ 0.45 s, turn rate 0.6 rad/s): the loader's heading after the
    # first second is within 3° of the truth (started at the command: about 15° off)
    write_mrclam_like(tmp_path, np.random.default_rng(37), omega_scale=1.0, duration_s=60.0,
                      drive_tau_s=0.45)
    ds = load_dataset("mrclam", tmp_path, robot=1, odom_tau_s=0.45, odom_lag_s=0.0)
    od = [r for r in ds.records if hasattr(r, "delta") and r.t <= 1.0]
    th = ds.start_pose[2] + sum(r.delta[2] for r in od)
    true = np.interp(od[-1].t, ds.truth.t, np.unwrap(ds.truth.th))
    assert abs(np.degrees(th - true)) < 3.0


def test_turn_speed_factor():
    from slamnav.datasets.calibration import turn_speed_factor
    assert np.allclose(turn_speed_factor([0.0, 0.2, -0.2, 2.0], 1.14), [1.0, 0.772, 0.772, 0.0])


@pytest.mark.slow
@pytest.mark.parametrize("offset", [0.05, 0.2])
def test_simulated_camera_offset_is_estimated_from_the_recording(tmp_path, offset):
    """The loader's defaults estimate the camera's range offset as a filter state
    (range_bias_std_m 0.3): a simulated depth camera with a known offset, never given
    to the loader, is found to a few centimetres with known ids, and the run is
    better than without the state (the same recording, range_bias_std_m 0)."""
    from slamnav.datasets.runner import dataset_settings, run_dataset

    write_mrclam_like(tmp_path, np.random.default_rng(11), omega_scale=0.95,
                      duration_s=300.0, range_offset_m=offset)
    ds = load_dataset("mrclam", tmp_path, robot=1, known_ids=True)
    res = run_dataset(ds, dataset_settings(ds, known_ids=True))
    rb = res.run.summary["range_bias"]
    assert abs(rb["estimate_m"] - offset) < 0.05 and not rb["beyond_prior"]
    off = run_dataset(ds, dataset_settings(ds, {"range_bias_std_m": 0.0}, known_ids=True))
    assert "range_bias" not in off.run.summary
    assert res.metrics["mean_pose_nees"] < off.metrics["mean_pose_nees"]
