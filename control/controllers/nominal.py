"""The nominal controller: executes the task plan and ignores the humans (no safety).

It is the unsafe baseline every safety controller is compared against: the Ruckig waypoint
follower of `planner.task`, at the scenario's speed scale of the datasheet limits.
"""

from __future__ import annotations

import numpy as np

from agorp.estimate import HumanEstimate
from control.controllers.base import ControllerOutput
from planner.task import PickAndPlaceTask, WaypointFollower
from robots.interface import RobotState
from robots.panda import PANDA_LIMITS

__all__ = ["NominalController"]


def scaled_limits(speed_scale: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Datasheet velocity, acceleration and jerk limits scaled by s, s^2 and s^3: a time
    scaling of the same path (each (7,))."""
    s = float(speed_scale)
    return (
        PANDA_LIMITS.qd_max_radps * s,
        PANDA_LIMITS.qdd_max_radps2 * s**2,
        PANDA_LIMITS.qddd_max_radps3 * s**3,
    )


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
        v, a, j = scaled_limits(speed_scale)
        self.period_s = period_s
        self._follower = WaypointFollower(
            task,
            q_start_rad,
            period_s=period_s,
            max_velocity_radps=v,
            max_acceleration_radps2=a,
            max_jerk_radps3=j,
        )

    def step(self, now_s: float, state: RobotState, humans: tuple[HumanEstimate, ...]) -> ControllerOutput:
        setpoint, event = self._follower.step(now_s + self.period_s)
        return ControllerOutput(
            setpoint, self._follower.status.value, self._follower.current_waypoint, event.completed_cycle
        )
