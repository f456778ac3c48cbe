"""Reading a user's text file: one place that turns OS and decoding errors into
the project's one-line errors (file named)."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError

__all__ = ["MAX_LINE_BYTES", "MAX_MAGNITUDE", "bounded_lines", "check_npz", "open_binary",
           "read_json_file", "read_text_file"]

#: Largest |number| a reader accepts from a user's file (m, s, rad, m²). No map, clock
#: (Unix time is ~1.8e9 s) or covariance needs more, and below it sums of squares stay
#: finite: 1e308 in a truth file would score an ATE of inf.
MAX_MAGNITUDE = 1e12
#: Landmark ids are stored as int64
MAX_ID = 2**63 - 1
#: Longest line a line reader takes (bytes): a longer one is not a text record file
#: (and ``/dev/zero`` would otherwise fill the memory)
MAX_LINE_BYTES = 1 << 20


def bounded_lines(fh, path, error: type[Exception] = InputError, what: str = "text file"):
    """(line number, raw bytes) of a binary file, each line at most MAX_LINE_BYTES.

    Lines split on b"\n" only, so the numbers match what editors show; a longer line is
    refused at once as ``error`` naming the file and line ("not a ``what``?").
    """
    lineno = 0
    while True:
        raw = fh.readline(MAX_LINE_BYTES + 1)
        if not raw:
            return
        lineno += 1
        if len(raw) > MAX_LINE_BYTES:
            raise error(f"line longer than {MAX_LINE_BYTES} bytes (not {what}?)",
                        path=str(path), line=lineno)
        yield lineno, raw


def read_text_file(path, error: type[Exception] = InputError) -> str:
    """The whole file as UTF-8 text.

    Parameters
    ----------
    path : str or Path
    error : type
        A :class:`~slamnav.errors.SlamnavError` subclass taking ``(msg, path=)``
        (default :class:`~slamnav.errors.InputError`).

    Returns
    -------
    str

    Raises
    ------
    error
        "file not found", or "cannot read: …" (a folder, no permission, not UTF-8),
        naming the file.

    Examples
    --------
    >>> read_text_file("/nonexistent/map.csv")
    Traceback (most recent call last):
    ...
    slamnav.errors.InputError: /nonexistent/map.csv: file not found
    """
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error("file not found", path=str(path)) from None
    except IsADirectoryError:
        raise error("is a directory, not a file", path=str(path)) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"cannot read: {exc}", path=str(path)) from None


def open_binary(path, error: type[Exception] = InputError, what: str = "file"):
    """``open(path, "rb")`` with the OS errors as one-line ``error`` naming the file.

    Parameters
    ----------
    path : str or Path
    error : type
        As in :func:`read_text_file`.
    what : str
        What the file should be, for "is a directory, not a ``what``".

    Returns
    -------
    file object
        Binary, open for reading.
    """
    path = Path(path)
    try:
        return open(path, "rb")
    except FileNotFoundError:
        raise error("file not found", path=str(path)) from None
    except IsADirectoryError:
        raise error(f"is a directory, not a {what}", path=str(path)) from None
    except OSError as exc:
        raise error(f"cannot read: {exc.strerror or exc}", path=str(path)) from None


def check_npz(path, error: type[Exception] = InputError) -> None:
    """Refuse a file that is not an ``.npz`` (zip) archive before ``numpy.load`` sees
    it: numpy takes any other bytes for a pickle and advises loading it unsafely.

    Parameters
    ----------
    path : str or Path
    error : type
        As in :func:`read_text_file`.

    Raises
    ------
    error
        "file not found", "is a directory", or "not an .npz archive", naming the file.
    """
    with open_binary(path, error) as fh:
        head = fh.read(4)
    if head not in (b"PK\x03\x04", b"PK\x05\x06"):
        raise error("not an .npz archive (damaged, or another kind of file)", path=str(path))


def read_json_file(path, error: type[Exception] = InputError):
    """A JSON file, strictly: no ``NaN``/``Infinity`` and no number that overflows to
    infinity (``1e999``) — our writers never produce them, and a result holding one
    cannot be written back out.

    Parameters
    ----------
    path : str or Path
    error : type
        As in :func:`read_text_file`.

    Returns
    -------
    object
        The parsed value.

    Raises
    ------
    error
        Unreadable file, invalid JSON (with the line), or a non-finite number.
    """
    import json
    import math

    def finite(text):
        v = float(text)
        if not math.isfinite(v):
            raise ValueError(f"non-finite number {text[:30]}")
        return v

    def constant(name):
        raise ValueError(f"non-finite number {name}")

    text = read_text_file(path, error)
    try:
        return json.loads(text, parse_float=finite, parse_constant=constant)
    except json.JSONDecodeError as exc:
        raise error(f"not valid JSON: {exc.msg}", path=str(path), line=exc.lineno) from None
    except (ValueError, RecursionError) as exc:
        raise error(f"not valid JSON: {exc}", path=str(path)) from None
