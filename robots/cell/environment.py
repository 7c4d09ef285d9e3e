"""The cell's fixed surroundings: heights of the floor and the robot's table, the floor plane, lights.

World frame: z up, origin at the Panda base (``panda_link0``). The robot stands on its work table
whose top is at ``TABLE_TOP_Z_M = 0``; humans stand on the floor at ``FLOOR_Z_M = -0.80`` m.
"""

from __future__ import annotations

import mujoco

from robots.cell import _validation as check
from robots.collision_groups import GROUP_SCENE, SCENE_CONAFFINITY, SCENE_CONTYPE
from robots.human.floor import FLOOR_Z_M  # one source of truth for the floor height

__all__ = ["FLOOR_GEOM_NAME", "FLOOR_Z_M", "TABLE_TOP_Z_M", "add_floor", "add_lights"]

TABLE_TOP_Z_M = 0.0  # top of the robot's work table = the robot base plane [m]
FLOOR_GEOM_NAME = "floor"
_FLOOR_MATERIAL = "cell_floor"
_FLOOR_TEXTURE = "cell_floor_checker"


def add_floor(spec: mujoco.MjSpec, half_size_m: tuple[float, float] = (6.0, 6.0)) -> mujoco.MjsGeom:
    """Add the floor: a plane at ``z = FLOOR_Z_M`` with a checker texture, colliding as scene.

    Args:
        spec: the spec to add to.
        half_size_m: (2,) half extents of the rendered plane along world x and y [m] (collision
            with a MuJoCo plane is infinite regardless).
    """
    hx, hy = check.positive_vector("half_size_m", half_size_m, 2)
    spec.add_texture(
        name=_FLOOR_TEXTURE,
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.42, 0.42, 0.44],
        rgb2=[0.36, 0.36, 0.38],
        width=256,
        height=256,
    )
    material = spec.add_material(name=_FLOOR_MATERIAL, texrepeat=[2.0 * hx, 2.0 * hy], reflectance=0.0)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = _FLOOR_TEXTURE
    return spec.worldbody.add_geom(
        name=FLOOR_GEOM_NAME,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        pos=[0.0, 0.0, FLOOR_Z_M],
        size=[hx, hy, 0.05],
        material=_FLOOR_MATERIAL,
        rgba=[1.0, 1.0, 1.0, 1.0],
        contype=SCENE_CONTYPE,
        conaffinity=SCENE_CONAFFINITY,
        group=GROUP_SCENE,
    )


def add_lights(spec: mujoco.MjSpec) -> tuple[mujoco.MjsLight, ...]:
    """Add two shadowless directional ceiling lights and a dim headlight (cheap to render)."""
    spec.visual.headlight.ambient = [0.25, 0.25, 0.25]
    spec.visual.headlight.diffuse = [0.35, 0.35, 0.35]
    spec.visual.headlight.specular = [0.05, 0.05, 0.05]
    lights = []
    for name, pos, direction in (
        ("ceiling_key", [1.5, -1.5, 2.5], [-0.45, 0.45, -0.77]),
        ("ceiling_fill", [-1.5, 1.5, 2.5], [0.45, -0.45, -0.77]),
    ):
        lights.append(
            spec.worldbody.add_light(
                name=name,
                pos=pos,
                dir=direction,
                type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                castshadow=False,
                diffuse=[0.45, 0.45, 0.45],
                specular=[0.1, 0.1, 0.1],
            )
        )
    return tuple(lights)
