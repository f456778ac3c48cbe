"""Bundled scenarios (package data: ``slamnav/scenarios/*.toml``).

Each TOML file is a :class:`slamnav.config.scenario.ScenarioSettings`; its file name
(without ``.toml``) is the scenario's name.

Examples
--------
>>> "thesis-80" in dict(list_scenarios())
True
"""

from __future__ import annotations


from ..config.scenario import (BUNDLED_DIR, ScenarioSettings, bundled_names, list_scenarios,
                               load_scenario, scenario_path)

__all__ = ["BUNDLED_DIR", "ScenarioSettings", "bundled_names", "list_scenarios",
           "load_scenario", "scenario_path"]
