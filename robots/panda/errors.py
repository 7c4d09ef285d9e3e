"""Errors of the Panda package: one root, each error carries the data that explains it."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

__all__ = ["DescriptionNotFound", "InvalidCapsule", "InvalidJointVector", "PandaError"]


class PandaError(Exception):
    """Root of every error raised by ``robots.panda``."""


class DescriptionNotFound(PandaError):
    """The Panda URDF of example-robot-data is not installed where we looked."""

    def __init__(self, searched: Sequence[Path]) -> None:
        self.searched = tuple(searched)
        listing = "\n  ".join(str(p) for p in self.searched) or "(no candidate locations)"
        super().__init__(
            "example-robot-data's panda.urdf was not found; install `example-robot-data==6.0.0` "
            f"or set PANDA_URDF. Searched:\n  {listing}"
        )


class InvalidJointVector(PandaError, ValueError):
    """A joint vector has the wrong shape or non-finite entries."""

    def __init__(self, name: str, shape: tuple[int, ...], expected: tuple[int, ...]) -> None:
        self.name, self.shape, self.expected = name, shape, expected
        super().__init__(f"{name} must be a finite array of shape {expected}, got shape {shape}")


class InvalidCapsule(PandaError, ValueError):
    """A capsule's endpoints or radius are malformed, or a capsule file does not match the robot."""
