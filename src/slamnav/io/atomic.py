"""Atomic file writes: a temporary name in the same folder, then a rename.

A crash never leaves half a file that looks whole, and an existing file is only
replaced once its successor is complete.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import tempfile
import time
import zipfile
from pathlib import Path
from typing import Iterator

try:  # advisory locks mark a temporary file as a live writer's (POSIX only)
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

#: When this process started writing (import time): temporary files older than this
#: and not locked belong to a writer that died (SIGKILL, power cut)
RUN_STARTED = time.time()
# mkstemp names: "." + target name + "." + 8 characters + ".tmp"
_TEMP_NAME = re.compile(r"^\.(?P<name>.+)\.[A-Za-z0-9_]{8}\.tmp$")


def _umask() -> int:
    # mkstemp creates 0600 files; results should get the usual permissions
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _lock(fd: int) -> None:
    """Hold an exclusive advisory lock on ``fd`` (released when it is closed or the
    process dies): :func:`clean_stale_temps` leaves a locked temporary file alone."""
    if fcntl is not None:
        with contextlib.suppress(OSError):  # a filesystem without flock: best effort
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)


class HeldTemp:
    """A new empty temporary file beside ``path``, locked from its creation until it is
    published onto ``path`` or discarded.

    Every atomic write goes through one (:func:`atomic_open` writes through
    :attr:`fd`); a writer that is another process and writes by name (ffmpeg) is
    given :attr:`name`, while this process holds the lock, so a rerun's
    :func:`clean_stale_temps` never deletes the file from under it.

    Parameters
    ----------
    path : str or Path
        The target; its folder is created if missing.

    Attributes
    ----------
    name : str
        The temporary file, ``.TARGET.xxxxxxxx.tmp`` in the target's folder.
    fd : int
        Open read-write on it; holds the lock.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fd, self.name = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp",
                                              dir=self.path.parent)
        _lock(self.fd)  # at once: an unlocked instant is a window for a cleaner

    @property
    def held(self) -> bool:
        """Not yet published or discarded."""
        return self.fd >= 0

    def publish(self) -> None:
        """Flush the file to disk, give it the usual permissions (mkstemp's are 0600)
        and rename it onto the target; the lock is dropped only once it is renamed."""
        os.fsync(self.fd)  # any descriptor of the file syncs what every writer wrote
        os.chmod(self.name, 0o666 & ~_umask())
        os.replace(self.name, self.path)
        self._close()

    def discard(self) -> None:
        """Remove the temporary file (a failed write)."""
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.name)
        self._close()

    def _close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kw) -> Iterator:
    """Open ``path`` for writing through a :class:`HeldTemp` renamed on success."""
    held = HeldTemp(path)
    try:
        if "b" not in mode:
            kw.setdefault("encoding", "utf-8")
            kw.setdefault("newline", "\n")
        with open(held.fd, mode, closefd=False, **kw) as fh:
            yield fh
        held.publish()
    except BaseException as exc:
        held.discard()
        if isinstance(exc, OSError) and exc.filename is None and exc.errno:
            # "No space left on device" alone does not say which file
            raise OSError(exc.errno, exc.strerror, str(path)) from None
        raise


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_open(path, "w") as fh:
        fh.write(text)


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)


def npz_bytes(arrays: dict, compress: bool = True) -> bytes:
    """An ``.npz`` archive with fixed timestamps (``np.savez`` stamps the clock time),
    members in sorted order: the same arrays give the same bytes.

    Parameters
    ----------
    arrays : dict of str to array_like
        Member name (without ``.npy``) → array; no pickled objects.
    compress : bool
        Deflate the members (``np.savez_compressed``) or store them (``np.savez``).

    Returns
    -------
    bytes
        ``numpy.load`` reads them back.
    """
    import numpy as np

    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=method) as zf:
        for name in sorted(arrays):
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = method
            arr = io.BytesIO()
            a = np.asarray(arrays[name])
            # C order whatever the input's layout (same bytes); np.ascontiguousarray
            # alone would turn a 0-d scalar into shape (1,)
            a = a if a.flags.c_contiguous else np.ascontiguousarray(a)
            np.lib.format.write_array(arr, a, allow_pickle=False)
            zf.writestr(info, arr.getvalue())
    return buf.getvalue()


