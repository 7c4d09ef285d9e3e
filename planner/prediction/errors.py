"""Exceptions of ``planner.prediction`` (rooted at :class:`planner.errors.PlannerError`)."""

from __future__ import annotations

from planner.errors import PlannerError

__all__ = ["InvalidEstimate", "InvalidOccupancyParameter", "PredictionError"]


class PredictionError(PlannerError):
    """Root of every prediction error."""


class InvalidEstimate(PredictionError):
    """A ``HumanEstimate`` (or the time it is evaluated at) cannot be turned into volumes.

    Attributes:
        track_id: the person's track id.
        field: the offending field, e.g. ``"keypoints_world_m"``.
        reason: what is wrong with it.
    """

    def __init__(self, track_id: int, field: str, reason: str):
        self.track_id = track_id
        self.field = field
        self.reason = reason
        super().__init__(f"HumanEstimate (track {track_id}).{field}: {reason}")


class InvalidOccupancyParameter(PredictionError):
    """A configuration value is out of range (raised at construction, never in the loop)."""

    def __init__(self, field: str, reason: str):
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")
