"""Perturbed MRCLAM recordings: each perturbation changes what it should and nothing else,
and the same seed gives the same bytes (slamnav.datasets.validation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from slamnav.datasets import load_dataset
from slamnav.datasets.mrclam import DEFAULTS, read_subjects
from slamnav.datasets.mrclam_sim import write_mrclam_like
from slamnav.datasets.runner import dataset_settings, run_dataset
from slamnav.datasets.validation import (NOISE_KEYS, OUTLIER_BEARING_RAD, OUTLIER_RANGE_M,
                                         perturb_mrclam, perturbed_mrclam_copy,
                                         with_heading_error)
from slamnav.errors import InputError
from slamnav.geometry import wrap_angle

from conftest import need


@pytest.fixture(scope="module")
def rec(tmp_path_factory):
    """A 60 s simulated recording in MRCLAM's format (one robot, other robots sighted)."""
    d = tmp_path_factory.mktemp("rec")
    write_mrclam_like(d, np.random.default_rng(3), duration_s=60.0)
    return d


def _files(d):
    return {p.name: p.read_bytes() for p in sorted(d.glob("*.dat"))}


def _rows(path):
    return [ln.split() for ln in path.read_text().splitlines() if ln.strip()]


def test_nothing_asked_copies_every_file_byte_for_byte(rec, tmp_path):
    out = perturb_mrclam(rec, tmp_path / "p")
    assert _files(out["folder"]) == _files(rec)


def test_scales_change_only_the_commands(rec, tmp_path):
    d = perturbed_mrclam_copy(rec, tmp_path / "p", omega_factor=0.65, v_factor=0.9,
                              omega_bias=0.01)
    a, b = _files(rec), _files(d)
    assert set(a) == set(b)
    assert [n for n in a if a[n] != b[n]] == ["Robot1_Odometry.dat"]
    ra, rb = _rows(rec / "Robot1_Odometry.dat"), _rows(d / "Robot1_Odometry.dat")
    assert [r[0] for r in ra] == [r[0] for r in rb]        # time tokens as written
    va, vb = np.array(ra, float), np.array(rb, float)
    assert np.allclose(vb[:, 1], 0.9 * va[:, 1], atol=1e-6)
    assert np.allclose(vb[:, 2], 0.65 * va[:, 2] + 0.01, atol=1e-6)


def test_noise_factor_two_adds_the_loader_model_std(rec, tmp_path):
    d = perturb_mrclam(rec, tmp_path / "p", noise_factor=2.0,
                       rng=np.random.default_rng(0))["folder"]
    a, b = _files(rec), _files(d)
    assert [n for n in a if a[n] != b[n]] == ["Robot1_Odometry.dat"]
    va = np.array(_rows(rec / "Robot1_Odometry.dat"), float)
    vb = np.array(_rows(d / "Robot1_Odometry.dat"), float)
    assert np.array_equal(va[:, 0], vb[:, 0])
    m = {k: DEFAULTS[k] for k in NOISE_KEYS}
    zv = (vb[:, 1] - va[:, 1]) / (m["sigma_v_mps"] + m["sigma_v_frac"] * np.abs(va[:, 1]))
    zw = (vb[:, 2] - va[:, 2]) / (m["sigma_omega_radps"]
                                  + m["sigma_omega_frac"] * np.abs(va[:, 2]))
    n = len(zv)                                   # 3001 samples
    for z in (zv, zw):                            # N = 2: added std = 1 x the model's
        assert abs(np.mean(z)) < 4 / math.sqrt(n)
        assert abs(np.std(z) - 1.0) < 0.06        # ~4.6 sigma of the std estimate
    # N = 5: twice the model's std
    d5 = perturb_mrclam(rec, tmp_path / "p5", noise_factor=5.0,
                        rng=np.random.default_rng(0))["folder"]
    v5 = np.array(_rows(d5 / "Robot1_Odometry.dat"), float)
    z5 = (v5[:, 1] - va[:, 1]) / (m["sigma_v_mps"] + m["sigma_v_frac"] * np.abs(va[:, 1]))
    assert abs(np.std(z5) - 2.0) < 0.12


