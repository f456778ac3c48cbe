"""Association scores against the true ids (slamnav.metrics.association_scores)."""

import numpy as np
import pytest

from slamnav.metrics import association_scores


def test_perfect_decisions():
    tr = [1, 2, 1, 3, 2]
    sc = association_scores(tr, [10, 20, 10, 30, 20], t=[0, 1, 2, 3, 4])
    assert sc["precision"] == 1.0 and sc["wrong"] == 0
    assert sc["landmarks"] == 3 == sc["true_landmarks"]
    assert sc["duplicates"] == 0 and sc["impure"] == 0 and sc["first_wrong_t"] is None
    assert sc["assigned_fraction"] == 1.0


def test_a_wrong_match_a_split_and_a_merge():
    # landmark 10 holds four sightings of 1 and one of 2 (a wrong match at t=4);
    # true landmark 3 is mapped twice (30, 31); landmark 40 merges 4 and 5 equally
    tr = [1, 1, 1, 1, 2, 3, 3, 4, 5, 2, -1]
    a = [10, 10, 10, 10, 10, 30, 31, 40, 40, 20, 10]
    t = np.arange(11.0)
    sc = association_scores(tr, a, t)
    assert sc["n_obs"] == 11 and sc["n_scored"] == 10     # the clutter sighting has no id
    assert sc["wrong"] == 2                               # 2 in landmark 10, one of 40's
    assert sc["precision"] == pytest.approx(8 / 10)
    assert sc["duplicates"] == 1                          # 30 and 31 both stand for 3
    assert sc["impure"] == 1                              # 40: half 4, half 5
    assert sc["first_wrong_t"] == 4.0


def test_unassigned_and_bad_input():
    sc = association_scores([1, 2, 2], [-1, -1, 7])
    assert sc["assigned_fraction"] == pytest.approx(1 / 3) and sc["precision"] == 1.0
    none = association_scores([1, 2], [-1, -1])
    assert none["precision"] is None and none["landmarks"] == 0
    with pytest.raises(ValueError):
        association_scores([1, 2], [1])


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    from slamnav.datasets.mrclam_sim import write_mrclam_like
    d = tmp_path_factory.mktemp("assoc")
    write_mrclam_like(d, np.random.default_rng(3), omega_scale=0.9, duration_s=150.0)
    return d


@pytest.mark.parametrize("hypotheses", [1, 8])
def test_unknown_ids_run_is_scored_against_the_datasets_ids(sim, hypotheses):
    """The loader keeps the true subject of each sighting (not on the OBS), the run its
    decisions (one filter, or the bank's best hypothesis): metrics.json gets the scores."""
    from slamnav.datasets import load_dataset
    from slamnav.datasets.runner import dataset_settings, run_dataset
    from slamnav.datasets.validation import validation_metrics
    from slamnav.types import Obs

    ds = load_dataset("mrclam", sim, robot=1)
    assert all(r.id is None for r in ds.records if isinstance(r, Obs))
    assert ds.obs_ids is not None and len(ds.obs_ids) == ds.n_obs
    res = run_dataset(ds, dataset_settings(ds, {"hypotheses": hypotheses}))
    sc = res.metrics["association_scores"]
    assert sc["n_scored"] == ds.n_obs and sc["true_landmarks"] >= 10
    assert sc["precision"] > 0.95 and sc["assigned_fraction"] > 0.8, sc
    # the decisions are the run's: every landmark of the map took sightings
    assert sc["landmarks"] >= res.metrics["landmarks_mapped"]
    row = validation_metrics(res)
    assert row["association.precision"] == sc["precision"]
    known = load_dataset("mrclam", sim, robot=1, known_ids=True)
    assert known.obs_ids is None
    kres = run_dataset(known, dataset_settings(known, known_ids=True))
    assert "association_scores" not in kres.metrics and kres.run.assignments is None


def test_slam_on_a_log_with_ids_scores_its_own_association(tmp_path, capsys):
    """`slamnav slam LOG --association jcbb --truth T` on a log written with the true
    ids (`simulate --with-ids`): the run ignores them, the scores use them."""
    from slamnav.cli.main import main

    sim = tmp_path / "sim"
    assert main(["simulate", "thesis-20", "--out", str(sim), "--seed", "1", "--with-ids",
                 "--set", "duration_s=40", "-q", "--no-figures"]) == 0
    out = tmp_path / "slam"
    assert main(["slam", str(sim / "log.txt"), "--association", "jcbb", "--truth",
                 str(sim / "truth.txt"), "--out", str(out)]) == 0
    assert "% right" in capsys.readouterr().out
    import json
    sc = json.loads((out / "metrics.json").read_text())["association_scores"]
    assert sc["n_scored"] > 500 and sc["precision"] > 0.95
    # with the ids used (known association) there is nothing to score
    out2 = tmp_path / "slam2"
    assert main(["slam", str(sim / "log.txt"), "--association", "known", "--truth",
                 str(sim / "truth.txt"), "--out", str(out2)]) == 0
    assert "association_scores" not in json.loads((out2 / "metrics.json").read_text())
