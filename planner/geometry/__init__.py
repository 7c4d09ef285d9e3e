"""Geometry of the robot-human separation: robot link capsules on Pinocchio, FCL distance queries."""

from planner.geometry.errors import GeometryError, InvalidGeometryInput
from planner.geometry.fcl_distance import RobotHumanDistance, SeparationReport
from planner.geometry.robot_capsules import RobotCapsuleKinematics

__all__ = [
    "GeometryError",
    "InvalidGeometryInput",
    "RobotCapsuleKinematics",
    "RobotHumanDistance",
    "SeparationReport",
]
