"""The mission animation's MP4: H.264/yuv420p next to the GIF, reproducible, atomic.

The tests that encode need ``ffmpeg`` and ``ffprobe`` on the PATH (Debian: ``apt-get
install ffmpeg``; ``.ci/run`` installs it) and skip with the reason otherwise; the ones
about a missing or failing ffmpeg fake the PATH and always run.
"""

import json
import os
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from slamnav.report import animation
from test_atomic import cleanup_elsewhere
from slamnav.report.animation import write_animation
from slamnav.world import World

FRAMES = 6
DPI = 31  # 7 in × 31 = 217 px: an odd width, so the padding to even is exercised


def _need_ffmpeg():
    missing = [t for t in ("ffmpeg", "ffprobe") if shutil.which(t) is None]
    if missing:
        pytest.skip(f"ffmpeg not on PATH: {' and '.join(missing)} missing "
                    "(Debian: apt-get install ffmpeg)")


def _inputs():
    """A small scene: a straight drive out and back, a map growing in two snapshots."""
    world = World(landmarks=[[1.0, 1.0], [3.0, -1.0], [5.0, 1.5], [6.0, -0.5]],
                  landmark_radii=[0.2, 0.1, 0.3, 0.15], bounds=(-2.0, -3.0, 8.0, 3.0))
    t = np.linspace(0.0, 10.0, 21)
    x = np.concatenate([np.linspace(0.0, 6.0, 11), np.linspace(6.0, 0.0, 11)[1:]])
    true = np.stack([x, 0.1 * np.sin(t), np.zeros_like(t)], axis=1)
    est = true + [0.05, -0.05, 0.0]
    covs = np.tile(np.diag([0.02, 0.01]), (4, 1, 1))
    snaps = [(0.0, np.array([0, 1]), world.landmarks[:2] + 0.05, covs[:2]),
             (4.0, np.arange(4), world.landmarks + 0.05, covs)]
    route = np.stack([np.linspace(6.0, 0.0, 5), np.zeros(5)], axis=1)
    return dict(world=world, times=t, true_poses=true, est_poses=est, snapshots=snaps,
                route=route, start=np.zeros(2), goal=np.array([6.0, 0.0]), frames=FRAMES,
                fps=4, dpi=DPI, title="test mission")


def _probe(path):
    out = subprocess.run(
        ["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
         "-show_entries", "stream=codec_name,pix_fmt,width,height,nb_read_frames,"
         "r_frame_rate", "-show_entries", "format=format_name:format_tags=title",
         "-of", "json", str(path)],
        check=True, capture_output=True, text=True, timeout=60).stdout
    info = json.loads(out)
    return info["streams"][0], info["format"]


def _decoded_frame(path, n, width, height):
    raw = subprocess.run(
        ["ffmpeg", "-v", "error", "-i", str(path), "-vf", f"select=eq(n\\,{n})",
         "-frames:v", "1", "-f", "rawvideo", "-pix_fmt", "rgb24", "pipe:1"],
        check=True, capture_output=True, timeout=60).stdout
    return np.frombuffer(raw, np.uint8).reshape(height, width, 3)


def _no_temp_files(folder):
    return not [p.name for p in folder.iterdir() if p.name.startswith(".")]


def test_mp4_next_to_the_gif_is_h264_yuv420p_with_the_gif_frames(tmp_path):
    _need_ffmpeg()
    gif = tmp_path / "anim.gif"
    written = write_animation(gif, **_inputs())
    mp4 = tmp_path / "anim.mp4"
    assert written == [gif, mp4]
    assert _no_temp_files(tmp_path)
    with Image.open(gif) as im:
        w, h = im.size
        assert im.n_frames == FRAMES
        im.seek(FRAMES - 1)
        last_gif = np.asarray(im.convert("RGB"), int)
    assert w % 2 == 1  # the case the padding is for
    stream, fmt = _probe(mp4)
    assert stream["codec_name"] == "h264"
    assert stream["pix_fmt"] == "yuv420p"
    assert int(stream["nb_read_frames"]) == FRAMES
    assert (stream["width"], stream["height"]) == (w + w % 2, h + h % 2)
    assert stream["r_frame_rate"] == "4/1"
    assert "mp4" in fmt["format_name"]
    assert fmt["tags"]["title"] == "test mission"
    # the same picture as the GIF (which is quantised to 64 colours), padded by an edge
    last = _decoded_frame(mp4, FRAMES - 1, stream["width"], stream["height"])
    assert np.abs(last[:h, :w].astype(int) - last_gif).mean() < 3.0


def test_mp4_same_inputs_give_the_same_bytes(tmp_path):
    _need_ffmpeg()
    a, b = tmp_path / "a", tmp_path / "b"
    write_animation(a / "anim.gif", **_inputs())
    write_animation(b / "anim.gif", **_inputs())
    assert (a / "anim.gif").read_bytes() == (b / "anim.gif").read_bytes()
    assert (a / "anim.mp4").read_bytes() == (b / "anim.mp4").read_bytes()


