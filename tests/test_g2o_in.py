"""Reading a 2-D g2o graph in and solving it with the batch back-end (issue 16, item 5)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from slamnav.errors import LogFormatError
from slamnav.geometry.numdiff import numerical_jacobian
from slamnav.io.g2o import is_g2o, read_g2o
from slamnav.io.results import read_map_csv, read_poses_csv
from slamnav.smoothing.posegraph import point_in_pose

DATA = Path(__file__).parent / "data" / "gtsam"


def _main(args):
    from slamnav.cli.main import main
    return main([str(a) for a in args])


# ---------------------------------------------------------------- the EDGE_SE2_XY model
def test_point_in_pose_jacobians_match_finite_differences():
    gtsam = pytest.importorskip("gtsam", reason="the gtsam extra is not installed")
    rng = np.random.default_rng(4)
    for _ in range(5):
        x = rng.normal(size=3) * [3, 3, 2]
        p = rng.normal(size=2) * 4
        q, H_x, H_p = point_in_pose(x, p)
        X = gtsam.Pose2(*x)
        assert np.allclose(q, X.transformTo(p))

        def f_x(xi):
            Y = X.retract(xi)
            return point_in_pose(np.array([Y.x(), Y.y(), Y.theta()]), p)[0]
        assert np.allclose(H_x, numerical_jacobian(f_x, np.zeros(3)), atol=1e-6)
        assert np.allclose(H_p, numerical_jacobian(lambda pp: point_in_pose(x, pp)[0], p),
                           atol=1e-6)


# ---------------------------------------------------------------- reader
def _write(tmp_path, text, name="g.g2o"):
    f = tmp_path / name
    f.write_text(text)
    return f


_OK = ("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nVERTEX_XY 2 1 1\n"
       "EDGE_SE2 0 1 1 0 0 100 0 0 100 0 1000\nEDGE_SE2_XY 1 2 0 1 50 0 50\n")


def test_reader_reads_poses_points_edges_and_fix(tmp_path):
    g = read_g2o(_write(tmp_path, "# a comment\n" + _OK + "FIX 1\n"))
    assert sorted(g["poses"]) == [0, 1] and sorted(g["points"]) == [2]
    i, j, d, info = g["edges"][0]
    assert (i, j) == (0, 1) and np.allclose(d, [1, 0, 0]) and info[2, 2] == 1000
    assert g["point_edges"][0][3][0, 0] == 50 and g["fixed"] == [1]


@pytest.mark.parametrize("text, msg, line", [
    ("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1 1 0\n", "EDGE_SE2 needs 11 fields, got 4", 2),
    ("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n", "unknown g2o record 'VERTEX_SE3:QUAT'", 1),
    ("VERTEX_SE2 0 0 0 nan\n", "non-finite", 1),
    ("VERTEX_SE2 0 0 0 x\n", "non-numeric", 1),
    ("VERTEX_SE2 0.5 0 0 0\n", "not a non-negative integer", 1),
    ("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 0 1 0 0\n", "vertex 0 already defined on line 1", 2),
    ("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 0 1 2 0 1 0 1\n",
     "not positive definite", 3),
    ("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0 -1\n",
     "not positive definite", 3),
    (_OK + "EDGE_SE2_XY 1 2 0 1 1 0 0\n", "not positive definite", 6),
    ("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 7 1 0 0 1 0 0 1 0 1\n", "vertex 7, which no VERTEX", 2),
    (_OK + "EDGE_SE2 1 2 1 0 0 1 0 0 1 0 1\n", "needs a pose vertex, 2 is a point", 6),
    ("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 0 1 0 0 1 0 0 1 0 1\n", "from vertex 0 to itself", 2),
    ("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n", "vertex 1 (and 0 more) is not connected", 2),
    (_OK + "BR 0 2 0.1 -1 0.01 0.1\n", "range > 0", 6),
    (_OK + "FIX 9\n", "FIX of vertex 9", 6),
    ("VERTEX_XY 0 1 1\n", "no VERTEX_SE2", None),
])
def test_bad_graph_is_named_with_file_and_line(tmp_path, text, msg, line):
    f = _write(tmp_path, text, "bad.g2o")
    with pytest.raises(LogFormatError, match="bad.g2o" + (f":{line}:" if line else ":")) as e:
        read_g2o(f)
    assert msg in str(e.value)


def test_endless_or_binary_graph_is_refused_at_once(tmp_path):
    import os
    import time
    if os.path.exists("/dev/zero"):
        link = tmp_path / "zero.g2o"
        link.symlink_to("/dev/zero")
        t0 = time.perf_counter()
        with pytest.raises(LogFormatError, match="zero.g2o:1: line longer than"):
            read_g2o(link)
        assert time.perf_counter() - t0 < 10
    f = tmp_path / "bin.g2o"
    f.write_bytes(b"VERTEX_SE2 0 0 0 0\n\xff\xfe\n")
    with pytest.raises(LogFormatError, match="bin.g2o:2: not UTF-8"):
        read_g2o(f)


def test_is_g2o_sniffs_the_first_record(tmp_path):
    assert is_g2o(_write(tmp_path, "x", "a.g2o"))
    assert is_g2o(_write(tmp_path, "# c\n\nVERTEX_SE2 0 0 0 0\n", "a.txt"))
    assert not is_g2o(_write(tmp_path, "# slamnav-log 1\nODOM 0.1 0 0 0\n", "b.txt"))
    assert not is_g2o(tmp_path / "missing.txt")


# ---------------------------------------------------------------- solving (needs GTSAM)
try:
    import gtsam  # noqa: F401
    _HAVE_GTSAM = True
except ImportError:
    _HAVE_GTSAM = False
gtsam_needed = pytest.mark.skipif(not _HAVE_GTSAM, reason="the gtsam extra is not installed")


def _gtsam_optimum(path):
    """GTSAM's own reading and LM, the first pose held where the file puts it."""
    import gtsam
    fg, vals = gtsam.readG2o(str(path), False)
    first = min(k for k in vals.keys() if gtsam.Symbol(k).chr() == 0)
    fg.add(gtsam.PriorFactorPose2(first, vals.atPose2(first),
                                  gtsam.noiseModel.Isotropic.Sigma(3, 1e-6)))
    p = gtsam.LevenbergMarquardtParams()
    p.setRelativeErrorTol(1e-12)
    p.setAbsoluteErrorTol(0.0)
    res = gtsam.LevenbergMarquardtOptimizer(fg, vals, p).optimize()
    return res, gtsam.Marginals(fg, res)


