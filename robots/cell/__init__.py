"""The HRI work cell in MuJoCo: scene assets, cameras, RGB-D rendering, composition, contacts.

World frame: z up, origin at the Panda base (``panda_link0``); the robot's work table top is at
z = 0 (``TABLE_TOP_Z_M``), the floor at ``FLOOR_Z_M`` = -0.80 m. SI units throughout.

- ``build_cell(CellSpec) -> Cell``: the compiled model with its index bookkeeping;
- assets: ``OccluderSpec`` / ``add_occluder`` (table, shelf, workbench, tool_cabinet,
  glass_partition), ``add_work_table``, ``add_floor``, ``add_lights``;
- ``CameraSpec``, ``camera_intrinsics``, ``T_world_camera`` (OpenCV camera frame);
- ``RgbdRenderer`` -> ``RgbdFrame`` (RGB, depth [m] with 0 = invalid, geom-id segmentation);
- ``ContactMonitor``: distinct human-robot contacts with the robot's speed at the contact point.
"""

from robots.cell.cameras import (
    LOOK_ALONG_BODY_Z_QUAT,
    WORLD_MOUNT,
    CameraSpec,
    T_world_camera,
    add_camera,
    camera_id,
    camera_intrinsics,
    look_at_quat,
)
from robots.cell.cell import (
    DEFAULT_TIMESTEP_S,
    HUMAN_PARK_XY_M,
    HUMAN_PARK_Z_M,
    Cell,
    CellBuildError,
    CellSpec,
    GeomKind,
    GeomOwner,
    HumanSpec,
    build_cell,
)
from robots.cell.contacts import ContactEvent, ContactMonitor, SceneContactEvent
from robots.cell.environment import FLOOR_GEOM_NAME, FLOOR_Z_M, TABLE_TOP_Z_M, add_floor, add_lights
from robots.cell.errors import CellError, InvalidCellConfig
from robots.cell.furniture import (
    SHELF_SIZE_M,
    TABLE_SIZE_M,
    TOOL_CABINET_SIZE_M,
    WORK_TABLE_NAME,
    WORKBENCH_SIZE_M,
    add_shelf,
    add_table,
    add_tool_cabinet,
    add_work_table,
    add_workbench,
)
from robots.cell.glass import (
    GLASS_GEOM_GROUP,
    GLASS_MATERIAL_NAME,
    GLASS_PARTITION_SIZE_M,
    GLASS_RGBA,
    add_glass_partition,
    glass_geom_ids,
)
from robots.cell.occluders import OCCLUDER_KINDS, OccluderKind, OccluderSpec, add_occluder
from robots.cell.render import RendererUnavailable, RgbdFrame, RgbdRenderer, RobotGeometry
from robots.cell.visibility import KeypointVisibility

__all__ = [
    "DEFAULT_TIMESTEP_S",
    "FLOOR_GEOM_NAME",
    "FLOOR_Z_M",
    "GLASS_GEOM_GROUP",
    "GLASS_MATERIAL_NAME",
    "GLASS_PARTITION_SIZE_M",
    "GLASS_RGBA",
    "HUMAN_PARK_XY_M",
    "HUMAN_PARK_Z_M",
    "LOOK_ALONG_BODY_Z_QUAT",
    "OCCLUDER_KINDS",
    "SHELF_SIZE_M",
    "TABLE_SIZE_M",
    "TABLE_TOP_Z_M",
    "TOOL_CABINET_SIZE_M",
    "WORKBENCH_SIZE_M",
    "WORK_TABLE_NAME",
    "WORLD_MOUNT",
    "CameraSpec",
    "Cell",
    "CellBuildError",
    "CellError",
    "CellSpec",
    "ContactEvent",
    "ContactMonitor",
    "GeomKind",
    "GeomOwner",
    "HumanSpec",
    "InvalidCellConfig",
    "KeypointVisibility",
    "OccluderKind",
    "OccluderSpec",
    "RendererUnavailable",
    "RgbdFrame",
    "RgbdRenderer",
    "RobotGeometry",
    "SceneContactEvent",
    "T_world_camera",
    "add_camera",
    "add_floor",
    "add_glass_partition",
    "add_lights",
    "add_occluder",
    "add_shelf",
    "add_table",
    "add_tool_cabinet",
    "add_work_table",
    "add_workbench",
    "build_cell",
    "camera_id",
    "camera_intrinsics",
    "glass_geom_ids",
    "look_at_quat",
]
