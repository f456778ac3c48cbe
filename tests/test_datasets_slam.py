"""EKF-SLAM on real data: error bounds against ground truth, measured and justified."""

import dataclasses

import pytest

from slamnav.datasets import load_dataset
from slamnav.datasets.runner import dataset_settings, run_dataset
from slamnav.types import Param

from conftest import need  # the shared data-dir helper


@pytest.mark.slow
def test_victoria_park_first_200s_gps_error():
    """First 200 s, unknown association (nearest neighbour with two gates).

    Measured: RMS 1.58 m, max 3.08 m against GPS, 100 trees; dead reckoning RMS 30 m,
    max 59 m.
    GPS itself is only good to a metre or so, so the bound is 3 m RMS (twice the
    measured value) and at most a fifth of dead reckoning's.
    """
    ds = load_dataset("victoria-park", need("victoria_park"))
    recs = [r for r in ds.records if isinstance(r, Param) or r.t <= ds.start_t + 200.0]
    part = dataclasses.replace(ds, records=recs)
    res = run_dataset(part, dataset_settings(part))
    m = res.metrics
    assert m["n_scored"] > 500
    assert m["ate_rmse_m"] < 3.0
    assert m["ate_rmse_m"] < 0.2 * m["dead_reckoning"]["ate_rmse_m"]
    # a tree map, not one landmark per detection
    assert 50 < m["landmarks_mapped"] < 300


@pytest.mark.slow
def test_car_park_beacons_mapped():
    """Unknown association on beacons extracted from the raw scans.

    Measured: RMS 1.33 m vs GPS (DR 2.13 m, DR final 7.3 m, SLAM final 3.1 m); 13 of
    15 surveyed beacons matched within 1.5 m. Bounds leave room for tuning changes.
    """
    ds = load_dataset("car-park", need("acfr_carpark"))
    res = run_dataset(ds, dataset_settings(ds))
    m = res.metrics
    assert m["ate_rmse_m"] < m["dead_reckoning"]["ate_rmse_m"]
    assert m["final_position_error_m"] < m["dead_reckoning"]["final_position_error_m"]
    assert m["landmarks_matched"] >= 10


def test_a_datasets_own_association_default_is_kept(tmp_path):
    """MRCLAM's unknown-association defaults (JCBB, tentative tracks, provisional
    landmarks by the consider update, 8 hypotheses) reach the filter from the CLI's path
    and from dataset studies; --known-ids and an explicit association still win."""
    import numpy as np

    from slamnav.datasets.mrclam_sim import write_mrclam_like
    from slamnav.experiments.dataset_kind import resolve_mrclam_sim

    write_mrclam_like(tmp_path, np.random.default_rng(3), duration_s=60.0)
    ds = load_dataset("mrclam", tmp_path, robot=1)
    s = dataset_settings(ds)
    assert (s.association, s.gate_prob, s.tentative_after, s.hypotheses) == ("jcbb", 0.95, 2, 8)
    assert (s.confirm_after, s.confirm_window, s.provisional_update) == (3, 0, "consider")
    assert dataset_settings(ds, known_ids=True).association == "known"
    nn = dataset_settings(ds, {"association": "nn"})
    assert nn.association == "nn" and nn.hypotheses == 8
    study = resolve_mrclam_sim(None, {})
    assert (study.slam.association, study.slam.hypotheses) == ("jcbb", 8)
    assert resolve_mrclam_sim(None, {"slam.association": "nn"}).slam.association == "nn"


def test_known_ids_take_the_invariant_form_and_a_users_form_wins(tmp_path):
    """MRCLAM: the right-invariant form with known ids and unknown ids (the CLI's path
    and dataset studies alike); a form the user turns on replaces the default one, so
    --set fej=true does not meet the exclusion (and drops the loader's scale states,
    which FEJ does not take)."""
    import numpy as np

    from slamnav.datasets.mrclam_sim import write_mrclam_like
    from slamnav.experiments.dataset_kind import resolve_mrclam_sim

    write_mrclam_like(tmp_path, np.random.default_rng(3), duration_s=60.0)
    ds = load_dataset("mrclam", tmp_path, robot=1)
    forms = lambda s: (s.fej, s.invariant)  # noqa: E731
    assert forms(dataset_settings(ds)) == (False, True)
    assert forms(dataset_settings(ds, known_ids=True)) == (False, True)
    # misread ids: gated with known ids only (unknown association has its own gates)
    assert dataset_settings(ds, known_ids=True).outlier_gate_prob == 0.999999
    assert dataset_settings(ds).outlier_gate_prob == 1.0
    assert dataset_settings(ds, {"outlier_gate_prob": 1.0}, known_ids=True).outlier_gate_prob == 1
    assert dataset_settings(ds, {"outlier_gate_prob": 0.99},
                            known_ids=True).outlier_gate_prob == 0.99
    # range and speed scales (with the gauge), known ids or not; a smoother, which has
    # no such variable, does not get the loader's, but the user's are kept (refused
    # later by the back-end, naming the key)
    scales = lambda s: (s.range_scale_std, s.speed_scale_std, s.scale_gauge)  # noqa: E731
    assert scales(dataset_settings(ds, known_ids=True)) == (0.05, 0.05, True)
    assert scales(dataset_settings(ds)) == (0.05, 0.05, True)
    assert scales(dataset_settings(ds, {"fej": True}))[:2] == (0, 0)
    assert scales(dataset_settings(ds, {"backend": "isam2"}, known_ids=True))[:2] == (0, 0)
    assert dataset_settings(ds, {"backend": "batch", "speed_scale_std": 0.1},
                            known_ids=True).speed_scale_std == 0.1
    assert scales(resolve_mrclam_sim(None, {"slam.association": "known",
                                            "slam.backend": "isam2"}).slam)[:2] == (0, 0)
    assert forms(dataset_settings(ds, {"association": "known"})) == (False, True)
    assert forms(dataset_settings(ds, {"fej": True}, known_ids=True)) == (True, False)
    assert forms(dataset_settings(ds, {"invariant": True})) == (False, True)
    assert forms(dataset_settings(ds, {"fej": False}, known_ids=True)) == (False, True)
    assert forms(resolve_mrclam_sim(None, {}).slam) == (False, True)
    assert forms(resolve_mrclam_sim(None, {"slam.fej": True}).slam) == (True, False)
    assert forms(resolve_mrclam_sim(None, {"slam.association": "known"}).slam) == (False, True)
    assert forms(resolve_mrclam_sim(None, {"slam.association": "known",
                                           "slam.fej": True}).slam) == (True, False)
    with pytest.raises(Exception, match="fej"):
        dataset_settings(ds, {"fej": True, "invariant": True})


def test_dataset_line_names_the_refused_sightings(tmp_path, capsys):
    """Known ids on a simulated MRCLAM recording with gross ranges: the loader's gate
    refuses some, summary.json counts them and the command's line says so."""
    import json

    import numpy as np

    from slamnav.cli.main import main
    from slamnav.datasets.mrclam_sim import write_mrclam_like

    write_mrclam_like(tmp_path / "rec", np.random.default_rng(3), duration_s=60.0)
    out = tmp_path / "o"
    assert main(["dataset", "mrclam", str(tmp_path / "rec"), "--robot", "1", "--known-ids",
                 "--out", str(out), "--no-figures", "-q"]) == 0
    n = json.loads((out / "summary.json").read_text())["counts"]["outlier"]
    assert n > 0
    assert f"{n} sighting(s) refused" in capsys.readouterr().out
