"""The robot's nominal task: Cartesian pick-and-place waypoints and their jerk-limited execution."""

from planner.task.pick_and_place import PickAndPlaceTask, TaskWaypoint, plan_pick_and_place
from planner.task.waypoint_follower import FollowerStatus, WaypointFollower

__all__ = [
    "FollowerStatus",
    "PickAndPlaceTask",
    "TaskWaypoint",
    "WaypointFollower",
    "plan_pick_and_place",
]
