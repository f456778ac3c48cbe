"""Reproduction of figs 5.31–5.34 and the gain sweep (small, fast versions)."""

import json

import numpy as np

from slamnav.experiments.field_repro import (THESIS_PAIRS, compare_escapes,
                                             reproduce_field, run_pair, sweep_gains)


def test_four_thesis_pairs_write_tables_and_figure(tmp_path):
    res = reproduce_field(tmp_path, n_maps=1, sweep=False, escapes=False)
    rows = res["pairs"]
    assert [(r["eta"], r["xi"]) for r in rows] == list(THESIS_PAIRS)
    for r in rows:
        assert r["status"] in ("reached", "local_minimum", "collision", "timeout")
        assert r["reached"] == (r["status"] == "reached")
        if r["reached"]:
            assert r["goal_error_m"] <= 0.2
    assert (tmp_path / "field_fig_5_31-34.png").stat().st_size > 20_000
    j = json.loads((tmp_path / "field_repro.json").read_text())
    assert j["pairs"] == rows and j["world"]["n"] == 20
    assert (tmp_path / "field_pairs.csv").read_text().splitlines()[0].startswith("figure,eta")


def test_higher_attraction_gets_closer_to_obstacles():
    # same eta, more xi: the attraction beats the repulsion nearer the trunks
    _, lo, _ = run_pair(20.0, 10.0)
    _, hi, _ = run_pair(20.0, 15.0)
    assert lo.status == hi.status == "reached"
    assert hi.min_clearance_m < lo.min_clearance_m


def test_sweep_rows_are_consistent():
    rows = sweep_gains(n_maps=2, etas=(10.0, 40.0), xis=(2.0, 15.0), rho0s=(1.0,))
    assert len(rows) == 4
    for r in rows:
        total = (r["success_rate"] + r["local_minimum_rate"] + r["collision_rate"]
                 + r["timeout_rate"])
        assert abs(total - 1.0) < 1e-9 and r["n"] == 2
        if r["success_rate"] > 0:
            assert r["mean_path_length_m"] >= 20.0 - 0.2
    # sweep cells on the same maps are deterministic
    again = sweep_gains(n_maps=2, etas=(10.0,), xis=(2.0,), rho0s=(1.0,))
    assert again[0] == rows[0]


def test_escape_comparison_ranks_the_classical_field_last():
    rows = {r["escape"]: r for r in compare_escapes(escapes=("none", "virtual_obstacle"),
                                                    gains=((20.0, 2.0),), offsets=(0.0,))}
    assert rows["none"]["success_rate"] == 0.0
    assert rows["virtual_obstacle"]["success_rate"] == 1.0
    assert rows["virtual_obstacle"]["collision_rate"] == 0.0
    assert np.isfinite(rows["virtual_obstacle"]["mean_path_length_m"])


def test_closed_loop_pairs_use_the_classical_field_and_report_truthfully(tmp_path):
    res = reproduce_field(tmp_path, n_maps=1, sweep=False, escapes=False, figures=False,
                          closed_loop=True)
    rows = res["closed_loop"]
    assert [(r["eta"], r["xi"]) for r in rows] == list(THESIS_PAIRS)
    for r in rows:
        assert r["escape"] == "none"  # default-mission's "auto" must not leak in
        assert r["status"] in ("reached", "reached_estimate_only", "local_minimum",
                               "collision", "timeout")
        if r["status"] in ("reached", "reached_estimate_only"):
            assert r["est_goal_error_m"] <= 0.2
            assert (r["status"] == "reached") == (r["true_goal_error_m"] <= 0.2)
    j = json.loads((tmp_path / "field_repro.json").read_text())
    assert j["closed_loop"] == rows
    assert (tmp_path / "field_closed_loop.csv").read_text().startswith("figure,eta,xi")


def test_escape_comparison_draws_from_the_seed_it_is_given():
    kw = dict(escapes=("random_walk",), gains=((20.0, 2.0),), offsets=(0.0,))
    default = compare_escapes(**kw)
    assert compare_escapes(**kw, seed=0) == default           # the old fixed stream
    assert compare_escapes(**kw, seed=1) != default           # the seed reaches the walk


def test_reproduce_field_passes_and_records_the_escape_seed(tmp_path, monkeypatch):
    from slamnav.experiments import field_repro
    seen = []

    def spy(*, seed):
        seen.append(seed)
        return [{"escape": "random_walk", "n": 1}]

    monkeypatch.setattr(field_repro, "compare_escapes", spy)
    reproduce_field(tmp_path, n_maps=1, sweep=False, figures=False, escape_seed=7)
    assert seen == [7]
    assert json.loads((tmp_path / "field_repro.json").read_text())["escape_seed"] == 7