def write_npz(path: str | Path, arrays: dict, compress: bool = True) -> None:
    """Write :func:`npz_bytes` of ``arrays`` to ``path`` atomically."""
    write_bytes(path, npz_bytes(arrays, compress))


def write_json(path: str | Path, obj, indent: int = 2) -> None:
    """Write ``obj`` as JSON atomically (keys sorted, so reruns are byte-identical)."""
    write_text(path, json.dumps(obj, indent=indent, sort_keys=True, allow_nan=False) + "\n")


def save_figure(fig, path: str | Path, **kw) -> None:
    """Save a matplotlib figure atomically (format from the suffix)."""
    path = Path(path)
    kw.setdefault("format", path.suffix.lstrip(".") or "png")
    # PNG metadata off so the same run gives the same bytes
    if kw["format"] == "png":
        kw.setdefault("metadata", {"Software": None})
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, **kw)


def _is_locked(path: Path) -> bool:
    if fcntl is None:  # pragma: no cover - Windows
        return False
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return True     # gone or unreadable: leave it
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)    # closing drops the probe's lock
    return False


def clean_stale_temps(folder: str | Path, name: str | None = None, depth: int = 2,
                      before: float | None = None) -> list[Path]:
    """Remove temporary files (``.NAME.xxxxxxxx.tmp``) that a killed writer left.

    A file is stale when it was last modified before ``before`` (default: when this
    process started) and no process holds its lock (:func:`atomic_open` locks its
    temporary file while writing), so another live writer's file is kept.

    Parameters
    ----------
    folder : str or Path
        Where to look; a missing folder is fine.
    name : str, optional
        Only temporary files of this target file name.
    depth : int
        Also look this many folder levels down (``OUT/runs/``).
    before : float, optional
        A POSIX time; default :data:`RUN_STARTED`.

    Returns
    -------
    list of Path
        The files removed.
    """
    before = RUN_STARTED if before is None else before
    removed = []
    folder = Path(folder)
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        m = _TEMP_NAME.match(e.name)
        try:
            if m and e.is_file(follow_symlinks=False):
                if (name is None or m["name"] == name) and e.stat().st_mtime < before \
                        and not _is_locked(Path(e.path)):
                    os.unlink(e.path)
                    removed.append(Path(e.path))
            elif depth > 0 and name is None and e.is_dir(follow_symlinks=False):
                removed += clean_stale_temps(e.path, None, depth - 1, before)
        except OSError:  # raced with another cleaner, or read-only: not ours to fix
            continue
    return removed


def _probe_writable(folder: Path, path: Path, key: str) -> None:
    # permission bits say nothing for root, and nothing about a read-only mount: try
    from ..errors import InputError
    try:
        fd, probe = tempfile.mkstemp(prefix=".slamnav-probe.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise InputError(f"cannot write in {folder}: {exc.strerror or exc}", path=str(path),
                         key=key) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)


def check_out_path(path: str | Path, key: str = "--out", folder: bool = True) -> Path:
    """Check an output path before anything runs, and clean stale temporary files there.

    Parameters
    ----------
    path : str or Path
        The output folder (``folder=True``) or file.
    key : str
        The option, named in the error.
    folder : bool
        ``path`` names a folder (created later) rather than a file.

    Returns
    -------
    Path

    Raises
    ------
    InputError
        An empty path, a file where a folder is wanted (or the reverse), a parent
        that is a file, or a folder where no file can be created (read-only mount,
        no permission), naming the path.
    """
    from ..errors import InputError

    if str(path).strip() == "":
        raise InputError("empty path (give a folder name)" if folder else
                         "empty path (give a file name)", key=key)
    p = Path(path)
    if p.exists():
        if folder and not p.is_dir():
            raise InputError("exists and is not a folder", path=str(p), key=key)
        if not folder and p.is_dir():
            raise InputError("is a folder, not a file", path=str(p), key=key)
    nearest = p if (folder and p.is_dir()) else None
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(f"{parent} is a file, not a folder", path=str(p), key=key)
            nearest = nearest or parent
            break
    if nearest is not None:
        _probe_writable(nearest, p, key)
    if folder:
        clean_stale_temps(p)
    else:
        clean_stale_temps(p.parent, name=p.name, depth=0)
    return p
