"""Exceptions of ``planner.geometry`` (rooted at :class:`planner.errors.PlannerError`)."""

from __future__ import annotations

from planner.errors import PlannerError

__all__ = ["GeometryError", "InvalidGeometryInput"]


class GeometryError(PlannerError):
    """Root of every geometry error."""


class InvalidGeometryInput(GeometryError):
    """An input array has the wrong shape, is non-finite, or names an unknown link.

    Attributes:
        name: the offending argument.
        reason: what is wrong with it.
    """

    def __init__(self, name: str, reason: str):
        self.name = name
        self.reason = reason
        super().__init__(f"{name}: {reason}")