@gtsam_needed
@pytest.mark.parametrize("name", ["pose2example.txt", "noisyToyGraph.txt"])
def test_gtsam_example_graph_gives_gtsams_optimum(tmp_path, name, capsys):
    from slamnav.smoothing.backend import tangent_to_vector
    src = DATA / name
    assert _main(["slam", src, "--out", tmp_path / "o"]) == 0
    assert "batch LM" in capsys.readouterr().out
    t, p, c = read_poses_csv(tmp_path / "o" / "poses.csv")
    res, marg = _gtsam_optimum(src)
    ids = sorted(read_g2o(src)["poses"])
    assert np.array_equal(t, ids)
    for n, i in enumerate(ids):
        q = res.atPose2(i)
        assert np.allclose(p[n], [q.x(), q.y(), q.theta()], atol=1e-7), i
        assert np.allclose(c[n], tangent_to_vector(marg.marginalCovariance(i), q.theta()),
                           atol=1e-8), i
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["input"] == "g2o" and s["settings"]["backend"] == "batch"
    assert s["counts"]["final_error"] < s["counts"]["initial_error"]


@gtsam_needed
def test_own_g2o_round_trips_to_the_batch_optimum(tmp_path):
    assert _main(["simulate", "thesis-20", "--out", tmp_path / "sim", "--seed", "2",
                  "--with-ids", "--set", "duration_s=20", "--no-figures", "-q"]) == 0
    log = tmp_path / "sim" / "log.txt"
    assert _main(["slam", log, "--known-ids", "--backend", "batch", "--out", tmp_path / "ref",
                  "-q"]) == 0
    _, ref, ref_c = read_poses_csv(tmp_path / "ref" / "poses.csv")
    ref_ids, ref_m, _ = read_map_csv(tmp_path / "ref" / "map.csv")
    for kind in ("br", "xy"):
        g = tmp_path / f"{kind}.g2o"
        assert _main(["convert", "log", log, "--to", "g2o", "--g2o-landmarks", kind,
                      "--out", g]) == 0
        for run in ("a", "b"):
            assert _main(["slam", g, "--backend", "batch", "--out", tmp_path / kind / run,
                          "-q"]) == 0
        for f in ("poses.csv", "map.csv", "summary.json", "trajectory.tum"):
            assert ((tmp_path / kind / "a" / f).read_bytes()
                    == (tmp_path / kind / "b" / f).read_bytes()), f
        t, p, c = read_poses_csv(tmp_path / kind / "a" / "poses.csv")
        ids, m, mc = read_map_csv(tmp_path / kind / "a" / "map.csv")
        assert p.shape == ref.shape and len(ids) == len(ref_ids)
        # the same factors (BR): the same optimum; EDGE_SE2_XY is the observation's
        # Cartesian Gaussian, an approximation of the range-bearing one: close
        tol = 1e-6 if kind == "br" else 5e-3
        assert np.abs(p - ref).max() < tol, kind
        assert np.abs(m - ref_m).max() < 5 * tol, kind
        assert np.allclose(c, ref_c, atol=1e-9 if kind == "br" else 1e-6), kind
        assert np.all(np.linalg.eigvalsh(mc) > 0)


@gtsam_needed
def test_fix_record_holds_its_vertex(tmp_path):
    text = (DATA / "pose2example.txt").read_text().rstrip() + "\nFIX 5\n"
    f = _write(tmp_path, text, "fix.g2o")
    assert _main(["slam", f, "--out", tmp_path / "o", "-q"]) == 0
    t, p, c = read_poses_csv(tmp_path / "o" / "poses.csv")
    assert np.allclose(p[5], read_g2o(f)["poses"][5], atol=1e-5)
    assert c[5].max() < 1e-10 and c[0].max() > 1e-3


@gtsam_needed
@pytest.mark.parametrize("args, msg", [
    (["--backend", "ekf"], "solved by the batch back-end"),
    (["--backend", "isam2"], "solved by the batch back-end"),
    (["--known-ids"], "--known-ids: does not apply to a g2o graph"),
    (["--truth", "x.txt"], "--truth: does not apply"),
])
def test_cli_refuses_what_does_not_apply_to_a_graph(tmp_path, capsys, args, msg):
    assert _main(["slam", DATA / "noisyToyGraph.txt", "--out", tmp_path / "o", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and msg in err[0]


def test_cli_bad_graph_is_one_line_exit_2(tmp_path, capsys):
    f = _write(tmp_path, "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n"
                         "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 nan\n", "bad.g2o")
    assert _main(["slam", f, "--out", tmp_path / "o"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.g2o:3" in err[0] and "non-finite" in err[0]
    assert not (tmp_path / "o" / "poses.csv").exists()
