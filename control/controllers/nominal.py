"""The nominal controller: executes the task plan and ignores the humans (no safety).

It is the unsafe baseline every safety controller is compared against: the Ruckig waypoint
follower of `planner.task`, at the scenario's speed scale of the datasheet limits.
"""

from __future__ import annotations

import numpy as np

from agorp.estimate import HumanEstimate
from control.controllers.base import ControllerOutput
from planner.task import PickAndPlaceTask, WaypointFollower
from robots.interface import JointSetpoint, RobotState

__all__ = ["NominalController"]


class NominalController:
    """Follows `task` from `q_start_rad` (7,) at `period_s` [s] ticks."""

    name = "nominal"

    def __init__(
        self,
        task: PickAndPlaceTask,
        q_start_rad: np.ndarray,
        *,
        period_s: float,
        speed_scale: float,
        perception_latency_s: float = 0.0,
    ) -> None:
        self.period_s = period_s
        self._follower = WaypointFollower.at_speed_scale(
            task, q_start_rad, period_s=period_s, speed_scale=speed_scale
        )

    def step(self, now_s: float, state: RobotState, humans: tuple[HumanEstimate, ...]) -> ControllerOutput:
        if state.collision_reflex:  # the arm stopped itself: the plan goes on from where it stands
            rest = np.zeros(7)
            self._follower.resync(state.q_rad, rest, rest)
            return ControllerOutput(
                JointSetpoint(now_s + self.period_s, state.q_rad.copy(), rest, rest),
                "collision_reflex",
                self._follower.current_waypoint,
                reasons=("collision_reflex: the arm's collision reflex stopped it on a contact",),
            )
        setpoint, event = self._follower.step(now_s + self.period_s)
        return ControllerOutput(
            setpoint, self._follower.status.value, self._follower.current_waypoint, event.completed_cycle
        )
