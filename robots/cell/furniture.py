"""Opaque furniture of the cell: tables, the robot's work table, a shelf, a workbench, a tool cabinet.

Each builder adds one static body (see ``robots.cell._geometry``) at a floor footprint centre
``xy_m`` [m] and yaw ``yaw_rad`` [rad] about world z, and returns it. ``size_m`` is the overall
``(length x, depth y, height z)`` [m] in the asset's local frame (x along the length, +y the back,
z up from the floor). Geometry is boxes only, with the scene collision bits: the robot collides with
furniture, the kinematic mannequin passes through it.

Default sizes are typical catalogue furniture (office table, boltless shelving, industrial
workbench with pegboard, drawer tool cabinet).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from robots.cell import _validation as check
from robots.cell._geometry import add_scene_box, add_static_body
from robots.cell.environment import FLOOR_Z_M, TABLE_TOP_Z_M
from robots.cell.errors import InvalidCellConfig

__all__ = [
    "SHELF_SIZE_M",
    "TABLE_SIZE_M",
    "TOOL_CABINET_SIZE_M",
    "WORKBENCH_SIZE_M",
    "WORK_TABLE_NAME",
    "WORK_TABLE_SIZE_XY_M",
    "WORK_TABLE_XY_M",
    "add_shelf",
    "add_table",
    "add_tool_cabinet",
    "add_work_table",
    "add_workbench",
]

TABLE_SIZE_M = (1.2, 0.8, 0.75)
SHELF_SIZE_M = (1.0, 0.4, 1.9)
WORKBENCH_SIZE_M = (1.6, 0.75, 0.9)  # height = worktop height; the pegboard rises above it
TOOL_CABINET_SIZE_M = (0.7, 0.5, 1.0)

WORK_TABLE_NAME = "work_table"
WORK_TABLE_SIZE_XY_M = (1.0, 0.8)  # length x, depth y of the robot's table [m]
WORK_TABLE_XY_M = (0.3, 0.0)  # its footprint centre: the robot base (origin) sits near its back edge

_WOOD = (0.62, 0.47, 0.30, 1.0)
_LAMINATE = (0.82, 0.82, 0.78, 1.0)
_STEEL = (0.45, 0.47, 0.50, 1.0)
_PEGBOARD = (0.72, 0.62, 0.45, 1.0)
_CABINET_RED = (0.68, 0.10, 0.08, 1.0)
_DRAWER = (0.78, 0.16, 0.12, 1.0)


def _size(size_m: Sequence[float]) -> tuple[float, float, float]:
    length, depth, height = check.positive_vector("size_m", size_m, 3)
    return length, depth, height


def add_table(
    spec: mujoco.MjSpec,
    name: str,
    xy_m: Sequence[float] = (0.0, 0.0),
    yaw_rad: float = 0.0,
    size_m: Sequence[float] = TABLE_SIZE_M,
    *,
    top_thickness_m: float = 0.04,
    leg_width_m: float = 0.05,
    rgba: Sequence[float] = _LAMINATE,
    leg_rgba: Sequence[float] = _STEEL,
) -> mujoco.MjsBody:
    """Add a four-legged table whose top surface is ``size_m[2]`` [m] above the floor."""
    length, depth, height = _size(size_m)
    rgba, leg_rgba = check.rgba("rgba", rgba), check.rgba("leg_rgba", leg_rgba)
    top = check.positive_scalar("top_thickness_m", top_thickness_m)
    leg = check.positive_scalar("leg_width_m", leg_width_m)
    if top >= height:
        raise InvalidCellConfig("top_thickness_m", f"must be < the table height {height} m, got {top}")
    if 2.0 * leg >= min(length, depth):
        raise InvalidCellConfig("leg_width_m", f"two legs ({2 * leg} m) must fit in {min(length, depth)} m")
    body = add_static_body(spec, name, xy_m, yaw_rad)
    add_scene_box(body, "top", (0.0, 0.0, height - 0.5 * top), (0.5 * length, 0.5 * depth, 0.5 * top), rgba)
    leg_h = height - top
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        center = (sx * (0.5 * length - 0.5 * leg), sy * (0.5 * depth - 0.5 * leg), 0.5 * leg_h)
        add_scene_box(body, f"leg{i}", center, (0.5 * leg, 0.5 * leg, 0.5 * leg_h), leg_rgba)
    return body


def add_work_table(
    spec: mujoco.MjSpec,
    name: str = WORK_TABLE_NAME,
    xy_m: Sequence[float] = WORK_TABLE_XY_M,
    yaw_rad: float = 0.0,
    size_xy_m: Sequence[float] = WORK_TABLE_SIZE_XY_M,
    *,
    rgba: Sequence[float] = _LAMINATE,
) -> mujoco.MjsBody:
    """Add the robot's work table: top at ``TABLE_TOP_Z_M`` (z = 0), standing on the floor.

    The robot base (world origin) must lie on the table top, at least 0.1 m inside its edge.
    """
    length, depth = check.positive_vector("size_xy_m", size_xy_m, 2)
    x, y = check.finite_vector("xy_m", xy_m, 2)
    yaw = check.finite_scalar("yaw_rad", yaw_rad)
    # The origin expressed in the table frame must be on the top, 0.1 m inside its edge.
    c, s = np.cos(yaw), np.sin(yaw)
    lx, ly = -c * x - s * y, s * x - c * y
    if abs(lx) > 0.5 * length - 0.1 or abs(ly) > 0.5 * depth - 0.1:
        raise InvalidCellConfig(
            "xy_m",
            f"the robot base (origin) must stand on the table top, 0.1 m inside its edge; got {(x, y)}",
        )
    body = add_table(spec, name, (x, y), yaw, (length, depth, TABLE_TOP_Z_M - FLOOR_Z_M), rgba=rgba)
    return body


def add_shelf(
    spec: mujoco.MjSpec,
    name: str,
    xy_m: Sequence[float] = (0.0, 0.0),
    yaw_rad: float = 0.0,
    size_m: Sequence[float] = SHELF_SIZE_M,
    *,
    n_boards: int = 5,
    board_thickness_m: float = 0.025,
    upright_thickness_m: float = 0.03,
    rgba: Sequence[float] = _WOOD,
) -> mujoco.MjsBody:
    """Add an open shelf: two full-height side uprights and ``n_boards`` boards, bottom to top.

    Open at the front and back: a person behind it is hidden by the boards and seen between them.
    """
    length, depth, height = _size(size_m)
    rgba = check.rgba("rgba", rgba)
    n = check.positive_int("n_boards", n_boards)
    if n < 2:
        raise InvalidCellConfig("n_boards", f"must be >= 2 (bottom and top board), got {n}")
    board = check.positive_scalar("board_thickness_m", board_thickness_m)
    upright = check.positive_scalar("upright_thickness_m", upright_thickness_m)
    if 2.0 * upright >= length:
        raise InvalidCellConfig("upright_thickness_m", f"two uprights must fit in the length {length} m")
    if n * board >= height:
        raise InvalidCellConfig("n_boards", f"{n} boards of {board} m do not fit in the height {height} m")
    body = add_static_body(spec, name, xy_m, yaw_rad)
    for i, sx in enumerate((1.0, -1.0)):
        center = (sx * (0.5 * length - 0.5 * upright), 0.0, 0.5 * height)
        add_scene_box(body, f"upright{i}", center, (0.5 * upright, 0.5 * depth, 0.5 * height), rgba)
    inner = 0.5 * length - upright
    pitch = (height - board) / (n - 1)
    for i in range(n):
        center = (0.0, 0.0, 0.5 * board + i * pitch)
        add_scene_box(body, f"board{i}", center, (inner, 0.5 * depth, 0.5 * board), rgba)
    return body


def add_workbench(
    spec: mujoco.MjSpec,
    name: str,
    xy_m: Sequence[float] = (0.0, 0.0),
    yaw_rad: float = 0.0,
    size_m: Sequence[float] = WORKBENCH_SIZE_M,
    *,
    pegboard_height_m: float = 0.7,
    rgba: Sequence[float] = _WOOD,
    frame_rgba: Sequence[float] = _STEEL,
) -> mujoco.MjsBody:
    """Add a workbench: thick worktop at ``size_m[2]`` [m], steel legs, a low shelf, a back pegboard.

    The pegboard stands on the back edge (+y) and rises ``pegboard_height_m`` above the worktop,
    hiding the upper body of a person behind the bench.
    """
    length, depth, height = _size(size_m)
    rgba, frame_rgba = check.rgba("rgba", rgba), check.rgba("frame_rgba", frame_rgba)
    peg_h = check.positive_scalar("pegboard_height_m", pegboard_height_m)
    top, leg, shelf, peg_t = 0.05, 0.06, 0.025, 0.02
    if height <= 0.3:
        raise InvalidCellConfig("size_m", f"the worktop height must be > 0.3 m, got {height}")
    if 2.0 * leg >= min(length, depth):
        raise InvalidCellConfig("size_m", f"length and depth must exceed {2 * leg} m, got {length, depth}")
    body = add_static_body(spec, name, xy_m, yaw_rad)
    add_scene_box(body, "top", (0.0, 0.0, height - 0.5 * top), (0.5 * length, 0.5 * depth, 0.5 * top), rgba)
    leg_h = height - top
    for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        center = (sx * (0.5 * length - 0.5 * leg), sy * (0.5 * depth - 0.5 * leg), 0.5 * leg_h)
        add_scene_box(body, f"leg{i}", center, (0.5 * leg, 0.5 * leg, 0.5 * leg_h), frame_rgba)
    shelf_half = (0.5 * length - leg, 0.5 * depth - leg, 0.5 * shelf)
    add_scene_box(body, "lower_shelf", (0.0, 0.0, 0.15), shelf_half, rgba)
    peg_center = (0.0, 0.5 * depth - 0.5 * peg_t, height + 0.5 * peg_h)
    add_scene_box(body, "pegboard", peg_center, (0.5 * length, 0.5 * peg_t, 0.5 * peg_h), _PEGBOARD)
    return body


def add_tool_cabinet(
    spec: mujoco.MjSpec,
    name: str,
    xy_m: Sequence[float] = (0.0, 0.0),
    yaw_rad: float = 0.0,
    size_m: Sequence[float] = TOOL_CABINET_SIZE_M,
    *,
    n_drawers: int = 5,
    rgba: Sequence[float] = _CABINET_RED,
    drawer_rgba: Sequence[float] = _DRAWER,
) -> mujoco.MjsBody:
    """Add a closed drawer cabinet: a solid carcass with ``n_drawers`` fronts on its front (-y) face."""
    length, depth, height = _size(size_m)
    rgba, drawer_rgba = check.rgba("rgba", rgba), check.rgba("drawer_rgba", drawer_rgba)
    n = check.positive_int("n_drawers", n_drawers)
    plinth, gap, front_t = 0.06, 0.012, 0.015
    if height <= plinth + n * 3 * gap:
        raise InvalidCellConfig("n_drawers", f"{n} drawers do not fit in the height {height} m")
    body = add_static_body(spec, name, xy_m, yaw_rad)
    add_scene_box(body, "carcass", (0.0, 0.0, 0.5 * height), (0.5 * length, 0.5 * depth, 0.5 * height), rgba)
    pitch = (height - plinth) / n
    for i in range(n):
        center = (0.0, -0.5 * depth - 0.5 * front_t, plinth + (i + 0.5) * pitch)
        half = (0.5 * length - gap, 0.5 * front_t, 0.5 * pitch - gap)
        add_scene_box(body, f"drawer{i}", center, half, drawer_rgba)
    return body
