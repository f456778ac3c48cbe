"""The event log, version 1 (docs/formats.md): a plain-text record per line.

::

    # slamnav-log 1
    PARAM sigma_range 0.1
    ODOM t dx dy dth [c11 c12 c13 c22 c23 c33]
    OBS t range bearing [id]
    TRUTH t x y th
    LANDMARK id x y

Fields are separated by white space, ``#`` starts a comment, blank lines are ignored
and timed records (ODOM, OBS, TRUTH) come in non-decreasing time. Numbers are written
with ``repr`` (the shortest string that reads back to the same float), so a write/read
round trip is exact. The reader rejects every malformed line with
:class:`~slamnav.errors.LogFormatError` naming ``file:line`` and the reason — among
them an unknown PARAM name (with a "did you mean"), a bearing outside [-π, π], a
number beyond ±1e12, a repeated LANDMARK id or landmark id within one scan, a line
over 1 MiB, and a last line without its newline (a truncated file). The writer
refuses what the reader would.
"""

from __future__ import annotations

import io as _io
import math
from pathlib import Path
from typing import Iterable, Iterator, Sequence

import numpy as np

from ..errors import LogFormatError
from ..types import Landmark, Obs, Odom, Param, Record, Truth
from .atomic import atomic_open
from .files import MAX_ID, MAX_MAGNITUDE, bounded_lines, open_binary

LOG_VERSION = 1
HEADER = f"# slamnav-log {LOG_VERSION}"
KINDS = ("PARAM", "ODOM", "OBS", "TRUTH", "LANDMARK")
#: PARAM names a log may carry; any other is an error (a typo would silently
#: leave the noise at its default)
PARAM_NAMES = ("sigma_range", "sigma_bearing", "sensor_offset_x", "sensor_offset_y",
               "sensor_offset_th")
_TRIU = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))


# ---------------------------------------------------------------- reading

def parse_float(tok: str, what: str, path, lineno, limit: float | None = MAX_MAGNITUDE
                ) -> float:
    """A finite float from a text field (at most ``limit`` in size; None = any), else
    LogFormatError naming file:line and ``what``."""
    try:
        v = float(tok)
    except ValueError:
        raise LogFormatError(f"{what} is not a number: {tok[:30]!r}", path=path,
                             line=lineno) from None
    if not math.isfinite(v):
        raise LogFormatError(f"{what} is not finite: {tok[:30]!r}", path=path, line=lineno)
    if limit is not None and abs(v) > limit:
        raise LogFormatError(f"{what} is out of range (|value| > {limit:g}): "
                             f"{tok[:30]!r}", path=path, line=lineno)
    return v


_num = parse_float


def _int(tok: str, what: str, path, lineno) -> int:
    try:
        v = int(tok)
    except ValueError:
        raise LogFormatError(f"{what} is not an integer: {tok[:30]!r}", path=path,
                             line=lineno) from None
    if abs(v) > MAX_ID:
        raise LogFormatError(f"{what} is out of range (|id| > 2**63 - 1): {tok[:30]!r}",
                             path=path, line=lineno)
    return v


def _nfields(kind, fields, allowed, path, lineno):
    if len(fields) - 1 not in allowed:
        want = " or ".join(str(a) for a in allowed)
        hint = " (truncated?)" if len(fields) - 1 < max(allowed) else ""
        raise LogFormatError(f"{kind} needs {want} fields after the kind, got "
                             f"{len(fields) - 1}{hint}", path=path, line=lineno)


def range_bearing_problem(r: float, b: float) -> str | None:
    """The one rule for a range-bearing observation, shared by every reader.

    Parameters
    ----------
    r : float
        Range, m.
    b : float
        Bearing, rad.

    Returns
    -------
    str or None
        Why the pair is invalid (negative range, bearing outside [-π, π]), else None.
    """
    if not (math.isfinite(r) and math.isfinite(b)):
        return f"non-finite range or bearing ({r!r}, {b!r})"
    if r < 0.0:
        return f"negative range {r!r}"
    if r > MAX_MAGNITUDE:
        return f"range {r!r} out of range (> {MAX_MAGNITUDE:g})"
    if not -math.pi <= b <= math.pi:
        return f"bearing {b!r} outside [-pi, pi]"
    return None


