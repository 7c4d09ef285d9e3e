"""Learning-rate schedule, AGORP Sec. III-F: Adam at 1e-4, x0.1 at epochs 50 and 70 of 80.

For E epochs the decays happen after ``round(0.625 E)`` and ``round(0.875 E)`` epochs (50/80 and
70/80), rounding halves up (``floor(x + 0.5)``, not Python's round-half-to-even). The schedule is
stepped once per epoch; the learning rate of epoch e (0-based) is ``lr * 0.1 ** (number of
milestones <= e)``.
"""

from __future__ import annotations

import math

import torch

__all__ = ["DECAY", "MultiStepFactor", "make_scheduler", "milestones"]

DECAY = 0.1
FRACTIONS = (50 / 80, 70 / 80)


def milestones(epochs: int) -> tuple[int, int]:
    """Epoch indices at which the learning rate is multiplied by 0.1 (50 and 70 for 80 epochs)."""
    return tuple(int(math.floor(f * epochs + 0.5)) for f in FRACTIONS)


class MultiStepFactor:
    """Learning-rate factor ``0.1 ** (number of milestones <= epoch)`` (picklable, for LambdaLR)."""

    def __init__(self, epoch_milestones: tuple[int, ...]) -> None:
        self.epoch_milestones = tuple(int(m) for m in epoch_milestones)

    def __call__(self, epoch: int) -> float:
        return DECAY ** sum(1 for m in self.epoch_milestones if epoch >= m)


def make_scheduler(optimizer: torch.optim.Optimizer, epochs: int) -> torch.optim.lr_scheduler.LambdaLR:
    """Per-epoch schedule for ``epochs`` epochs; call ``step()`` after each epoch."""
    return torch.optim.lr_scheduler.LambdaLR(optimizer, MultiStepFactor(milestones(epochs)))
