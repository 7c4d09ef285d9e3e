"""Low-level helpers that add static, box-shaped scene geometry to an ``MjSpec``.

Every scene asset is one static body (no joint, welded to the world) whose frame sits on the floor
at the asset's footprint centre: origin at ``(x, y, FLOOR_Z_M)``, yawed by ``yaw_rad`` about the
world z axis. Asset geometry is given in that local frame: x along the asset's length, y along its
depth (+y is the back), z up from the floor [m]. Geoms are boxes only (cheap collision and
rendering) and carry the scene collision bits of ``robots.collision_groups``.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from robots.cell import _validation as check
from robots.cell.environment import FLOOR_Z_M
from robots.cell.errors import InvalidCellConfig
from robots.collision_groups import GROUP_SCENE, SCENE_CONAFFINITY, SCENE_CONTYPE

__all__ = ["add_scene_box", "add_static_body", "yaw_quat"]


def yaw_quat(yaw_rad: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation by ``yaw_rad`` [rad] about the world z axis."""
    half = 0.5 * float(yaw_rad)
    return (float(np.cos(half)), 0.0, 0.0, float(np.sin(half)))


def add_static_body(
    spec: mujoco.MjSpec, name: str, xy_m: Sequence[float], yaw_rad: float, *, z_m: float = FLOOR_Z_M
) -> mujoco.MjsBody:
    """Add a static world child body named ``name`` at ``(x, y, z_m)`` [m], yawed by ``yaw_rad``."""
    check.name("name", name)
    x, y = check.finite_vector("xy_m", xy_m, 2)
    yaw = check.finite_scalar("yaw_rad", yaw_rad)
    if spec.body(name) is not None:
        raise InvalidCellConfig("name", f"a body named {name!r} already exists in the spec")
    return spec.worldbody.add_body(name=name, pos=[x, y, float(z_m)], quat=list(yaw_quat(yaw)))


def add_scene_box(
    body: mujoco.MjsBody,
    part: str,
    center_m: Sequence[float],
    half_size_m: Sequence[float],
    rgba: Sequence[float],
    *,
    material: str = "",
    group: int = GROUP_SCENE,
) -> mujoco.MjsGeom:
    """Add a colliding scene box ``"<body>/<part>"`` centred at ``center_m`` in the body frame.

    Args:
        body: the asset's static body.
        part: part name, unique within the asset.
        center_m: (3,) box centre in the body frame [m].
        half_size_m: (3,) box half extents along the body axes [m], each > 0.
        rgba: (4,) colour, entries in [0, 1].
        material: optional material name (must exist in the spec).
        group: MuJoCo geom group (render visibility).
    """
    geom = body.add_geom(
        name=f"{body.name}/{part}",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=list(check.finite_vector("center_m", center_m, 3)),
        size=list(check.positive_vector("half_size_m", half_size_m, 3)),
        rgba=list(check.rgba("rgba", rgba)),
        contype=SCENE_CONTYPE,
        conaffinity=SCENE_CONAFFINITY,
        group=group,
    )
    if material:
        geom.material = material
    return geom
