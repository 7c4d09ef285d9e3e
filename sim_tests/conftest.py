"""Closed-loop test fixtures: one cached run per (scenario, controller, seed, shield).

Several tests judge the same run (the bundled scenario under its own controller and seed is
both the determinism reference and a safety case): `scenario_metrics` runs it once per test
session, without a log, and hands every caller the same metrics.
"""

from __future__ import annotations

import functools
import tempfile
from pathlib import Path

import pytest
import torch  # noqa: F401  (before any EGL context: see tests/conftest.py)
import torchvision  # noqa: F401

from control.runner import run_scenario
from control.scenario import bundled_scenarios, load_scenario


def pytest_collection_modifyitems(items):
    """Every closed-loop test is in the `sim` tier (``make test-fast`` leaves it out)."""
    here = Path(__file__).parent
    for item in items:
        if here in Path(item.fspath).parents:
            item.add_marker(pytest.mark.sim)


@functools.cache
def _metrics(name: str, controller: str | None, seed: int | None, shield: str | None) -> dict:
    path = bundled_scenarios()[name]
    with tempfile.TemporaryDirectory(prefix="agorp-simtest-") as tmp:
        return run_scenario(
            load_scenario(path),
            scenario_text=path.read_text(),
            out_dir=Path(tmp),
            controller=controller,
            seed=seed,
            shield=shield,
            progress=False,
            write_log=False,
        ).metrics


@pytest.fixture(scope="session")
def scenario_metrics():
    """``scenario_metrics(name, controller=None, seed=None, shield=None)``: the metrics of that
    bundled scenario's run without a log (None: the scenario's own value), run once per session."""

    def metrics(name: str, controller: str | None = None, seed: int | None = None, shield: str | None = None):
        return _metrics(name, controller, seed, shield)

    return metrics