def test_outliers_hit_exactly_the_fraction_of_landmark_sightings(rec, tmp_path):
    out = perturb_mrclam(rec, tmp_path / "p", outlier_frac=0.1, rng=np.random.default_rng(1))
    d = out["folder"]
    a, b = _files(rec), _files(d)
    assert [n for n in a if a[n] != b[n]] == ["Robot1_Measurement.dat"]
    la = (rec / "Robot1_Measurement.dat").read_text().splitlines()
    lb = (d / "Robot1_Measurement.dat").read_text().splitlines()
    assert len(la) == len(lb)
    b2s, lm_s, _ = read_subjects(rec)
    is_lm = [b2s[int(ln.split()[1])] in set(lm_s.tolist()) for ln in la]
    assert sum(not x for x in is_lm) > 0            # the recording sights other robots
    changed = [i for i, (x, y) in enumerate(zip(la, lb)) if x != y]
    n_lm = sum(is_lm)
    assert len(changed) == round(0.1 * n_lm) == out["per_robot"][1]["outliers"]
    assert out["per_robot"][1]["landmark_sightings"] == n_lm
    assert all(is_lm[i] for i in changed)            # robot sightings left alone
    for i in changed:
        ta, tb = la[i].split(), lb[i].split()
        assert ta[:2] == tb[:2]                      # time and barcode tokens unchanged
        dr = abs(float(tb[2]) - float(ta[2]))
        db = abs(wrap_angle(float(tb[3]) - float(ta[3])))
        assert OUTLIER_RANGE_M[0] - 1e-4 <= dr <= OUTLIER_RANGE_M[1] + 1e-4
        assert OUTLIER_BEARING_RAD[0] - 1e-5 <= db <= OUTLIER_BEARING_RAD[1] + 1e-5
        assert float(tb[2]) >= 0.3


def test_same_seed_same_bytes_other_seed_other_bytes(rec, tmp_path):
    kw = dict(noise_factor=2.0, outlier_frac=0.1)
    d1 = perturb_mrclam(rec, tmp_path / "a", rng=np.random.default_rng(7), **kw)["folder"]
    d2 = perturb_mrclam(rec, tmp_path / "b", rng=np.random.default_rng(7), **kw)["folder"]
    d3 = perturb_mrclam(rec, tmp_path / "c", rng=np.random.default_rng(8), **kw)["folder"]
    assert _files(d1) == _files(d2)
    f1, f3 = _files(d1), _files(d3)
    assert f1["Robot1_Odometry.dat"] != f3["Robot1_Odometry.dat"]
    assert f1["Robot1_Measurement.dat"] != f3["Robot1_Measurement.dat"]


def test_bad_perturbations_are_refused(rec, tmp_path):
    with pytest.raises(InputError, match="rng"):
        perturb_mrclam(rec, tmp_path / "p", outlier_frac=0.1)
    with pytest.raises(InputError, match="rng"):
        perturb_mrclam(rec, tmp_path / "p", noise_factor=2)
    for kw, key in ((dict(noise_factor=0.5), "noise_factor"),
                    (dict(outlier_frac=1.5), "outlier_frac"),
                    (dict(omega_factor=0.0), "omega_factor"),
                    (dict(v_factor=float("nan")), "v_factor")):
        with pytest.raises(InputError) as e:
            perturb_mrclam(rec, tmp_path / "p", rng=np.random.default_rng(0), **kw)
        assert e.value.key == key
    with pytest.raises(InputError, match="no robot 4"):
        perturb_mrclam(rec, tmp_path / "p", robots=[4])
    with pytest.raises(InputError, match="not a folder"):
        perturb_mrclam(tmp_path / "absent", tmp_path / "p")


def test_heading_error_moves_only_the_start_and_is_scored_against_the_true_start(rec):
    ds = load_dataset("mrclam", rec, robot=1, known_ids=True, omega_scale=0.9)
    bad = with_heading_error(ds, math.radians(20))
    assert np.allclose(bad.start_pose[:2], ds.start_pose[:2])
    assert math.isclose(wrap_angle(bad.start_pose[2] - ds.start_pose[2]), math.radians(20),
                        abs_tol=1e-12)
    assert bad.records is ds.records and bad.truth is ds.truth
    assert bad.notes[-1].startswith("perturbation: start heading off by 20")
    ok = run_dataset(ds, dataset_settings(ds, known_ids=True))
    off = run_dataset(bad, dataset_settings(bad, known_ids=True), score_start=ds.start_pose)
    hidden = run_dataset(bad, dataset_settings(bad, known_ids=True))
    dr = lambda r: r.metrics["dead_reckoning"]["ate_rmse_m"]  # noqa: E731
    # dead reckoning from a start 20 deg off drifts away from Vicon ...
    assert dr(off) > 2 * dr(ok)
    # ... which anchoring the truth at the wrong start would hide (rotation invariance)
    assert math.isclose(dr(hidden), dr(ok), rel_tol=1e-6)
    assert off.metrics["ate_rmse_m"] > ok.metrics["ate_rmse_m"]


def test_real_recording_only_the_chosen_robot_changes(tmp_path):
    src = need("mrclam_dataset1")
    out = perturb_mrclam(src, tmp_path / "p", noise_factor=2.0, outlier_frac=0.1,
                         rng=np.random.default_rng(0), robots=[2])
    a, b = _files(src), _files(out["folder"])
    assert set(a) == set(b)
    assert sorted(n for n in a if a[n] != b[n]) == ["Robot2_Measurement.dat",
                                                     "Robot2_Odometry.dat"]
    ds = load_dataset("mrclam", out["folder"], robot=2, omega_scale=0.9)
    assert ds.counts["landmark_sightings"] > 0    # the loader reads the copy