def _param_name(name: str, path, lineno) -> str:
    if name not in PARAM_NAMES:
        import difflib
        close = difflib.get_close_matches(name, PARAM_NAMES, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise LogFormatError(f"unknown PARAM {name[:40]!r} (expected one of "
                             f"{', '.join(PARAM_NAMES)}){hint}", path=path, line=lineno)
    return name


def _cov_from_triu(vals: Sequence[float]) -> np.ndarray:
    c = np.empty((3, 3))
    for (i, j), v in zip(_TRIU, vals):
        c[i, j] = c[j, i] = v
    return c


def _is_pd(c: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(c)
    except np.linalg.LinAlgError:
        return False
    return True


def parse_line(text: str, path=None, lineno: int | None = None, *,
               skip_unknown: bool = False) -> Record | None:
    """Parse one line of an event log.

    Parameters
    ----------
    text : str
        The line (without or with its newline).
    path : str or Path, optional
        The file, for error messages.
    lineno : int, optional
        1-based line number, for error messages.
    skip_unknown : bool
        Return None for an unknown record kind instead of raising.

    Returns
    -------
    Record or None
        None for a blank or comment-only line (or a skipped unknown kind).

    Raises
    ------
    LogFormatError
        Wrong field count, non-numeric or non-finite field, negative range,
        non-integer id, ODOM covariance not positive definite, unknown kind.
    """
    path = None if path is None else str(path)
    hash_at = text.find("#")
    if hash_at >= 0:
        text = text[:hash_at]
    fields = text.split()
    if not fields:
        return None
    kind = fields[0]
    if kind == "ODOM":
        _nfields(kind, fields, (4, 10), path, lineno)
        t = _num(fields[1], "t", path, lineno)
        delta = np.array([_num(fields[2], "dx", path, lineno),
                          _num(fields[3], "dy", path, lineno),
                          _num(fields[4], "dth", path, lineno)])
        cov = None
        if len(fields) == 11:
            names = ("c11", "c12", "c13", "c22", "c23", "c33")
            vals = [_num(f, n, path, lineno) for f, n in zip(fields[5:], names)]
            cov = _cov_from_triu(vals)
            if not _is_pd(cov):
                raise LogFormatError("ODOM covariance is not positive definite",
                                     path=path, line=lineno)
        return Odom(t, delta, cov)
    if kind == "OBS":
        _nfields(kind, fields, (3, 4), path, lineno)
        t = _num(fields[1], "t", path, lineno)
        r = _num(fields[2], "range", path, lineno)
        b = _num(fields[3], "bearing", path, lineno)
        bad = range_bearing_problem(r, b)
        if bad is not None:
            raise LogFormatError(bad, path=path, line=lineno)
        lid = _int(fields[4], "id", path, lineno) if len(fields) == 5 else None
        return Obs(t, r, b, lid)
    if kind == "TRUTH":
        _nfields(kind, fields, (4,), path, lineno)
        vals = [_num(f, n, path, lineno) for f, n in zip(fields[1:], ("t", "x", "y", "th"))]
        return Truth(*vals)
    if kind == "LANDMARK":
        _nfields(kind, fields, (3,), path, lineno)
        lid = _int(fields[1], "id", path, lineno)
        return Landmark(lid, _num(fields[2], "x", path, lineno),
                        _num(fields[3], "y", path, lineno))
    if kind == "PARAM":
        _nfields(kind, fields, (2,), path, lineno)
        return Param(_param_name(fields[1], path, lineno),
                     _num(fields[2], "value", path, lineno))
    if skip_unknown:
        return None
    raise LogFormatError(f"unknown record kind {kind[:40]!r} (expected one of "
                         f"{', '.join(KINDS)})", path=path, line=lineno)


def record_time(rec: Record) -> float | None:
    """The time of a timed record (ODOM, OBS, TRUTH), else None."""
    return getattr(rec, "t", None)


def _check_version(line: str, path, lineno):
    parts = line.split()
    if len(parts) >= 2 and parts[0] == "#" and parts[1] == "slamnav-log":
        if len(parts) < 3 or parts[2] != str(LOG_VERSION):
            ver = parts[2] if len(parts) >= 3 else "?"
            raise LogFormatError(f"unsupported log version {ver[:20]!r} "
                                 f"(this reader knows {LOG_VERSION})", path=path, line=lineno)


def iter_lines(lines: Iterable[bytes | str], path=None, *,
               skip_unknown: bool = False) -> Iterator[Record]:
    """Parse an iterable of lines (bytes or str), checking time order.

    Parameters
    ----------
    lines : iterable of bytes or str
    path : str, optional
        Name used in error messages.
    skip_unknown : bool
        Skip unknown record kinds instead of raising.

    Yields
    ------
    Record

    Raises
    ------
    LogFormatError
        A malformed line (see :func:`parse_line`), time going backwards, a repeated
        LANDMARK id, or a landmark id twice in one scan (OBS records of one time).
    """
    path = None if path is None else str(path)
    last_t = -math.inf
    landmark_line: dict[int, int] = {}     # LANDMARK id -> its line
    scan_t, scan_line = None, {}           # OBS id -> its line, in the scan at scan_t
    for lineno, raw in enumerate(lines, start=1):
        if isinstance(raw, bytes):
            try:
                line = raw.decode("utf-8")
            except UnicodeDecodeError:
                raise LogFormatError("not UTF-8 text", path=path, line=lineno) from None
        else:
            line = raw
        if lineno == 1:
            _check_version(line, path, lineno)
        rec = parse_line(line, path, lineno, skip_unknown=skip_unknown)
        if rec is None:
            continue
        t = record_time(rec)
        if t is not None:
            if t < last_t:
                raise LogFormatError(f"time goes backwards ({t!r} after {last_t!r})",
                                     path=path, line=lineno)
            last_t = t
        if isinstance(rec, Landmark):
            if rec.id in landmark_line:
                raise LogFormatError(f"LANDMARK id {rec.id} again (first on line "
                                     f"{landmark_line[rec.id]})", path=path, line=lineno)
            landmark_line[rec.id] = lineno
        elif isinstance(rec, Obs) and rec.id is not None and rec.id >= 0:
            if rec.t != scan_t:
                scan_t, scan_line = rec.t, {}
            if rec.id in scan_line:
                raise LogFormatError(f"landmark id {rec.id} twice in the scan at t={rec.t!r} "
                                     f"(first on line {scan_line[rec.id]})", path=path,
                                     line=lineno)
            scan_line[rec.id] = lineno
        yield rec


def iter_log(path, skip_unknown: bool = False) -> Iterator[Record]:
    """Read an event log lazily, one record at a time.

    Parameters
    ----------
    path : str or Path
    skip_unknown : bool
        Skip unknown record kinds instead of raising.

    Yields
    ------
    Record
        ``Param``, ``Odom``, ``Obs``, ``Truth`` or ``Landmark``, in file order.

    Raises
    ------
    LogFormatError
        Missing or unreadable file, or a malformed line (with ``file:line``).
    """
    path = Path(path)
    with open_binary(path, LogFormatError, "log file") as fh:
        yield from iter_lines(_bounded_lines(fh, str(path)), str(path),
                              skip_unknown=skip_unknown)


def _bounded_lines(fh, path: str) -> Iterator[bytes]:
    """Lines of a binary file without their ends (:func:`.files.bounded_lines`); a
    final record line without its newline is refused as a likely truncation."""
    for lineno, raw in bounded_lines(fh, path, LogFormatError, "an event log"):
        if not raw.endswith(b"\n"):
            body = raw.split(b"#", 1)[0].strip()
            if body:
                # our writer ends every line; a cut file ends inside one
                raise LogFormatError("the last line has no newline (file truncated?); "
                                     "if the line is complete, end it with a newline",
                                     path=path, line=lineno)
        yield raw.rstrip(b"\r\n")


def read_log(path, skip_unknown: bool = False, require: Sequence[str] = ()) -> list[Record]:
    """Read a whole event log (see :func:`iter_log`).

    Parameters
    ----------
    path : str or Path
    skip_unknown : bool
        Skip unknown record kinds instead of raising.
    require : sequence of str
        Record kinds (``("ODOM", "OBS")``) of which at least one must be present.

    Returns
    -------
    list of Record

    Raises
    ------
    LogFormatError
        As :func:`iter_log`; also none of the ``require`` kinds (an empty or
        header-only log, or a truth file given for a log).
    """
    records = list(iter_log(path, skip_unknown=skip_unknown))
    if require:
        require_kinds(records, require, path)
    return records


def require_kinds(records: Sequence[Record], kinds: Sequence[str], path=None) -> None:
    """Raise unless ``records`` hold at least one record of one of ``kinds``.

    Parameters
    ----------
    records : sequence of Record
    kinds : sequence of str
        Among :data:`KINDS`.
    path : str or Path, optional
        The file, named in the error.

    Raises
    ------
    LogFormatError
        "no ODOM or OBS records", with what the file holds instead.
    """
    present = {type(r).__name__.upper() for r in records}
    if present & set(kinds):
        return
    held = ", ".join(k for k in KINDS if k in present) or "no records"
    raise LogFormatError(f"no {' or '.join(kinds)} records (it holds {held})",
                         path=None if path is None else str(path))


def parse_log_text(text: str, path: str | None = None,
                   skip_unknown: bool = False) -> list[Record]:
    """Parse a log held in a string (``path`` only names it in errors)."""
    return list(iter_lines(text.split("\n"), path, skip_unknown=skip_unknown))


# ---------------------------------------------------------------- writing

def _f(v) -> str:
    v = float(v)
    if not math.isfinite(v):
        raise ValueError(f"non-finite value {v!r} in a log record")
    if abs(v) > MAX_MAGNITUDE:  # the reader would refuse it
        raise ValueError(f"value {v!r} out of range (|value| > {MAX_MAGNITUDE:g})")
    return repr(v)


def format_record(rec: Record, with_ids: bool = True) -> str:
    """One record as a log line (without newline); floats via ``repr`` (exact).

    Parameters
    ----------
    rec : Record
    with_ids : bool
        Write OBS ids when present; False drops them (an unknown association).

    Raises
    ------
    ValueError
        A non-finite value, a negative range, a bearing outside [-π, π], an unknown
        PARAM name or an unknown record type.
    """
    if isinstance(rec, Odom):
        d = np.asarray(rec.delta, float).reshape(3)
        s = f"ODOM {_f(rec.t)} {_f(d[0])} {_f(d[1])} {_f(d[2])}"
        if rec.cov is not None:
            c = np.asarray(rec.cov, float).reshape(3, 3)
            s += " " + " ".join(_f(c[i, j]) for i, j in _TRIU)
        return s
    if isinstance(rec, Obs):
        s = f"OBS {_f(rec.t)} {_f(rec.range)} {_f(rec.bearing)}"
        bad = range_bearing_problem(float(rec.range), float(rec.bearing))
        if bad is not None:
            raise ValueError(f"{bad} in an OBS record")
        if with_ids and rec.id is not None:
            s += f" {int(rec.id)}"
        return s
    if isinstance(rec, Truth):
        return f"TRUTH {_f(rec.t)} {_f(rec.x)} {_f(rec.y)} {_f(rec.th)}"
    if isinstance(rec, Landmark):
        return f"LANDMARK {int(rec.id)} {_f(rec.x)} {_f(rec.y)}"
    if isinstance(rec, Param):
        name = str(rec.name)
        if not name or any(ch.isspace() for ch in name) or "#" in name:
            raise ValueError(f"PARAM name {name!r} must be one word without '#'")
        if name not in PARAM_NAMES:
            raise ValueError(f"unknown PARAM name {name!r} (the reader knows "
                             f"{', '.join(PARAM_NAMES)})")
        return f"PARAM {name} {_f(rec.value)}"
    raise ValueError(f"not a log record: {type(rec).__name__}")


def format_log(records: Iterable[Record], with_ids: bool = True,
               comments: Sequence[str] = ()) -> str:
    """The whole log as text: the version header, ``# comments``, one record a line."""
    buf = _io.StringIO()
    buf.write(HEADER + "\n")
    for c in comments:
        for ln in str(c).splitlines() or [""]:
            buf.write(f"# {ln}\n")
    last_t = -math.inf
    for k, rec in enumerate(records):
        t = record_time(rec)
        if t is not None:
            if t < last_t:
                raise ValueError(f"record {k}: time goes backwards ({t!r} after {last_t!r})")
            last_t = t
        buf.write(format_record(rec, with_ids) + "\n")
    return buf.getvalue()


def write_log(path, records: Iterable[Record], with_ids: bool = True,
              comments: Sequence[str] = ()) -> None:
    """Write an event log atomically.

    Parameters
    ----------
    path : str or Path
    records : iterable of Record
        In non-decreasing time (checked).
    with_ids : bool
        Keep OBS ids (True) or drop them (False: the association is unknown).
    comments : sequence of str
        Lines written as ``# ...`` after the header (e.g. scenario and seed).

    Raises
    ------
    ValueError
        A record that cannot be written (non-finite value, time going backwards).
    """
    text = format_log(records, with_ids=with_ids, comments=comments)
    with atomic_open(path, "w") as fh:
        fh.write(text)


__all__ = ["HEADER", "KINDS", "LOG_VERSION", "format_log", "format_record", "iter_lines",
           "iter_log", "parse_line", "parse_log_text", "read_log", "record_time",
           "range_bearing_problem", "require_kinds", "PARAM_NAMES",
           "write_log"]
