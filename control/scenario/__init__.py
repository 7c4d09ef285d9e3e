"""Scenario files: the versioned YAML format, its validation and the bundled scenarios."""

from control.scenario.loader import (
    DEFAULT_SCENARIO,
    ScenarioError,
    bundled_scenarios,
    load_scenario,
    parse_scenario,
    resolve_scenario_path,
    with_settings,
)
from control.scenario.schema import FORMAT_VERSION, Scenario

__all__ = [
    "DEFAULT_SCENARIO",
    "FORMAT_VERSION",
    "Scenario",
    "ScenarioError",
    "bundled_scenarios",
    "load_scenario",
    "parse_scenario",
    "resolve_scenario_path",
    "with_settings",
]
