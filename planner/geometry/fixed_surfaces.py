"""The cell's fixed surfaces (work table, furniture, glass, floor) as oriented boxes and a floor
plane, and how close a body-part capsule comes to them: where a robot could clamp a body part.

Built once from the compiled MuJoCo cell (static geoms do not move). Boxes are the scene geoms'
own boxes, or for other geom types MuJoCo's bounding box of the geom (a superset). World frame,
metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numba
import numpy as np

__all__ = ["FixedSurfaces"]

_SAMPLES = 9  # points along each capsule axis; the bound subtracts half their spacing


@dataclass(frozen=True)
class FixedSurfaces:
    """B oriented boxes (centre (B, 3), rotation world-from-box (B, 3, 3), half extents (B, 3)) and
    the floor height [m] (None: no floor)."""

    center_world_m: np.ndarray
    rotation_world: np.ndarray
    half_size_m: np.ndarray
    floor_z_m: float | None

    @staticmethod
    def none() -> FixedSurfaces:
        return FixedSurfaces(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)), None)

    @staticmethod
    def from_cell(cell) -> FixedSurfaces:
        """The scene geoms of a `robots.cell.Cell` (its table, occluders and floor)."""
        model = cell.model
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        centers, rotations, halves, floor = [], [], [], None
        for g in sorted(cell.scene_geom_ids):
            rot = data.geom_xmat[g].reshape(3, 3)
            if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
                z = float(data.geom_xpos[g][2])
                floor = z if floor is None else max(floor, z)
                continue
            if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                center, half = data.geom_xpos[g].copy(), model.geom_size[g].copy()
            else:
                center = data.geom_xpos[g] + rot @ model.geom_aabb[g][:3]
                half = model.geom_aabb[g][3:].copy()
            centers.append(center), rotations.append(rot.copy()), halves.append(half)
        if not centers:
            return FixedSurfaces(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)), floor)
        return FixedSurfaces(np.array(centers), np.array(rotations), np.array(halves), floor)

    def capsule_gap_m(self, a_world_m: np.ndarray, b_world_m: np.ndarray, radius_m: np.ndarray) -> np.ndarray:
        """A lower bound [m] (V,) on the gap between each capsule (axis a-b (V, 3), radius (V,)) and
        the nearest fixed surface (negative: overlapping); inf where there is none: the distance
        of `_SAMPLES` points along the axis to the boxes and the floor, minus half their spacing
        and the radius."""
        as_f64 = lambda x: np.ascontiguousarray(x, dtype=np.float64)  # noqa: E731
        return _capsule_gap(
            as_f64(a_world_m), as_f64(b_world_m), as_f64(radius_m), as_f64(self.center_world_m),
            as_f64(self.rotation_world), as_f64(self.half_size_m),
            np.inf if self.floor_z_m is None else float(self.floor_z_m),
        )  # fmt: skip


@numba.njit(cache=True)
def _capsule_gap(a, b, radius, centers, rotations, halves, floor_z):
    """`FixedSurfaces.capsule_gap_m` over every capsule; `floor_z` inf: no floor."""
    gap = np.full(len(radius), np.inf)
    for v in range(len(radius)):
        if not (len(halves) or np.isfinite(floor_z)):
            break
        length = np.sqrt((b[v, 0] - a[v, 0]) ** 2 + (b[v, 1] - a[v, 1]) ** 2 + (b[v, 2] - a[v, 2]) ** 2)
        nearest = np.inf
        for s in range(_SAMPLES):
            t = s / (_SAMPLES - 1)
            p = a[v] + t * (b[v] - a[v])
            if np.isfinite(floor_z):
                nearest = min(nearest, p[2] - floor_z)
            for box in range(len(halves)):
                squared = 0.0
                for i in range(3):  # the point in box axes: R^T (p - c)
                    local = 0.0
                    for j in range(3):
                        local += rotations[box, j, i] * (p[j] - centers[box, j])
                    excess = max(abs(local) - halves[box, i], 0.0)
                    squared += excess * excess
                nearest = min(nearest, np.sqrt(squared))
        gap[v] = nearest - 0.5 * length / (_SAMPLES - 1) - radius[v]
    return gap
