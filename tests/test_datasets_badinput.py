"""Truncated, corrupted or incomplete dataset files: one clear error naming the file."""

import os
import shutil

import numpy as np
import pytest
import scipy.io

from slamnav.datasets import load_dataset
from slamnav.errors import InputError, LogFormatError
from slamnav.types import Obs, Odom

from conftest import DATA, need  # the shared data-dir helper


# ---------------------------------------------------------------- synthetic Victoria Park

def _write_vp(folder, n=400, scans=None, gps_jump=True):
    """A small Victoria-Park-format folder: a car driving straight east at 2 m/s."""
    folder.mkdir(parents=True, exist_ok=True)
    t = np.arange(n) * 0.025 + 10.0
    speed = np.full(n, 2.0)
    steer = np.zeros(n)
    scipy.io.savemat(folder / "aa3_dr.mat", {"time": (t * 1000).astype(np.int32)[:, None],
                                              "speed": speed[:, None],
                                              "steering": steer[:, None]})
    tl = t[::8] + 0.01
    if scans is None:
        # one trunk straight ahead at 10 m: raw bearing π/2
        scans = [np.array([[10.0], [np.pi / 2], [0.3]]) for _ in tl]
    zt = np.empty((1, len(tl)), dtype=object)
    for k, z in enumerate(scans):
        zt[0, k] = z
    scipy.io.savemat(folder / "VictoriaParkSinSincronizar.mat", {"TLsr": tl[None, :],
                                                                 "zt": zt})
    tg = np.arange(10.0, t[-1], 0.2)
    x = 2.0 * (tg - 10.0) + 100.0
    y = np.full_like(tg, 50.0)
    if gps_jump:
        x[20] += 140.0
    scipy.io.savemat(folder / "aa3_gpsx.mat", {"timeGps": (tg * 1000).astype(np.int32)[:, None],
                                                "Lo_m": x[:, None], "La_m": y[:, None]})
    return folder


def test_vp_synthetic_conventions(tmp_path):
    ds = load_dataset("victoria-park", _write_vp(tmp_path / "vp"))
    obs = [r for r in ds.records if isinstance(r, Obs)]
    # a trunk straight ahead has bearing 0
    assert obs and all(abs(o.bearing) < 1e-12 and o.range == 10.0 for o in obs)
    assert ds.counts["gps_jumps_dropped"] == 1
    # heading fitted to the GPS track: driving east
    assert abs(ds.start_pose[2]) < 0.02 and np.allclose(ds.start_pose[:2], [100.0, 50.0])
    # straight driving: the laser frame moves like the axle
    d = sum(r.delta[0] for r in ds.records if isinstance(r, Odom))
    assert np.isclose(d, 2.0 * ds.duration_s, rtol=1e-9)


def test_vp_missing_file(tmp_path):
    f = _write_vp(tmp_path / "vp")
    (f / "aa3_gpsx.mat").unlink()
    with pytest.raises(InputError, match="aa3_gpsx.mat: file not found"):
        load_dataset("victoria-park", f)


