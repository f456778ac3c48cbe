"""slamnav.io.atomic: held temporary files, the cleanup that respects them, npz bytes."""

import io
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from slamnav.io.atomic import (HeldTemp, _is_locked, atomic_open, clean_stale_temps,
                               npz_bytes)

posix = pytest.mark.skipif(os.name != "posix", reason="advisory locks are POSIX only")
LATER = 3600.0  # a cleanup "started" an hour after the file: it counts as old


def cleanup_elsewhere(folder) -> int:
    """clean_stale_temps in another process (a concurrent rerun), files removed."""
    code = ("import sys, time\nfrom slamnav.io.atomic import clean_stale_temps\n"
            f"print(len(clean_stale_temps(sys.argv[1], before=time.time() + {LATER})))\n")
    out = subprocess.run([sys.executable, "-c", code, str(folder)], check=True,
                         capture_output=True, text=True, timeout=60).stdout
    return int(out.strip())


@posix
def test_a_held_temp_written_by_name_survives_a_concurrent_cleanup(tmp_path):
    target = tmp_path / "out" / "video.bin"
    held = HeldTemp(target)
    name = held.name
    assert os.path.dirname(name) == str(tmp_path / "out")
    assert os.path.basename(name).startswith(".video.bin.") and name.endswith(".tmp")
    # another writer opens it by name, as ffmpeg does
    with open(name, "wb") as fh:
        fh.write(b"frames")
    assert _is_locked(name)
    assert cleanup_elsewhere(tmp_path / "out") == 0
    assert clean_stale_temps(tmp_path / "out", before=time.time() + LATER) == []
    assert os.path.exists(name)
    held.publish()
    assert not held.held and not os.path.exists(name)
    assert target.read_bytes() == b"frames"
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask
    assert sorted(p.name for p in target.parent.iterdir()) == ["video.bin"]


@posix
def test_the_same_file_unheld_is_removed_by_the_cleanup(tmp_path):
    # the control: a temp name nobody holds is what the cleanup exists to remove
    held = HeldTemp(tmp_path / "video.bin")
    os.close(held.fd)           # the lock goes with the descriptor
    held.fd = -1
    assert not _is_locked(held.name)
    assert cleanup_elsewhere(tmp_path) == 1
    assert list(tmp_path.iterdir()) == []


def test_a_discarded_temp_is_gone_and_the_target_untouched(tmp_path):
    target = tmp_path / "video.bin"
    target.write_bytes(b"old")
    held = HeldTemp(target)
    with open(held.name, "wb") as fh:
        fh.write(b"half")
    held.discard()
    assert not held.held
    assert sorted(p.name for p in tmp_path.iterdir()) == ["video.bin"]
    assert target.read_bytes() == b"old"


@posix
def test_atomic_open_holds_its_temp_while_writing(tmp_path):
    target = tmp_path / "a.txt"
    with atomic_open(target) as fh:
        fh.write("x" * 1000)
        fh.flush()
        (tmp,) = [p for p in tmp_path.iterdir() if p.name.startswith(".a.txt.")]
        assert _is_locked(tmp) and cleanup_elsewhere(tmp_path) == 0 and tmp.exists()
    assert target.read_text() == "x" * 1000 and not tmp.exists()
    with pytest.raises(RuntimeError):
        with atomic_open(target) as fh:
            fh.write("y")
            raise RuntimeError("writer failed")
    assert target.read_text() == "x" * 1000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_npz_bytes_keeps_shapes_and_is_reproducible():
    arrays = {"scalar": np.array(0.25), "name": np.array("estimate"),
              "fortran": np.asfortranarray(np.arange(6.0).reshape(2, 3)),
              "strided": np.arange(10)[::3]}
    data = npz_bytes(arrays)
    assert npz_bytes(arrays) == data
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        assert z["scalar"].shape == () and float(z["scalar"]) == 0.25
        assert z["name"].shape == () and str(z["name"]) == "estimate"
        np.testing.assert_array_equal(z["fortran"], arrays["fortran"])
        np.testing.assert_array_equal(z["strided"], [0, 3, 6, 9])
    # the layout of the input does not change the bytes
    same = dict(arrays, fortran=np.ascontiguousarray(arrays["fortran"]))
    assert npz_bytes(same) == data
