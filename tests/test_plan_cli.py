"""`slamnav plan`: files, statuses, exit codes, one-line errors."""

import csv
import json
import math

import numpy as np
import pytest

from slamnav.cli.main import main


@pytest.fixture()
def map_csv(tmp_path):
    p = tmp_path / "map.csv"
    p.write_text("id,x,y,var_x,cov_xy,var_y\n1,3,0.2,0.01,0,0.01\n2,5,-0.5,0.04,0.01,0.02\n"
                 "3,6,1.5,0,0,0\n")
    return p


def _read_path(p):
    rows = list(csv.reader(open(p)))
    assert rows[0] == ["x", "y"]
    return np.array([[float(a), float(b)] for a, b in rows[1:]]).reshape(-1, 2)


def test_plan_writes_route_summary_value_and_figure(map_csv, tmp_path):
    out = tmp_path / "o"
    rc = main(["plan", str(map_csv), "--start", "0,0", "--goal", "9,0", "--resolution", "0.1",
               "--robot-radius", "0.3", "--margin", "0.1", "--sigma-k", "2", "--out", str(out)])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "reached" and s["cells"] == s["grid_shape"][0] * s["grid_shape"][1]
    assert s["settings"]["sigma_k"] == 2.0 and "dp" in s["time_s"]
    path = _read_path(out / "path.csv")
    assert np.allclose(path[0], [0, 0]) and np.allclose(path[-1], [9, 0])
    assert s["length_m"] == pytest.approx(np.hypot(*np.diff(path, axis=0).T).sum(), rel=1e-6)
    z = np.load(out / "plan.npz")
    assert z["value"].shape == z["dead"].shape == (len(z["ys"]), len(z["xs"]))
    assert (out / "plan.png").stat().st_size > 10_000


def test_stagewise_method_and_no_figure(map_csv, tmp_path):
    out = tmp_path / "o"
    rc = main(["plan", str(map_csv), "--start", "0,0", "--goal", "9,0", "--method", "stagewise",
               "--stage-fan", "2", "--no-figure", "--out", str(out)])
    s = json.loads((out / "summary.json").read_text())
    assert rc == 0 and s["method"] == "stagewise" and not (out / "plan.png").exists()


def test_unreachable_goal_exits_1_with_no_path_and_an_empty_route(tmp_path):
    ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    lines = ["id,x,y,var_x,cov_xy,var_y"] + [
        f"{i},{2 * math.cos(a):.5f},{2 * math.sin(a):.5f},0,0,0" for i, a in enumerate(ang)]
    m = tmp_path / "ring.csv"
    m.write_text("\n".join(lines) + "\n")
    out = tmp_path / "o"
    rc = main(["plan", str(m), "--start", "-4,0", "--goal", "0,0", "--resolution", "0.05",
               "--out", str(out), "--no-figure"])
    s = json.loads((out / "summary.json").read_text())
    assert rc == 1 and s["status"] == "no_path" and s["length_m"] is None
    assert len(_read_path(out / "path.csv")) == 0


@pytest.mark.parametrize("args, needle", [
    (["--start", "0,a", "--goal", "1,1"], "--start"),
    (["--start", "0,0", "--goal", "1,1,2"], "--goal"),
    (["--start", "0,0", "--goal", "1,1", "--resolution", "-1"], "resolution_m"),
    (["--start", "0,0", "--goal", "nan,1"], "non-finite"),
])
def test_bad_options_give_one_line_and_exit_2(map_csv, tmp_path, capsys, args, needle):
    rc = main(["plan", str(map_csv), *args, "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and needle in err and len(err.splitlines()) == 1


def test_bad_map_and_config_give_one_line_and_exit_2(tmp_path, map_csv, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("id,x,y,var_x,cov_xy,var_y\n1,3,nan,0,0,0\n")
    assert main(["plan", str(bad), "--start", "0,0", "--goal", "1,1", "--out",
                 str(tmp_path / "o")]) == 2
    assert "bad.csv:2" in capsys.readouterr().err
    assert main(["plan", str(tmp_path / "none.csv"), "--start", "0,0", "--goal", "1,1",
                 "--out", str(tmp_path / "o")]) == 2
    assert "file not found" in capsys.readouterr().err
    cfg = tmp_path / "c.toml"
    cfg.write_text("[planner]\nresoluton_m = 0.1\n")
    assert main(["plan", str(map_csv), "--start", "0,0", "--goal", "1,1", "--config", str(cfg),
                 "--out", str(tmp_path / "o")]) == 2
    assert "did you mean 'resolution_m'" in capsys.readouterr().err


def test_config_file_is_read_and_options_override_it(map_csv, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[planner]\nresolution_m = 0.2\nmargin_m = 0.3\n")
    out = tmp_path / "o"
    assert main(["plan", str(map_csv), "--start", "0,0", "--goal", "9,0", "--config", str(cfg),
                 "--margin", "0.05", "--no-figure", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["resolution_m"] == 0.2 and s["settings"]["margin_m"] == 0.05


def test_unknown_space_from_a_poses_file(map_csv, tmp_path, capsys):
    poses = tmp_path / "poses.csv"
    head = "t,x,y,theta,var_x,cov_xy,cov_xtheta,var_y,cov_ytheta,var_theta\n"
    poses.write_text(head + "".join(f"{k},{0.5 * k},0,0,0,0,0,0,0,0\n" for k in range(19)))
    base = ["plan", str(map_csv), "--start", "0,0", "--goal", "9,0", "--no-figure"]
    rc = main(base + ["--seen-from", str(poses), "--seen-radius", "0.15", "--unknown",
                      "blocked", "--out", str(tmp_path / "a")])
    s = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert rc == 1 and s["status"] == "no_path"  # landmark 1 blocks the only seen corridor
    rc = main(base + ["--seen-from", str(poses), "--seen-radius", "3", "--unknown", "blocked",
                      "--out", str(tmp_path / "b")])
    path = _read_path(tmp_path / "b" / "path.csv")
    assert rc == 0 and np.abs(path[:, 1]).max() <= 3.0
    assert main(base + ["--unknown", "blocked", "--out", str(tmp_path / "c")]) == 2
    assert "--seen-from" in capsys.readouterr().err


def test_same_input_writes_the_same_bytes(map_csv, tmp_path):
    outs = [tmp_path / "a", tmp_path / "b"]
    for o in outs:
        assert main(["plan", str(map_csv), "--start", "0,0", "--goal", "9,0", "--resolution",
                     "0.1", "--out", str(o)]) == 0
    for name in ("path.csv", "raw_path.csv", "plan.npz", "plan.png"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name
    z = np.load(outs[0] / "plan.npz")
    assert set(z.files) == {"xs", "ys", "value", "dead"} and z["dead"].dtype == bool
