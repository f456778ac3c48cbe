"""The viewer's readers and payload (no browser): decimation, rounding, errors, sizes."""

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from slamnav.cli.main import main
from slamnav.errors import InputError
from slamnav.io.eventlog import write_log
from slamnav.io.mapfile import write_map_csv
from slamnav.types import Landmark, Obs, Odom, Truth
from slamnav.io.results import POSES_HEADER
from slamnav.io.results import read_poses_csv as read_poses
from slamnav.viz.viewer import build_payload, load_run, render_html, write_viewer


def make_result_dir(d: Path, *, n_poses=400, n_landmarks=30, seed=0, history=True,
                    log=True, grids=True, paths=True, snapshots=40) -> Path:
    """A synthetic result directory in the C9 formats (a robot on a loop)."""
    rng = np.random.default_rng(seed)
    d.mkdir(parents=True, exist_ok=True)
    t = np.linspace(0.0, 0.1 * (n_poses - 1), n_poses)
    ang = 2 * math.pi * t / max(t[-1], 1e-9)
    R = 10.0
    true = np.column_stack([R * np.cos(ang), R * np.sin(ang), ang + math.pi / 2])
    est = true + np.column_stack([0.02 * np.sin(3 * ang) * t / t[-1] * 10,
                                  0.02 * np.cos(2 * ang) * t / t[-1] * 10,
                                  0.01 * np.sin(ang)])
    var = 1e-4 + 1e-3 * t
    z = np.zeros(n_poses)
    cols = np.column_stack([t, est, var, 0.1 * var, z, var, z, 0.01 * var])
    np.savetxt(d / "poses.csv", cols, delimiter=",", fmt="%.17g",
               header=",".join(POSES_HEADER), comments="")
    lm = rng.uniform(-15, 15, size=(n_landmarks, 2))
    ids = np.arange(n_landmarks)
    covs = np.tile(np.diag([0.04, 0.01]), (n_landmarks, 1, 1))
    write_map_csv(d / "map.csv", ids, lm + 0.05, covs)
    if history:
        st = np.linspace(0, t[-1], snapshots)
        sizes = np.round(np.linspace(1, n_landmarks, snapshots)).astype(int)
        off = np.concatenate([[0], np.cumsum(sizes)])
        hid = np.concatenate([ids[:s] for s in sizes])
        hmean = np.concatenate([lm[:s] for s in sizes])
        hcov = np.concatenate([covs[:s] for s in sizes])
        np.savez(d / "map_history.npz", t=st, offsets=off, ids=hid, means=hmean, covs=hcov)
    recs = []
    truth = [Landmark(int(i), float(x), float(y)) for i, (x, y) in zip(ids, lm)]
    for k in range(n_poses if log else 0):
        truth.append(Truth(float(t[k]), *map(float, true[k])))
        if k:
            recs.append(Odom(float(t[k]), np.array([R * (ang[k] - ang[k - 1]), 0.0,
                                                    ang[k] - ang[k - 1]])))
        rel = lm - true[k, :2]
        rng_ = np.hypot(rel[:, 0], rel[:, 1])
        bea = np.arctan2(rel[:, 1], rel[:, 0]) - true[k, 2]
        for j in np.nonzero(rng_ < 8.0)[0]:
            recs.append(Obs(float(t[k]), float(rng_[j]),
                            float((bea[j] + math.pi) % (2 * math.pi) - math.pi), int(j)))
    if log:
        write_log(d / "log.txt", recs)
        write_log(d / "truth.txt", truth)
    (d / "summary.json").write_text(json.dumps({"n_landmarks": n_landmarks, "seed": seed,
                                                "timing": {"total_s": 1.5},
                                                "settings": {"huge": list(range(5))}}))
    if paths:
        for name, pts in (("path_to_goal", true[: n_poses // 2, :2]),
                          ("route_home", true[n_poses // 2:, :2][::-1]),
                          ("path_home", true[n_poses // 2:, :2][::-1] + 0.1)):
            with open(d / f"{name}.csv", "w") as fh:
                fh.write("x,y\n" + "".join(f"{x:.6f},{y:.6f}\n" for x, y in pts))
    if grids:
        xs = np.linspace(-16, 16, 81)
        ys = np.linspace(-16, 16, 61)
        X, Y = np.meshgrid(xs, ys)
        U = 0.5 * ((X - 10) ** 2 + Y ** 2)
        for p in lm[:5]:
            U += 1.0 / np.maximum(np.hypot(X - p[0], Y - p[1]), 0.05)
        value = np.hypot(X + 10, Y)
        dead = np.hypot(X - lm[0, 0], Y - lm[0, 1]) < 1.5
        value[dead] = np.inf
        np.savez(d / "field.npz", xs=xs, ys=ys, U=U)
        np.savez(d / "plan.npz", xs=xs, ys=ys, value=value, dead=dead)
    return d


def test_payload_has_everything_from_a_full_directory(tmp_path):
    d = make_result_dir(tmp_path / "run")
    run = load_run(d)
    p = build_payload(run)
    assert p["nPoses"] == 400 and len(p["frames"]["t"]) == 400
    # mm rounding of the first pose
    t, poses, covs = read_poses(d / "poses.csv")
    assert p["frames"]["x"][0] == round(poses[0, 0] * 1000)
    assert p["truth"] is not None and len(p["truth"]["x"]) == 400
    assert p["map"]["mode"] == "history" and len(p["map"]["snaps"]) == 40
    assert p["trueLandmarks"]["id"] == list(range(30))
    assert set(p["paths"]) == {"path_to_goal", "route_home", "path_home"}
    assert set(p["grids"]) == {"field", "value", "dead"}
    names = [pl["name"] for pl in p["plots"]]
    assert names[0] == "position error" and "pose NEES (3 dof)" in names
    assert "landmarks in map" in names
    assert p["rays"]["off"][0] == 0 and len(p["rays"]["off"]) == 401
    assert p["rays"]["off"][-1] == len(p["rays"]["r"]) == len(p["rays"]["b"])
    assert p["info"]["summary"]["timing.total_s"] == 1.5
    assert "settings.huge" not in p["info"]["summary"]


def test_errors_and_band_match_the_files(tmp_path):
    d = make_result_dir(tmp_path / "run", n_poses=50, grids=False, paths=False)
    p = build_payload(load_run(d))
    t, poses, covs = read_poses(d / "poses.csv")
    xe = next(pl for pl in p["plots"] if pl["name"] == "x error")
    # truth is sampled at the pose times here, so the error is exact to rounding
    from slamnav.io.eventlog import read_log
    tr = [r for r in read_log(d / "truth.txt") if isinstance(r, Truth)]
    k = 1 / xe["scale"]
    assert xe["y"][10] == round((poses[10, 0] - tr[10].x) * k)
    assert xe["band"][10] == round(2 * math.sqrt(covs[10, 0, 0]) * k)
    nees = next(pl for pl in p["plots"] if pl["name"] == "pose NEES (3 dof)")
    e = np.array([poses[10, 0] - tr[10].x, poses[10, 1] - tr[10].y, poses[10, 2] - tr[10].th])
    assert nees["y"][10] * nees["scale"] == pytest.approx(e @ np.linalg.solve(covs[10], e),
                                                          rel=1e-3, abs=2e-3)
    lo, hi = np.array(nees["lines"]) * nees["scale"]
    assert lo == pytest.approx(0.216, abs=1e-3) and hi == pytest.approx(9.348, abs=1e-3)


def test_rays_are_the_last_scan_of_each_frame_interval(tmp_path):
    d = make_result_dir(tmp_path / "run", n_poses=30, grids=False, paths=False, history=False)
    run = load_run(d)
    p = build_payload(run)
    obs = run.obs
    k = 12
    want = obs[obs[:, 0] == run.t[k]]
    off = p["rays"]["off"]
    assert off[k + 1] - off[k] == len(want)
    assert p["rays"]["r"][off[k]:off[k + 1]] == [round(r * 1000) for r in want[:, 1]]
    assert p["map"]["mode"] == "final" and p["map"]["ofFrame"] == [0] * 30


def test_decimation_caps_frames_rays_and_map(tmp_path):
    d = make_result_dir(tmp_path / "run", n_poses=5000, n_landmarks=60, snapshots=500,
                        grids=False, log=False)
    write_fast_log(d / "log.txt", read_poses(d / "poses.csv")[0], scan_every=1)
    p = build_payload(load_run(d), max_frames=300, max_rays=3, max_map_entries=2000)
    f = p["frames"]
    assert len(f["t"]) == 300 and f["src"][0] == 0 and f["src"][-1] == 4999
    assert f["t"][-1] == round(read_poses(d / "poses.csv")[0][-1] * 1000)
    assert max(np.diff(p["rays"]["off"])) <= 3
    assert sum(len(s["x"]) for s in p["map"]["snaps"]) <= 2000
    # the last frame shows the last snapshot (the final map)
    last = p["map"]["snaps"][p["map"]["ofFrame"][-1]]
    assert len(last["x"]) == 60
    counts = next(pl for pl in p["plots"] if pl["name"] == "landmarks in map")["y"]
    assert counts[-1] == 60 and counts == sorted(counts)


def test_minimal_directory_has_only_poses(tmp_path):
    d = tmp_path / "min"
    d.mkdir()
    (d / "poses.csv").write_text("t,x,y,theta\n0,0,0,0\n1,1,0,0.1\n")
    p = build_payload(load_run(d))
    assert p["truth"] is None and p["rays"] is None and p["map"]["mode"] == "none"
    assert p["plots"] == [] and p["grids"] == {}
    assert p["bounds"][0] < 0 < 1 < p["bounds"][2]


def test_gps_truth_csv_gives_position_only_nees_and_gaps(tmp_path):
    d = tmp_path / "ds"
    d.mkdir()
    rows = "".join(f"{k},{0.1 * k},0,0\n" for k in range(101))
    (d / "poses.csv").write_text("t,x,y,theta\n" + rows)
    # GPS with a 5 s hole between t=2 and t=7
    g = "".join(f"{k * 0.2:.1f},{0.02 * k},0.05\n" for k in range(11))
    g += "".join(f"{7 + k * 0.2:.1f},{0.7 + 0.02 * k},0.05\n" for k in range(50))
    (d / "gps.csv").write_text("t,x,y\n" + g)
    p = build_payload(load_run(d))
    assert p["truth"]["source"] == "gps.csv" and p["truth"]["th"] is None
    assert p["truth"]["x"][4] is None           # t = 4 s lies in the hole
    assert p["truth"]["y"][1] == 50
    names = [pl["name"] for pl in p["plots"]]
    assert "θ error" not in names and all("3 dof" not in n for n in names)


def test_without_poses_the_truth_or_path_csv_is_the_robot(tmp_path):
    d = make_result_dir(tmp_path / "sim", n_poses=40, grids=False, paths=False,
                        history=False)
    (d / "poses.csv").unlink()
    (d / "map.csv").unlink()
    run = load_run(d)
    p = build_payload(run)
    assert p["robotSource"] == "truth" and p["truth"] is None and p["plots"] == []
    assert p["frames"]["x"][0] == 10_000 and p["rays"]["off"][-1] > 0
    assert any("ground truth" in n for n in p["notes"])
    f = tmp_path / "field"
    f.mkdir()
    (f / "path.csv").write_text("x,y\n0,0\n1,0\n1,1\n")
    p = build_payload(load_run(f))
    assert p["robotSource"] == "path" and p["frames"]["th"] == [0, 1571, 1571]
    assert p["paths"]["path"]["x"] == [0, 1000, 1000]


def test_gps_truth_txt_without_heading_and_dead_reckoning_track(tmp_path):
    d = tmp_path / "ds"
    d.mkdir()
    (d / "poses.csv").write_text("t,x,y,theta\n0,0,0,0.5\n1,1,0,0.5\n2,2,0,0.5\n")
    (d / "truth.txt").write_text("# slamnav-log 1\n# truth-heading none (GPS): TRUTH th is 0\n"
                                 "TRUTH 0 0 0.1 0\nTRUTH 1 1 0.1 0\nTRUTH 2 2 0.1 0\n")
    (d / "dead_reckoning.csv").write_text("t,x,y,theta\n0,0,0,0\n2,2,-1,0\n")
    p = build_payload(load_run(d))
    assert p["truth"]["th"] is None and p["truth"]["y"] == [100, 100, 100]
    assert "pose NEES (2 dof)" in [pl["name"] for pl in p["plots"]]
    assert p["tracks"]["dead_reckoning"] == {"t": [0, 2000], "x": [0, 2000], "y": [0, -1000]}


@pytest.mark.parametrize("name,text,line", [
    ("poses.csv", "t,x,y\n0,0,0\n", 1),
    ("poses.csv", "t,x,y,theta\n0,0,0,0\n1,a,0,0\n", 3),
    ("poses.csv", "t,x,y,theta\n0,0,0,0\n1,nan,0,0\n", 3),
    ("poses.csv", "t,x,y,theta\n1,0,0,0\n0,0,0,0\n", 3),
    ("poses.csv", "t,x,y,theta\n0,0,0\n", 2),
    ("path_home.csv", "x,y\n1,2\n3\n", 3),
    ("log.txt", "OBS 0 1\n", 1),
    ("truth.txt", "TRUTH 0 1 2 x\n", 1),
])
def test_malformed_files_name_file_and_line(tmp_path, name, text, line):
    d = tmp_path / "bad"
    d.mkdir()
    (d / "poses.csv").write_text("t,x,y,theta\n0,0,0,0\n")
    (d / name).write_text(text)
    with pytest.raises(InputError) as ei:
        load_run(d)
    assert ei.value.path.endswith(name) and ei.value.line == line


def test_bad_npz_and_missing_poses(tmp_path):
    d = tmp_path / "bad"
    d.mkdir()
    with pytest.raises(InputError, match="poses.csv: file not found"):
        load_run(d)
    (d / "poses.csv").write_text("t,x,y,theta\n0,0,0,0\n")
    (d / "field.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="field.npz"):
        load_run(d)
    np.savez(d / "field.npz", xs=np.arange(3.0), ys=np.arange(4.0), U=np.zeros((3, 4)))
    with pytest.raises(InputError) as ei:
        load_run(d)
    assert ei.value.key == "U"
    (d / "field.npz").unlink()
    np.savez(d / "plan.npz", xs=np.arange(3.0), ys=np.arange(4.0), value=np.zeros((4, 3)))
    with pytest.raises(InputError) as ei:
        load_run(d)
    assert ei.value.key == "dead"


def test_html_is_self_contained_and_deterministic(tmp_path):
    d = make_result_dir(tmp_path / "run", n_poses=200)
    (d / "summary.json").write_text(json.dumps({"note": "</script><b>x</b>"}))
    a = write_viewer(d, tmp_path / "a.html")
    b = write_viewer(d, tmp_path / "b.html")
    text = a.read_text()
    assert a.read_bytes() == b.read_bytes()
    # no network: no external src/href and the payload cannot close its script tag
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)
    assert "http://" not in text and "https://" not in text
    assert text.count("</script>") == 2
    payload = re.search(r'id="slamnav-data">(.*?)</script>', text, re.S).group(1)
    assert json.loads(payload)["info"]["summary"]["note"] == "</script><b>x</b>"


def test_render_escapes_title():
    p = {"title": "<run & co>"}
    html = render_html(p)
    assert "<title>&lt;run &amp; co&gt; — slamnav viewer</title>" in html


def test_cli_view_writes_page_and_bad_input_exits_2(tmp_path, capsys):
    d = make_result_dir(tmp_path / "run", n_poses=100, grids=False)
    out = tmp_path / "v.html"
    assert main(["view", str(d), "--out", str(out), "--max-frames", "50"]) == 0
    assert out.is_file() and "wrote" in capsys.readouterr().out
    payload = json.loads(re.search(r'id="slamnav-data">(.*?)</script>', out.read_text(),
                                   re.S).group(1))
    assert len(payload["frames"]["t"]) == 50
    assert main(["view", str(d), "--no-rays", "--out", str(out)]) == 0
    (d / "poses.csv").write_text("t,x,y,theta\n0,0,zero,0\n")
    assert main(["view", str(d)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "poses.csv:2" in err[0]
    assert main(["view", str(tmp_path / "nope")]) == 2


def write_fast_log(path: Path, t: np.ndarray, scan_every=8, per_scan=7, seed=1):
    """A log with an ODOM per pose and a scan of OBS every few poses (Victoria-Park-like)."""
    rng = np.random.default_rng(seed)
    lines = ["# slamnav-log 1"]
    for k, tk in enumerate(t):
        if k:
            lines.append(f"ODOM {tk:.3f} 0.1 0 0.001")
        if k % scan_every == 0:
            for r, b in zip(rng.uniform(1, 30, per_scan), rng.uniform(-1.5, 1.5, per_scan)):
                lines.append(f"OBS {tk:.3f} {r:.3f} {b:.4f}")
    path.write_text("\n".join(lines) + "\n")
    return sum(1 for k in range(len(t)) if k % scan_every == 0) * per_scan


@pytest.mark.slow
def test_long_run_page_size_is_bounded(tmp_path):
    """60,000 poses, 300 landmarks, 600 map snapshots, 52,500 observations, field and plan
    grids: the page stays a few MB (printed with -s: the number in the README, "Interactive viewer")."""
    d = make_result_dir(tmp_path / "long", n_poses=60_000, n_landmarks=300, snapshots=600,
                        log=False, paths=False)
    n_obs = write_fast_log(d / "log.txt", read_poses(d / "poses.csv")[0])
    out = write_viewer(d, tmp_path / "long.html")
    size = out.stat().st_size
    payload = json.loads(re.search(r'id="slamnav-data">(.*?)</script>', out.read_text(),
                                   re.S).group(1))
    assert len(payload["frames"]["t"]) == 2000 and payload["rays"]["nObs"] == n_obs == 52_500
    assert sum(len(s["x"]) for s in payload["map"]["snaps"]) <= 60_000
    print(f"\nlong run: 60000 poses, 300 landmarks, 600 snapshots, {n_obs} obs -> "
          f"{size / 1e6:.2f} MB")
    assert size < 4_000_000, size


@pytest.mark.parametrize("info, title", [
    ({"summary": {"scenario": "default-mission", "seed": 0, "state": "done",
                  "returned_home": True}}, "default-mission seed 0: mission (done)"),
    ({"summary": {"scenario": "u-trap", "seed": 1, "status": "reached"}},
     "u-trap seed 1: navigation (reached)"),
    ({"summary": {"dataset": {"dataset": "mrclam"}, "settings": {"association": "nn"},
                  "counts": {}}}, "mrclam: EKF-SLAM (nn)"),
    ({"simulation": {"scenario": "small-loop", "seed": 4}}, "small-loop seed 4: simulation"),
    ({"summary": {"counts": {"scans": 3}, "settings": {"association": "jcbb"},
                  "log": "runs/x/log.txt"}}, "EKF-SLAM (jcbb) of runs/x/log.txt"),
    ({"summary": {"status": "local_minimum", "escapes": 0}}, "potential field: local_minimum"),
    ({"summary": {"status": "no_path", "grid_shape": [3, 4]}}, "DP plan: no_path"),
    ({}, "the-folder"),
])
def test_the_page_title_comes_from_the_run_not_the_folder(tmp_path, info, title):
    from slamnav.viz.viewer import run_title
    assert run_title(tmp_path / "the-folder", info) == title


def test_same_run_in_two_folders_gives_the_same_page(tmp_path):
    a = make_result_dir(tmp_path / "a", n_poses=50)
    b = make_result_dir(tmp_path / "b", n_poses=50)
    for d in (a, b):  # a run that says what it is (here: a simulation)
        (d / "summary.json").unlink()
        (d / "simulation.json").write_text(json.dumps({"scenario": "small-loop", "seed": 2}))
    assert write_viewer(a).read_bytes() == write_viewer(b).read_bytes()


def test_millimetres_of_nonsense_values_are_none_not_wrapped_integers():
    from slamnav.viz.viewer import _mm
    assert _mm([1.0, 0.0124, 2.5]) == [1000, 12, 2500]
    # 1e17 m is 1e20 mm: past int64, it must not wrap; inf and NaN are None too
    assert _mm([1e17, float("inf"), float("nan"), 3.0]) == [None, None, None, 3000]
