"""Report pages (layer 5): the mission report, its animation, chapter 5 reproduction.

* :func:`write_mission_report` — figures, animation, ``index.md``/``index.html`` and
  ``view.html`` in a mission result folder.
* :func:`slamnav.report.reproduce.reproduce` — the thesis' chapter 5 in one call.
"""

from .mission_report import write_mission_report

__all__ = ["write_mission_report"]