def test_mp4_false_writes_only_the_gif(tmp_path):
    gif = tmp_path / "anim.gif"
    assert write_animation(gif, mp4=False, **_inputs()) == [gif]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["anim.gif"]


def test_without_ffmpeg_the_default_writes_the_gif_and_mp4_true_raises(tmp_path,
                                                                        monkeypatch):
    empty = tmp_path / "bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    monkeypatch.setattr(animation, "_bundled_ffmpeg", lambda: None)  # no [mp4] extra either
    out = tmp_path / "out"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert write_animation(out / "anim.gif", **_inputs()) == [out / "anim.gif"]
    with pytest.raises(RuntimeError, match="ffmpeg not on PATH"):
        write_animation(out / "anim.gif", mp4=True, **_inputs())
    assert sorted(p.name for p in out.iterdir()) == ["anim.gif"]


def test_a_failing_ffmpeg_warns_by_default_raises_on_request_and_leaves_no_file(
        tmp_path, monkeypatch):
    if os.name != "posix":
        pytest.skip("the fake ffmpeg is a shell script")
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "ffmpeg").write_text("#!/bin/sh\necho 'Unknown encoder libx264' >&2\nexit 1\n")
    (fake / "ffmpeg").chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake}{os.pathsep}{os.environ.get('PATH', '')}")
    out = tmp_path / "out"
    with pytest.warns(RuntimeWarning, match="Unknown encoder libx264"):
        assert write_animation(out / "anim.gif", **_inputs()) == [out / "anim.gif"]
    with pytest.raises(RuntimeError, match="exited with status 1"):
        write_animation(out / "anim.gif", mp4=True, **_inputs())
    assert sorted(p.name for p in out.iterdir()) == ["anim.gif"]


def test_without_a_system_ffmpeg_imageio_ffmpeg_encodes_the_mp4(tmp_path, monkeypatch):
    imageio_ffmpeg = pytest.importorskip(
        "imageio_ffmpeg", reason="imageio-ffmpeg not installed (pip install 'slamnav[mp4]')")
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    empty = tmp_path / "bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    assert shutil.which("ffmpeg") is None
    assert animation.find_ffmpeg() == exe
    out = tmp_path / "out"
    paths = write_animation(out / "anim.gif", mp4=True, **_inputs())
    assert paths == [out / "anim.gif", out / "anim.mp4"]
    data = (out / "anim.mp4").read_bytes()
    assert data[4:8] == b"ftyp" and len(data) > 1000
    # the same frames and the same ffmpeg give the same bytes
    again = write_animation(tmp_path / "again" / "anim.gif", mp4=True, **_inputs())
    assert again[1].read_bytes() == data


def test_mp4_temp_is_held_while_ffmpeg_writes_it_and_a_rerun_cleanup_keeps_it(tmp_path):
    import time
    if animation.find_ffmpeg() is None:
        pytest.skip("no ffmpeg (PATH or imageio-ffmpeg)")
    from slamnav.io.atomic import _is_locked
    mp4 = tmp_path / "anim.mp4"
    pipe = animation._Mp4Pipe(mp4, 160, 120, 4, "held")
    tmp = Path(pipe.tmp)
    assert pipe.error is None and tmp.parent == tmp_path and tmp.name.startswith(".anim.mp4.")
    rng = np.random.default_rng(0)
    try:
        t0 = time.monotonic()
        while tmp.stat().st_size == 0:  # until ffmpeg has opened it and written a header
            assert time.monotonic() - t0 < 30, "ffmpeg never wrote its output"
            pipe.write(rng.integers(0, 256, (120, 160, 3), dtype=np.uint8))
            pipe.proc.stdin.flush()
            time.sleep(0.02)
        assert _is_locked(tmp)
        assert cleanup_elsewhere(tmp_path) == 0
        assert tmp.exists()
        for _ in range(3):
            pipe.write(rng.integers(0, 256, (120, 160, 3), dtype=np.uint8))
    except BaseException:
        pipe.abort()
        raise
    assert pipe.finish() is None
    data = mp4.read_bytes()
    assert data[4:8] == b"ftyp" and len(data) > 1000
    assert not tmp.exists() and _no_temp_files(tmp_path)
    mask = os.umask(0)
    os.umask(mask)
    assert mp4.stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's private 0600


def test_an_aborted_mp4_leaves_no_temp_file(tmp_path):
    if animation.find_ffmpeg() is None:
        pytest.skip("no ffmpeg (PATH or imageio-ffmpeg)")
    pipe = animation._Mp4Pipe(tmp_path / "anim.mp4", 160, 120, 4, "aborted")
    pipe.write(np.zeros((120, 160, 3), np.uint8))
    pipe.abort()
    assert list(tmp_path.iterdir()) == []
