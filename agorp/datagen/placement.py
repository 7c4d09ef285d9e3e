"""Floor-plan geometry for placing furniture and people: oriented footprints and clearances.

Everything is on the floor plane in world x, y [m] (z up, origin at the robot base). A footprint
is an oriented rectangle: centre, yaw about world z [rad] and half extents along its local x
(length) and y (depth). The robot's keep-out zone is a disc around the base that covers its reach
and its work table, so furniture never stands where the arm can swing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.cell.furniture import WORK_TABLE_SIZE_XY_M, WORK_TABLE_XY_M

__all__ = [
    "ROBOT_KEEP_OUT_RADIUS_M",
    "ROOM_HALF_EXTENT_M",
    "WORK_TABLE_FOOTPRINT",
    "Footprint",
    "point_segment_distance",
]

# Panda reach 0.855 m (Franka datasheet) + 0.1 m margin: the arm cannot touch furniture beyond it.
ROBOT_KEEP_OUT_RADIUS_M = 0.95
ROOM_HALF_EXTENT_M = 4.6  # people, cameras and furniture stay within |x|, |y| <= this [m]


@dataclass(frozen=True)
class Footprint:
    """An oriented rectangle on the floor.

    Attributes:
        center_xy_m: (2,) centre in the world [m].
        yaw_rad: rotation of the local x axis from world x [rad].
        half_extents_m: (2,) half length (local x) and half depth (local y) [m].
    """

    center_xy_m: tuple[float, float]
    yaw_rad: float
    half_extents_m: tuple[float, float]

    def _rotation(self) -> np.ndarray:
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        return np.array([[c, -s], [s, c]])  # (2, 2) local -> world

    def to_local(self, points_xy_m: np.ndarray) -> np.ndarray:
        """(N, 2) world points in the footprint frame [m]."""
        p = np.asarray(points_xy_m, dtype=float).reshape(-1, 2) - np.asarray(self.center_xy_m)
        return p @ self._rotation()

    def corners(self) -> np.ndarray:
        """(4, 2) corners in the world [m], counter-clockwise."""
        hx, hy = self.half_extents_m
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        return local @ self._rotation().T + np.asarray(self.center_xy_m)

    def distance_to_points(self, points_xy_m: np.ndarray) -> np.ndarray:
        """(N,) distance of each point to the rectangle [m] (0 inside)."""
        local = np.abs(self.to_local(points_xy_m)) - np.asarray(self.half_extents_m)
        return np.linalg.norm(np.maximum(local, 0.0), axis=1)

    def distance_to_segment(self, a_xy_m: np.ndarray, b_xy_m: np.ndarray) -> float:
        """Distance from the segment a-b to the rectangle [m] (0 if they intersect)."""
        a, b = np.asarray(a_xy_m, dtype=float), np.asarray(b_xy_m, dtype=float)
        if _segment_crosses_rectangle(self.to_local(np.stack([a, b])), np.asarray(self.half_extents_m)):
            return 0.0
        d_ends = float(self.distance_to_points(np.stack([a, b])).min())
        d_corners = float(point_segment_distance(self.corners(), a, b).min())
        return min(d_ends, d_corners)

    def distance_to(self, other: Footprint) -> float:
        """Distance between two rectangles [m] (0 if they overlap)."""
        corners_a, corners_b = self.corners(), other.corners()
        edges = [(corners_b[i], corners_b[(i + 1) % 4]) for i in range(4)]
        if any(
            _segment_crosses_rectangle(self.to_local(np.stack(e)), np.asarray(self.half_extents_m))
            for e in edges
        ):
            return 0.0
        if np.any(self.distance_to_points(corners_b) == 0.0) or np.any(
            other.distance_to_points(corners_a) == 0.0
        ):
            return 0.0
        return float(min(self.distance_to_points(corners_b).min(), other.distance_to_points(corners_a).min()))


def _segment_crosses_rectangle(ab_local: np.ndarray, half: np.ndarray) -> bool:
    """Whether a segment (2, 2) in the rectangle frame meets the axis-aligned box |x| <= half."""
    a, d = ab_local[0], ab_local[1] - ab_local[0]
    t0, t1 = 0.0, 1.0
    for k in range(2):  # slab clipping (Liang-Barsky)
        if abs(d[k]) < 1e-12:
            if abs(a[k]) > half[k]:
                return False
            continue
        ta, tb = (-half[k] - a[k]) / d[k], (half[k] - a[k]) / d[k]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
        if t0 > t1:
            return False
    return True


def point_segment_distance(points_xy_m: np.ndarray, a_xy_m: np.ndarray, b_xy_m: np.ndarray) -> np.ndarray:
    """(N,) distance of points (N, 2) to the segment a-b [m]."""
    p = np.asarray(points_xy_m, dtype=float).reshape(-1, 2)
    a, b = np.asarray(a_xy_m, dtype=float), np.asarray(b_xy_m, dtype=float)
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


# The robot's work table, as ``robots.cell.build_cell`` places it by default.
WORK_TABLE_FOOTPRINT = Footprint(
    (float(WORK_TABLE_XY_M[0]), float(WORK_TABLE_XY_M[1])),
    0.0,
    (0.5 * float(WORK_TABLE_SIZE_XY_M[0]), 0.5 * float(WORK_TABLE_SIZE_XY_M[1])),
)
