"""Exceptions of the planner package (one root, each carrying its data)."""

from __future__ import annotations

import numpy as np


class PlannerError(Exception):
    """Root of every planner error."""


class IkNotConverged(PlannerError):
    """Inverse kinematics did not reach `target_world_m` within tolerance."""

    def __init__(self, target_world_m: np.ndarray, position_error_m: float, rotation_error_rad: float):
        self.target_world_m = np.asarray(target_world_m)
        self.position_error_m = position_error_m
        self.rotation_error_rad = rotation_error_rad
        super().__init__(
            f"IK did not converge to TCP target {np.round(self.target_world_m, 4).tolist()} m: "
            f"position error {position_error_m:.4f} m, rotation error {rotation_error_rad:.4f} rad "
            "(unreachable or outside the joint limits)"
        )


class TrajectoryError(PlannerError):
    """Ruckig rejected the input or failed to compute a trajectory."""
