"""Occluder specs: which furniture stands where, validated once, built through a lookup table.

``OccluderSpec(kind, xy_m, yaw_rad, size_m=None, name=None)``: ``kind`` is one of
``OCCLUDER_KINDS`` (table, shelf, workbench, tool_cabinet, glass_partition); ``size_m=None`` takes
the kind's default size. Frames and sizes as in ``robots.cell.furniture``: footprint centre on the
floor in the world [m], yaw about world z [rad], ``(length, depth, height)`` [m].
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType
from typing import Literal, NamedTuple

import mujoco

from robots.cell._validation import Name
from robots.cell.errors import InvalidCellConfig
from robots.cell.furniture import (
    SHELF_SIZE_M,
    TABLE_SIZE_M,
    TOOL_CABINET_SIZE_M,
    WORKBENCH_SIZE_M,
    add_shelf,
    add_table,
    add_tool_cabinet,
    add_workbench,
)
from robots.cell.glass import GLASS_PARTITION_SIZE_M, add_glass_partition
from robots.config_model import FiniteFloat, PositiveFloat, config_model, named_field, vector

__all__ = ["OCCLUDER_KINDS", "OccluderKind", "OccluderSpec", "add_occluder"]


class OccluderKind(NamedTuple):
    """How to build one kind of occluder: ``build(spec, name, xy_m, yaw_rad, size_m) -> body``."""

    build: Callable[[mujoco.MjSpec, str, Sequence[float], float, Sequence[float]], mujoco.MjsBody]
    default_size_m: tuple[float, float, float]


OCCLUDER_KINDS: Mapping[str, OccluderKind] = MappingProxyType(
    {
        "table": OccluderKind(add_table, TABLE_SIZE_M),
        "shelf": OccluderKind(add_shelf, SHELF_SIZE_M),
        "workbench": OccluderKind(add_workbench, WORKBENCH_SIZE_M),
        "tool_cabinet": OccluderKind(add_tool_cabinet, TOOL_CABINET_SIZE_M),
        "glass_partition": OccluderKind(add_glass_partition, GLASS_PARTITION_SIZE_M),
    }
)
_config = config_model(named_field(InvalidCellConfig))
KindName = Literal[tuple(OCCLUDER_KINDS)]  # OccluderSpec.kind
FootprintXY = vector(2)  # [m]
Size3 = vector(3, PositiveFloat)  # [m]


@_config
class OccluderSpec:
    """One piece of furniture in the cell.

    Attributes:
        kind: one of ``OCCLUDER_KINDS``.
        xy_m: (2,) footprint centre in the world frame [m] (the asset stands on the floor).
        yaw_rad: rotation about world z [rad].
        size_m: (3,) ``(length, depth, height)`` [m], or ``None`` for the kind's default.
        name: body name in the model, or ``None`` to let ``build_cell`` name it ``"<kind>_<i>"``.
    """

    kind: KindName
    xy_m: FootprintXY
    yaw_rad: FiniteFloat = 0.0
    size_m: Size3 | None = None
    name: Name | None = None

    @property
    def resolved_size_m(self) -> tuple[float, float, float]:
        """``size_m``, or the kind's default size when it is ``None`` [m]."""
        if self.size_m is None:
            return OCCLUDER_KINDS[self.kind].default_size_m
        return self.size_m


def add_occluder(spec: mujoco.MjSpec, occluder: OccluderSpec, name: str | None = None) -> mujoco.MjsBody:
    """Add ``occluder`` to ``spec`` as a static body named ``name`` (default ``occluder.name``)."""
    body_name = name or occluder.name
    if body_name is None:
        raise InvalidCellConfig("OccluderSpec.name", "no name given: pass `name` or set OccluderSpec.name")
    kind = OCCLUDER_KINDS[occluder.kind]
    return kind.build(spec, body_name, occluder.xy_m, occluder.yaw_rad, occluder.resolved_size_m)
