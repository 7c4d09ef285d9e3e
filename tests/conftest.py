"""Shared set-up of the unit tests.

torch is imported before any test runs: importing it (its triton and torchvision modules) in a
process that already holds a MuJoCo EGL context crashes that process, and which test first
renders and which first imports torch depends on the selection (`-k`, `-m`, one file).
"""

from __future__ import annotations

import torch  # noqa: F401  (see the module docstring)
import torchvision  # noqa: F401
