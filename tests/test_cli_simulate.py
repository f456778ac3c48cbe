"""`slamnav scenarios` and `slamnav simulate`: files, reproducibility, errors → exit 2."""

import subprocess
import sys

import pytest

from slamnav.cli.main import main
from slamnav.io.eventlog import read_log
from slamnav.scenarios import list_scenarios
from slamnav.types import Obs


def test_scenarios_lists_one_per_line_name_first(capsys):
    assert main(["scenarios"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [n for n, _ in list_scenarios()]
    assert [ln.split()[0] for ln in lines] == names
    assert "thesis-80" in names
    assert main(["scenarios", "--names-only"]) == 0
    assert capsys.readouterr().out.split() == names


def test_simulate_writes_the_files_and_reruns_identically(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "small-loop", "--out", str(out), "--seed", "3",
                 "--set", "duration_s=5"]) == 0
    said = capsys.readouterr().out
    assert "small-loop seed 3: 50 steps" in said
    for name in ("log.txt", "truth.txt", "scenario.toml", "simulation.json", "world.png"):
        assert (out / name).is_file(), name
    assert (out / "world.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "TRUTH" not in (out / "log.txt").read_text()
    assert "LANDMARK" not in (out / "log.txt").read_text()
    assert all(r.id is None for r in read_log(out / "log.txt") if isinstance(r, Obs))
    again = tmp_path / "again"
    assert main(["simulate", str(out / "scenario.toml"), "--out", str(again), "-q",
                 "--no-figure"]) == 0
    assert capsys.readouterr().out == ""
    for name in ("log.txt", "truth.txt", "scenario.toml"):
        assert (again / name).read_bytes() == (out / name).read_bytes(), name
    third = tmp_path / "third"  # a run folder works as the scenario too
    assert main(["simulate", str(out), "--out", str(third), "-q", "--no-figure"]) == 0
    assert (third / "log.txt").read_bytes() == (out / "log.txt").read_bytes()


def test_with_ids(tmp_path):
    out = tmp_path / "ids"
    assert main(["simulate", "small-loop", "--out", str(out), "--with-ids", "--no-figure",
                 "-q", "--set", "duration_s=2"]) == 0
    obs = [r for r in read_log(out / "log.txt") if isinstance(r, Obs)]
    assert obs and all(r.id is not None for r in obs)


@pytest.mark.parametrize("args, words", [
    (["nope"], "no such scenario or file 'nope'"),
    (["small-loop", "--set", "sensor.max_range_m=-1"], "sensor.max_range_m: Input should be"),
    (["small-loop", "--set", "sensor.max_rang=1"], "did you mean 'max_range_m'"),
    (["small-loop", "--set", "novalue"], "--set expects KEY=VALUE"),
    (["MISSING.toml"], "MISSING.toml: file not found"),
])
def test_bad_input_gives_one_line_and_exit_2(tmp_path, capsys, args, words):
    rc = main(["simulate", *args, "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and words in err
    assert not (tmp_path / "x" / "log.txt").exists()


def test_unknown_key_in_a_file_from_the_shell(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('duration_s = 5.0\n[world]\nkind = "random_landmarks"\nn = 3\n'
                   '[sensor]\npreset = "range_bearing"\nmax_range = 4.0\n')
    p = subprocess.run([sys.executable, "-m", "slamnav", "simulate", str(bad), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert "bad.toml: sensor.max_range: unknown key; did you mean 'max_range_m'?" in p.stderr


def test_help_explains_every_option(capsys):
    with pytest.raises(SystemExit) as ei:
        from slamnav.cli.cmd_simulate import command
        command.main(["--help"], prog_name="slamnav simulate", standalone_mode=True)
    assert ei.value.code == 0
    text = capsys.readouterr().out
    for opt in ("--out", "--seed", "--with-ids", "--set", "--figure", "--progress",
                "--quiet"):
        assert opt in text
    assert main(["--help"]) == 0
    assert "simulate" in capsys.readouterr().out
