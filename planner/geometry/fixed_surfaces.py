"""The cell's fixed surfaces (work table, furniture, glass, floor) as oriented boxes and a floor
plane, and how close a body-part capsule comes to them: where a robot could clamp a body part.

Built once from the compiled MuJoCo cell (static geoms do not move). Boxes are the scene geoms'
own boxes, or for other geom types MuJoCo's bounding box of the geom (a superset). World frame,
metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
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
        the nearest fixed surface (negative: overlapping); inf where there is none."""
        v = len(radius_m)
        gap = np.full(v, np.inf)
        if not v:
            return gap
        t = np.linspace(0.0, 1.0, _SAMPLES)
        points = a_world_m[:, None, :] + t[None, :, None] * (b_world_m - a_world_m)[:, None, :]  # (V, S, 3)
        half_spacing = 0.5 * np.linalg.norm(b_world_m - a_world_m, axis=1) / (_SAMPLES - 1)  # (V,)
        if len(self.half_size_m):
            local = np.einsum(
                "bji,vsbj->vsbi", self.rotation_world, points[:, :, None, :] - self.center_world_m
            )
            excess = np.maximum(np.abs(local) - self.half_size_m, 0.0)  # (V, S, B, 3)
            gap = np.min(np.linalg.norm(excess, axis=3), axis=(1, 2))
        if self.floor_z_m is not None:
            gap = np.minimum(gap, np.min(points[:, :, 2], axis=1) - self.floor_z_m)
        return gap - half_spacing - radius_m
