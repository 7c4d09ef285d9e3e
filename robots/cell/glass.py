"""Glass partitions: transparent to RGB, invalid to depth, solid to the robot.

A depth sensor (active stereo or time of flight) returns nothing valid on clear glass, so the
renderer sets depth to 0 (invalid) wherever the first surface along a pixel's ray is glass, while
RGB shows what is behind it. Glass geoms are marked twice so that every consumer can find them:

- they use the material ``GLASS_MATERIAL_NAME`` (``glass_geom_ids(model)`` looks them up), and
- they sit in geom group ``GLASS_GEOM_GROUP`` (4), which no other geom uses, so a renderer can
  draw the scene with or without them. MuJoCo's default ``MjvOption`` hides group 4: enable it to
  see glass (``RgbdRenderer`` does).

The pane collides like every scene geom (``SCENE_CONTYPE``/``SCENE_CONAFFINITY``): the robot cannot
pass through glass; the kinematic mannequin can.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from robots.cell import _validation as check
from robots.cell._geometry import add_scene_box, add_static_body
from robots.cell.errors import InvalidCellConfig

__all__ = [
    "GLASS_GEOM_GROUP",
    "GLASS_MATERIAL_NAME",
    "GLASS_PARTITION_SIZE_M",
    "GLASS_RGBA",
    "add_glass_partition",
    "glass_geom_ids",
]

GLASS_MATERIAL_NAME = "cell_glass"
GLASS_GEOM_GROUP = 4
GLASS_RGBA = (0.70, 0.85, 0.95, 0.2)
GLASS_PARTITION_SIZE_M = (1.2, 0.02, 1.9)  # length x, pane thickness y, height z [m]
_FRAME_RGBA = (0.70, 0.71, 0.73, 1.0)  # anodised aluminium


def _ensure_glass_material(spec: mujoco.MjSpec) -> str:
    if spec.material(GLASS_MATERIAL_NAME) is None:
        spec.add_material(
            name=GLASS_MATERIAL_NAME, rgba=list(GLASS_RGBA), specular=0.8, shininess=0.9, reflectance=0.0
        )
    return GLASS_MATERIAL_NAME


def add_glass_partition(
    spec: mujoco.MjSpec,
    name: str,
    xy_m: Sequence[float] = (0.0, 0.0),
    yaw_rad: float = 0.0,
    size_m: Sequence[float] = GLASS_PARTITION_SIZE_M,
    *,
    frame_rgba: Sequence[float] = _FRAME_RGBA,
) -> mujoco.MjsBody:
    """Add a framed glass partition standing on the floor.

    Args:
        spec: the spec to add to.
        name: body name; geoms are ``"<name>/pane"``, ``"<name>/post0"``, ...
        xy_m: (2,) footprint centre in the world [m].
        yaw_rad: rotation about world z [rad]; the pane spans the local x axis.
        size_m: (3,) overall length, pane thickness and height [m].
        frame_rgba: colour of the opaque posts and rails.

    Returns:
        The partition's static body. The pane is ``GLASS_RGBA`` (alpha 0.2), material
        ``GLASS_MATERIAL_NAME``, group ``GLASS_GEOM_GROUP``; posts and rails are ordinary scene geoms.
    """
    length, thickness, height = check.positive_vector("size_m", size_m, 3)
    frame = check.rgba("frame_rgba", frame_rgba)
    post, bottom_rail, top_rail = 0.05, 0.08, 0.04
    if length <= 2.0 * post + 0.1:
        raise InvalidCellConfig("size_m", f"length must exceed {2 * post + 0.1} m, got {length}")
    if height <= bottom_rail + top_rail + 0.1:
        raise InvalidCellConfig(
            "size_m", f"height must exceed {bottom_rail + top_rail + 0.1} m, got {height}"
        )
    material = _ensure_glass_material(spec)
    body = add_static_body(spec, name, xy_m, yaw_rad)
    frame_half_y = 0.5 * max(thickness, 0.04)
    for i, sx in enumerate((1.0, -1.0)):
        center = (sx * (0.5 * length - 0.5 * post), 0.0, 0.5 * height)
        add_scene_box(body, f"post{i}", center, (0.5 * post, frame_half_y, 0.5 * height), frame)
    inner = 0.5 * length - post
    add_scene_box(
        body, "bottom_rail", (0.0, 0.0, 0.5 * bottom_rail), (inner, frame_half_y, 0.5 * bottom_rail), frame
    )
    add_scene_box(
        body, "top_rail", (0.0, 0.0, height - 0.5 * top_rail), (inner, frame_half_y, 0.5 * top_rail), frame
    )
    pane_h = height - bottom_rail - top_rail
    add_scene_box(
        body,
        "pane",
        (0.0, 0.0, bottom_rail + 0.5 * pane_h),
        (inner, 0.5 * thickness, 0.5 * pane_h),
        GLASS_RGBA,
        material=material,
        group=GLASS_GEOM_GROUP,
    )
    return body


def glass_geom_ids(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the glass geoms of a compiled model (those using ``GLASS_MATERIAL_NAME``), sorted."""
    mat_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_MATERIAL, GLASS_MATERIAL_NAME)
    if mat_id < 0:
        return np.zeros(0, dtype=np.int64)
    return np.flatnonzero(model.geom_matid == mat_id).astype(np.int64)