def test_vp_truncated_mat(tmp_path):
    src = need("victoria_park")
    f = tmp_path / "vp"
    shutil.copytree(src, f)
    data = (f / "aa3_dr.mat").read_bytes()
    os.chmod(f / "aa3_dr.mat", 0o644)
    (f / "aa3_dr.mat").write_bytes(data[: len(data) // 3])
    with pytest.raises(InputError, match=r"aa3_dr.mat: cannot read MATLAB file"):
        load_dataset("victoria-park", f)


def test_vp_garbage_mat(tmp_path):
    f = _write_vp(tmp_path / "vp")
    (f / "VictoriaParkSinSincronizar.mat").write_bytes(b"this is not a mat file" * 10)
    with pytest.raises(InputError, match="VictoriaParkSinSincronizar.mat"):
        load_dataset("victoria-park", f)


def test_vp_missing_variable_named(tmp_path):
    f = _write_vp(tmp_path / "vp")
    scipy.io.savemat(f / "aa3_gpsx.mat", {"timeGps": np.zeros((3, 1)), "Lo_m": np.zeros((3, 1))})
    with pytest.raises(InputError, match="aa3_gpsx.mat: La_m: variable missing"):
        load_dataset("victoria-park", f)


def test_vp_nan_and_backwards_time(tmp_path):
    f = _write_vp(tmp_path / "vp")
    t = (np.arange(400) * 25 + 10000).astype(float)
    t[50] = np.nan
    scipy.io.savemat(f / "aa3_dr.mat", {"time": t[:, None], "speed": np.ones((400, 1)),
                                        "steering": np.zeros((400, 1))})
    with pytest.raises(InputError, match="time: non-finite value at index 51"):
        load_dataset("victoria-park", f)
    t[50] = 0.0
    scipy.io.savemat(f / "aa3_dr.mat", {"time": t[:, None], "speed": np.ones((400, 1)),
                                        "steering": np.zeros((400, 1))})
    with pytest.raises(InputError, match="time goes backwards"):
        load_dataset("victoria-park", f)


def test_not_a_folder(tmp_path):
    with pytest.raises(InputError, match="dataset folder not found"):
        load_dataset("mrclam", tmp_path / "nope")
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="expected a dataset folder"):
        load_dataset("car-park", tmp_path / "file")
    with pytest.raises(InputError, match="did you mean 'mrclam'"):
        load_dataset("mrclan", tmp_path)


# ---------------------------------------------------------------- MRCLAM text files

def _mrclam_copy(tmp_path):
    src = need("mrclam_dataset1")
    f = tmp_path / "mr"
    f.mkdir()
    for p in src.iterdir():
        (f / p.name).symlink_to(p)
    return f


def test_mrclam_truncated_line(tmp_path):
    f = _mrclam_copy(tmp_path)
    lines = (DATA / "mrclam_dataset1" / "Robot2_Measurement.dat").read_text().splitlines()
    (f / "Robot2_Measurement.dat").unlink()
    (f / "Robot2_Measurement.dat").write_text("\n".join(lines[:100]) + "\n12.5 14 3.3\n")
    with pytest.raises(LogFormatError, match=r"Robot2_Measurement.dat:101: expected 4 fields"):
        load_dataset("mrclam", f, robot=2)


def test_mrclam_non_numeric(tmp_path):
    f = _mrclam_copy(tmp_path)
    (f / "Barcodes.dat").unlink()
    (f / "Barcodes.dat").write_text("# hdr\n1 5\n2 x14\n")
    with pytest.raises(LogFormatError, match=r"Barcodes.dat:3: barcode is not a number"):
        load_dataset("mrclam", f, robot=1)


def test_mrclam_missing_robot_file(tmp_path):
    f = _mrclam_copy(tmp_path)
    (f / "Robot3_Groundtruth.dat").unlink()
    with pytest.raises(InputError, match="Robot3_Groundtruth.dat: file not found"):
        load_dataset("mrclam", f, robot=1)


def test_mrclam_unknown_robot_and_option(tmp_path):
    f = _mrclam_copy(tmp_path)
    with pytest.raises(InputError, match="no robot 7 here"):
        load_dataset("mrclam", f, robot=7)
    with pytest.raises(InputError, match="unknown MRCLAM option"):
        load_dataset("mrclam", f, robot=1, sigma_vv=1.0)


# ---------------------------------------------------------------- Freiburg

def test_freiburg_malformed_lines(tmp_path):
    f = tmp_path / "fr"
    f.mkdir()
    (f / "world.dat").write_text("1 2 1\n")
    (f / "sensor_data.dat").write_text("ODOMETRY 0.1 0.1 0.0\nSENSOR 1 1.0\n")
    with pytest.raises(LogFormatError, match=r"sensor_data.dat:2: SENSOR needs 3 numbers"):
        load_dataset("freiburg", f)
    (f / "sensor_data.dat").write_text("ODOMETRY 0.1 nan 0.0\n")
    with pytest.raises(LogFormatError, match=r"sensor_data.dat:1: t is not finite"):
        load_dataset("freiburg", f)
    (f / "sensor_data.dat").write_text("ODOMETRY 0.1 0.1 0.0\nLASER 1 2 3\n")
    with pytest.raises(LogFormatError, match=r"sensor_data.dat:2: unknown line kind"):
        load_dataset("freiburg", f)
    (f / "sensor_data.dat").write_text("ODOMETRY 0.1 0.1 0.0\nSENSOR 1 -1.0 0.2\n"
                                       "SENSOR 1 1.0 4.0\nSENSOR 1 1.0 0.5\n")
    ds = load_dataset("freiburg", f, known_ids=True)
    assert ds.counts["dropped_lines"] == [2, 3] and ds.n_obs == 1
