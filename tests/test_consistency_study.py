"""Consistency study and summaries over a toy sweep (a filter that is consistent or not)."""

from __future__ import annotations

import numpy as np

from slamnav.config import Settings, load_settings
from slamnav.config.base import apply_overrides
from slamnav.experiments import sweep as sw
from slamnav.experiments.consistency import study, study_table, write_study
from slamnav.experiments.engines import SerialEngine
from slamnav.experiments.runners import RunOutput
from slamnav.experiments.summary import summarize


class Fake(Settings):
    overconfidence: float = 1.0  # NEES multiplier: 1 = consistent
    steps: int = 120


def fake_resolve(scenario, overrides):
    return load_settings(Fake, apply_overrides({}, overrides))


def fake_filter(settings: Fake, seed: int, out_dir):
    rng = np.random.default_rng(seed)
    t = np.arange(settings.steps) * 0.1
    nees = rng.chisquare(3, settings.steps) * settings.overconfidence
    nis_t = np.repeat(t, 3)  # three innovations per step
    nis = rng.chisquare(2, nis_t.size) * settings.overconfidence
    lm = rng.chisquare(2, 8) * settings.overconfidence
    return RunOutput(metrics={"success": bool(seed % 4 != 0),
                              "mean_pose_nees": float(nees.mean()),
                              "map_nees_sum": float(lm.sum()), "map_nees_count": 8,
                              "status": "reached" if seed % 2 else "timeout"},
                     series={"nees_t": t, "nees": nees, "nis_t": nis_t, "nis": nis})


def _run(tmp_path):
    plan = sw.plan_sweep("fake", range(30), axes={"overconfidence": [1.0, 2.5]},
                         resolve=fake_resolve, runner="test_consistency_study:fake_filter",
                         kind="fake")
    sw.run_sweep(plan, tmp_path, SerialEngine())
    return plan


def test_study_separates_consistent_from_overconfident(tmp_path):
    plan = _run(tmp_path)
    groups = study(plan, tmp_path)
    assert [g.label for g in groups] == ["overconfidence=1", "overconfidence=2.5"]
    good, bad = groups
    assert good.n_runs == bad.n_runs == 30
    assert good.curves["pose_nees"].fraction_inside > 0.85
    assert bad.curves["pose_nees"].fraction_inside < 0.05
    assert good.curves["nis"].n[0] == 90 and good.curves["nis"].fraction_inside > 0.85
    assert good.map["map_nees_inside"] is True and bad.map["map_nees_inside"] is False
    rows = study_table(groups)
    assert rows[0]["runs"] == 30 and rows[1]["pose_nees_above"] > 0.9
    paths = write_study(groups, tmp_path)
    names = {p.name for p in paths}
    assert {"consistency.csv", "consistency.md", "consistency_00.png",
            "consistency_comparison.png"} <= names
    assert all(p.stat().st_size > 0 for p in paths)
    assert "| 2.5 | 30 |" in (tmp_path / "consistency.md").read_text()


def test_summary_groups_by_swept_parameter(tmp_path):
    plan = _run(tmp_path)
    paths = summarize(plan, tmp_path)
    text = (tmp_path / "summary.csv").read_text().splitlines()
    assert text[0] == "parameter,value,metric,n,mean,std,median,min,max"
    rate = [l for l in text if l.startswith("overconfidence,1,success,")]
    assert len(rate) == 1 and float(rate[0].split(",")[4]) == 22 / 30  # seeds % 4 != 0
    status = [l for l in text if l.startswith("(all),(all),status=reached,")]
    assert float(status[0].split(",")[4]) == 0.5
    md = (tmp_path / "summary.md").read_text()
    assert "## by overconfidence" in md and "| overconfidence |" in md
    assert any(p.name == "metric_vs_overconfidence.png" for p in paths)
    png = (tmp_path / "figures" / "metric_vs_overconfidence.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    # the dots' jitter comes from the seed given, and summary.md records it
    assert "jittered sideways with seed 0." in md
    summarize(plan, tmp_path, jitter_seed=5)
    assert "jittered sideways with seed 5." in (tmp_path / "summary.md").read_text()
    assert (tmp_path / "figures" / "metric_vs_overconfidence.png").read_bytes() != png
    summarize(plan, tmp_path)
    assert (tmp_path / "figures" / "metric_vs_overconfidence.png").read_bytes() == png
