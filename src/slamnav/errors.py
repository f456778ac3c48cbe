"""The project's own exception types for errors a user can cause.

The CLI turns any :class:`SlamnavError` into one line on stderr and exit code 2.
"""

from __future__ import annotations


class SlamnavError(Exception):
    """Base for every error a user can cause (bad file, key, value, path)."""


class InputError(SlamnavError):
    """A bad input file or value, located by file, line and/or key.

    Parameters
    ----------
    message : str
        What is wrong.
    path : str, optional
        The file.
    line : int, optional
        1-based line number in ``path``.
    key : str, optional
        Dotted settings key (``sensor.max_range_m``).
    """

    def __init__(self, message: str, *, path: str | None = None,
                 line: int | None = None, key: str | None = None):
        self.reason = message
        self.path = None if path is None else str(path)
        self.line = line
        self.key = key
        super().__init__(self._format())

    def _format(self) -> str:
        where = ""
        if self.path is not None:
            where = self.path + (f":{self.line}" if self.line is not None else "")
        if self.key is not None:
            where = f"{where}: {self.key}" if where else self.key
        return f"{where}: {self.reason}" if where else self.reason


class ConfigError(InputError):
    """A bad settings key or value."""


class LogFormatError(InputError):
    """A malformed event-log or dataset line."""
