"""Atomic file writes: a temporary name in the same folder, then a rename.

A crash never leaves half a file that looks whole, and an existing file is only
replaced once its successor is complete.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Iterator


def _umask() -> int:
    # mkstemp creates 0600 files; results should get the usual permissions
    mask = os.umask(0)
    os.umask(mask)
    return mask


def temp_beside(path: str | Path) -> str:
    """A new empty temporary file in ``path``'s folder (for :func:`publish`), its name."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    return tmp


def publish(tmp: str, path: str | Path, synced: bool = False) -> None:
    """Move the finished temporary file ``tmp`` onto ``path``: flushed to disk first
    (unless ``synced``), usual permissions, one rename."""
    if not synced:
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
    os.chmod(tmp, 0o666 & ~_umask())
    os.replace(tmp, path)


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kw) -> Iterator:
    """Open ``path`` for writing through a temporary file renamed on success."""
    tmp = temp_beside(path)
    try:
        if "b" not in mode:
            kw.setdefault("encoding", "utf-8")
            kw.setdefault("newline", "\n")
        with open(tmp, mode, **kw) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        publish(tmp, path, synced=True)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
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
            np.lib.format.write_array(arr, np.ascontiguousarray(arrays[name]),
                                      allow_pickle=False)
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
