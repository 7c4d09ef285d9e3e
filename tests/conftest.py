"""Shared set-up of the unit tests: the controllers' `task` fixture (the tick-level rig around it
is ``loop_driver.py``).

torch is imported before any test runs: importing it (its triton and torchvision modules) in a
process that already holds a MuJoCo EGL context crashes that process, and which test first
renders and which first imports torch depends on the selection (`-k`, `-m`, one file).
"""

from __future__ import annotations

import pytest
import torch  # noqa: F401  (see the module docstring)
import torchvision  # noqa: F401

from planner.task import plan_pick_and_place
from robots.panda import HOME_Q_RAD


@pytest.fixture(scope="session")
def task():
    """One pick-and-place cycle from home (the controllers' task in the tick-level tests)."""
    return plan_pick_and_place(
        HOME_Q_RAD, [0.45, -0.35, 0.05], [0.45, 0.35, 0.05], approach_height_m=0.15, dwell_s=0.4, cycles=1
    )
