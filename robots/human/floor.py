"""Where the human stands: the floor of the cell in the world frame.

The robot's work table top is at z = 0 (the world origin is the robot base on it); the floor
is 0.80 m below (see docs/CONTRACTS.md).
"""

from __future__ import annotations

__all__ = ["FLOOR_Z_M"]

FLOOR_Z_M = -0.80
