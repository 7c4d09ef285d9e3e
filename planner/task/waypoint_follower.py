"""Jerk-limited execution of joint waypoints with Ruckig's online position interface.

Each control tick advances Ruckig by one tick period from the last commanded state toward the
current waypoint, so the setpoints are continuous in position, velocity and acceleration and
stay within the velocity, acceleration and jerk limits given. Reaching a waypoint starts its
dwell; then the next waypoint becomes the target. Because Ruckig re-plans from the current state
every tick, a supervisor can scale or pause the motion at any tick without a discontinuity.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
import ruckig

from planner.errors import TrajectoryError
from planner.task.pick_and_place import PickAndPlaceTask
from robots.interface import JointSetpoint
from robots.panda import PANDA_LIMITS

__all__ = ["ARRIVAL_TOL_RAD", "ARRIVAL_TOL_RADPS", "FollowerStatus", "WaypointFollower"]

# a waypoint is reached when every joint is this close to it and this slow [rad], [rad/s]: about
# 1 mm at the TCP, the accuracy a velocity-level safety layer that re-plans every tick keeps
ARRIVAL_TOL_RAD = 2e-3
ARRIVAL_TOL_RADPS = 5e-2


class FollowerStatus(Enum):
    MOVING = "moving"
    DWELLING = "dwelling"
    DONE = "done"


@dataclass(frozen=True)
class FollowerEvent:
    """What happened during one tick: a waypoint reached and whether it completed a cycle."""

    reached: str | None = None
    completed_cycle: bool = False


class WaypointFollower:
    """Follows `task.waypoints` at `period_s` [s] ticks under the given joint limits (each (7,)).

    `start_rad` (7,) is the initial commanded position (the robot at rest there).
    """

    def __init__(
        self,
        task: PickAndPlaceTask,
        start_rad: np.ndarray,
        *,
        period_s: float,
        max_velocity_radps: np.ndarray,
        max_acceleration_radps2: np.ndarray,
        max_jerk_radps3: np.ndarray,
    ) -> None:
        self._task = task
        self._index = 0
        self._dwell_left_s = 0.0
        self._otg = ruckig.Ruckig(7, period_s)
        self._input = ruckig.InputParameter(7)
        self._output = ruckig.OutputParameter(7)
        self._input.current_position = np.asarray(start_rad, float).tolist()
        self._input.current_velocity = [0.0] * 7
        self._input.current_acceleration = [0.0] * 7
        self._input.max_velocity = np.asarray(max_velocity_radps, float).tolist()
        self._input.max_acceleration = np.asarray(max_acceleration_radps2, float).tolist()
        self._input.max_jerk = np.asarray(max_jerk_radps3, float).tolist()
        self._set_target()
        self.cycles_completed = 0

    @classmethod
    def at_speed_scale(
        cls, task: PickAndPlaceTask, start_rad: np.ndarray, *, period_s: float, speed_scale: float
    ) -> WaypointFollower:
        """A follower at `speed_scale` of the Panda datasheet limits: velocity, acceleration and
        jerk scaled by s, s^2 and s^3, a time scaling of the same path."""
        s = float(speed_scale)
        return cls(
            task,
            start_rad,
            period_s=period_s,
            max_velocity_radps=PANDA_LIMITS.qd_max_radps * s,
            max_acceleration_radps2=PANDA_LIMITS.qdd_max_radps2 * s**2,
            max_jerk_radps3=PANDA_LIMITS.qddd_max_radps3 * s**3,
        )

    @property
    def status(self) -> FollowerStatus:
        if self._index >= len(self._task.waypoints):
            return FollowerStatus.DONE
        return FollowerStatus.DWELLING if self._dwell_left_s > 0.0 else FollowerStatus.MOVING

    @property
    def current_waypoint(self) -> str | None:
        return None if self._index >= len(self._task.waypoints) else self._task.waypoints[self._index].name

    def _set_target(self) -> None:
        if self._index < len(self._task.waypoints):
            self._input.target_position = self._task.waypoints[self._index].q_rad.tolist()
            self._input.target_velocity = [0.0] * 7
            self._input.target_acceleration = [0.0] * 7

    def _hold(self, stamp_s: float) -> JointSetpoint:
        q = np.array(self._input.current_position)
        return JointSetpoint(stamp_s, q, np.zeros(7), np.zeros(7))

    def resync(self, q_rad: np.ndarray, qd_radps: np.ndarray, qdd_radps2: np.ndarray) -> None:
        """Continue from the state actually commanded (7,) each, e.g. after a safety layer changed
        the last setpoint; Ruckig re-plans from there at the next `step`."""
        self._input.current_position = np.asarray(q_rad, float).tolist()
        self._input.current_velocity = np.asarray(qd_radps, float).tolist()
        self._input.current_acceleration = np.asarray(qdd_radps2, float).tolist()

    def _arrived(self) -> bool:
        target = self._task.waypoints[self._index].q_rad
        q, qd = np.array(self._input.current_position), np.array(self._input.current_velocity)
        return bool(np.max(np.abs(q - target)) < ARRIVAL_TOL_RAD and np.max(np.abs(qd)) < ARRIVAL_TOL_RADPS)

    def step(self, stamp_s: float) -> tuple[JointSetpoint, FollowerEvent]:
        """Advance one tick; returns the setpoint for time `stamp_s` [s] (end of the tick).

        A waypoint counts as reached when the current state (Ruckig's own, or the one given to
        `resync`) is at it and at rest; then its dwell starts, or the next waypoint becomes the
        target in the same tick.
        """
        if self.status is FollowerStatus.DONE:
            return self._hold(stamp_s), FollowerEvent()
        if self.status is FollowerStatus.DWELLING:
            self._dwell_left_s -= self._otg.delta_time
            if self._dwell_left_s <= 1e-9:
                self._dwell_left_s = 0.0
                self._index += 1
                self._set_target()
            return self._hold(stamp_s), FollowerEvent()
        event = FollowerEvent()
        if self._arrived():
            waypoint = self._task.waypoints[self._index]
            event = FollowerEvent(reached=waypoint.name, completed_cycle=waypoint.completes_cycle)
            if waypoint.completes_cycle:
                self.cycles_completed += 1
            if waypoint.dwell_s > 0.0:
                self._dwell_left_s = waypoint.dwell_s
                return self._hold(stamp_s), event
            self._index += 1
            self._set_target()
            if self.status is FollowerStatus.DONE:
                return self._hold(stamp_s), event
        result = self._otg.update(self._input, self._output)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise TrajectoryError(f"Ruckig failed toward waypoint {self.current_waypoint!r}: {result}")
        self._output.pass_to_input(self._input)
        setpoint = JointSetpoint(
            stamp_s,
            np.array(self._output.new_position),
            np.array(self._output.new_velocity),
            np.array(self._output.new_acceleration),
        )
        return setpoint, event
