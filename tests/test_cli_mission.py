"""`slamnav mission`: exit codes, output, bad input."""

import json

import pytest

from slamnav.cli.main import main


def test_mission_runs_and_prints_where_the_report_is(tmp_path, capsys):
    out = tmp_path / "m"
    rc = main(["mission", "small-mission", "--out", str(out), "--seed", "2",
               "--no-animation", "--no-dead-reckoning", "-q"])
    captured = capsys.readouterr()
    assert rc == 0
    assert captured.out.strip() == f"report: {out / 'index.html'}"
    s = json.loads((out / "summary.json").read_text())
    assert s["seed"] == 2 and s["returned_home"] is True
    assert (out / "index.html").is_file() and not (out / "animation.gif").exists()


def test_failed_mission_exits_1(tmp_path, capsys):
    rc = main(["mission", "small-mission", "--out", str(tmp_path / "f"),
               "--set", "mission.goal_time_s=1", "--no-report", "--no-dead-reckoning"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "failed(to_goal: timeout)" in out
    assert "report: " in out and out.strip().endswith("summary.json")


@pytest.mark.parametrize("args, where", [
    (["nosuch-scenario"], "no such scenario"),
    (["--set", "mision.x=1"], "did you mean 'mission'"),
    (["--set", "mission.home_tolerance_m=-1"], "mission.home_tolerance_m"),
    (["--set", "mission.home_tolerance_m=0.9"], "home_tolerance_m must not exceed"),
    (["--set", "nokeyvalue"], "KEY=VALUE"),
    (["small-loop"], "no goal"),
    (["--seed", "-3"], "--seed"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, where):
    rc = main(["mission", *args, "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and where in err[0]
    assert "Traceback" not in err[0]


def test_out_that_is_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["mission", "--out", str(f)]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_missing_out_is_a_usage_error(capsys):
    assert main(["mission"]) == 2
    assert "--out" in capsys.readouterr().err
