"""Pick-and-place cycle: Cartesian waypoints of the TCP turned into joint targets by IK.

One cycle: above the pick point -> down to it -> dwell (grasp) -> up -> above the place point
-> down -> dwell (release) -> up. A cycle completes at the release. After the requested number
of cycles the robot returns to its start configuration and holds. The TCP keeps the start
configuration's orientation (pointing down from the ready pose).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planner.ik import TCP_FRAME, solve_tcp_ik
from robots.panda import pinocchio_model

__all__ = ["PickAndPlaceTask", "TaskWaypoint", "plan_pick_and_place"]


@dataclass(frozen=True)
class TaskWaypoint:
    """A joint-space waypoint with the action taken on arrival.

    `q_rad` (7,) joint target; `p_world_m` (3,) TCP position it realises [m]; `dwell_s` time held
    after arrival [s]; `completes_cycle` marks the release that finishes one pick-and-place.
    """

    name: str
    q_rad: np.ndarray  # (7,)
    p_world_m: np.ndarray  # (3,)
    dwell_s: float = 0.0
    completes_cycle: bool = False


@dataclass(frozen=True)
class PickAndPlaceTask:
    """The waypoints of the whole task, in order, and the number of cycles they contain."""

    waypoints: tuple[TaskWaypoint, ...]
    cycles: int


def plan_pick_and_place(
    q_start_rad: np.ndarray,
    pick_world_m: np.ndarray,
    place_world_m: np.ndarray,
    *,
    approach_height_m: float,
    dwell_s: float,
    cycles: int,
) -> PickAndPlaceTask:
    """Plan `cycles` pick-and-place cycles from `q_start_rad` (7,) [rad].

    `pick_world_m`, `place_world_m` (3,) TCP positions in the world frame [m]; the TCP approaches
    each from `approach_height_m` [m] above. Raises `planner.errors.IkNotConverged` when a point
    is out of reach.
    """
    model = pinocchio_model()
    data = model.createData()
    q_start = np.asarray(q_start_rad, dtype=np.float64)
    pin.framesForwardKinematics(model, data, q_start)
    R_world_tcp = data.oMf[model.getFrameId(TCP_FRAME)].rotation.copy()
    lift = np.array([0.0, 0.0, approach_height_m])
    pick, place = np.asarray(pick_world_m, float), np.asarray(place_world_m, float)
    plan = [
        ("above_pick", pick + lift, 0.0, False),
        ("pick", pick, dwell_s, False),
        ("lift", pick + lift, 0.0, False),
        ("above_place", place + lift, 0.0, False),
        ("place", place, dwell_s, True),
        ("retract", place + lift, 0.0, False),
    ]
    waypoints: list[TaskWaypoint] = []
    q_seed = q_start
    cycle_waypoints: list[TaskWaypoint] = []
    for name, p_world, dwell, completes in plan:
        q = solve_tcp_ik(pin.SE3(R_world_tcp, p_world), q_seed, model=model)
        cycle_waypoints.append(TaskWaypoint(name, q, p_world.copy(), dwell, completes))
        q_seed = q
    for _ in range(cycles):
        waypoints.extend(cycle_waypoints)
    pin.framesForwardKinematics(model, data, q_start)
    p_home = data.oMf[model.getFrameId(TCP_FRAME)].translation.copy()
    waypoints.append(TaskWaypoint("home", q_start.copy(), p_home))
    return PickAndPlaceTask(tuple(waypoints), cycles)
