"""What every controller of the loop provides: one setpoint and one status per tick."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from agorp.estimate import HumanEstimate
from robots.interface import JointSetpoint, RobotState

__all__ = ["Controller", "ControllerOutput"]


@dataclass(frozen=True)
class ControllerOutput:
    """One tick's decision: the setpoint, a status word ("moving", "dwelling", "done",
    "yielding", "holding", "protective_stop"), the task waypoint being approached, whether a task cycle
    completed this tick, whether the robot is in protective stop and why, and a dictionary of
    loggable details (distances, QP status, ...)."""

    setpoint: JointSetpoint
    status: str
    waypoint: str | None = None
    completed_cycle: bool = False
    protective_stop: bool = False
    reasons: tuple[str, ...] = ()
    info: dict | None = None


class Controller(Protocol):
    name: str

    def step(self, now_s: float, state: RobotState, humans: tuple[HumanEstimate, ...]) -> ControllerOutput:
        """Decide the setpoint for the end of the tick that starts at `now_s` [s]."""
        ...
