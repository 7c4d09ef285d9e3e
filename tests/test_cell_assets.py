"""Scene assets and occluder specs: every kind compiles, geometry is where it says, bad input raises."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robots.cell import (
    FLOOR_Z_M,
    GLASS_GEOM_GROUP,
    OCCLUDER_KINDS,
    InvalidCellConfig,
    OccluderSpec,
    add_floor,
    add_lights,
    add_occluder,
    add_work_table,
    glass_geom_ids,
)
from robots.collision_groups import SCENE_CONAFFINITY, SCENE_CONTYPE


def _geom_top_z(model: mujoco.MjModel, data: mujoco.MjData, prefix: str) -> float:
    """Highest point of the box geoms whose names start with ``prefix`` (world z) [m]."""
    tops = []
    for g in range(model.ngeom):
        if model.geom(g).name.startswith(prefix):
            R = data.geom_xmat[g].reshape(3, 3)
            tops.append(data.geom_xpos[g][2] + np.abs(R[2]) @ model.geom_size[g])
    return max(tops)


@pytest.mark.parametrize("kind", sorted(OCCLUDER_KINDS))
def test_every_occluder_kind_compiles_on_the_floor_with_scene_bits(kind: str) -> None:
    spec = mujoco.MjSpec()
    add_floor(spec)
    add_lights(spec)
    occ = OccluderSpec(kind, (1.0, -0.5), 0.7)
    add_occluder(spec, occ, "thing")
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geoms = [g for g in range(model.ngeom) if model.geom(g).name.startswith("thing/")]
    assert geoms
    assert all(model.geom_contype[g] == SCENE_CONTYPE for g in geoms)
    assert all(model.geom_conaffinity[g] == SCENE_CONAFFINITY for g in geoms)
    assert all(model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX for g in geoms)
    # Stands on the floor; as tall as its size says (the workbench's pegboard rises above the top).
    bottoms = [
        data.geom_xpos[g][2] - np.abs(data.geom_xmat[g].reshape(3, 3)[2]) @ model.geom_size[g] for g in geoms
    ]
    assert min(bottoms) == pytest.approx(FLOOR_Z_M, abs=1e-9)
    height = occ.resolved_size_m[2] + (0.7 if kind == "workbench" else 0.0)
    assert _geom_top_z(model, data, "thing/") == pytest.approx(FLOOR_Z_M + height, abs=1e-9)
    glass = glass_geom_ids(model)
    if kind == "glass_partition":
        assert len(glass) == 1 and model.geom_rgba[glass[0], 3] == pytest.approx(0.2)
        assert model.geom_group[glass[0]] == GLASS_GEOM_GROUP
        assert model.geom_contype[glass[0]] == SCENE_CONTYPE
    else:
        assert len(glass) == 0


def test_work_table_top_is_at_z0_and_holds_the_robot_base() -> None:
    spec = mujoco.MjSpec()
    add_work_table(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert _geom_top_z(model, data, "work_table/") == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(InvalidCellConfig, match="xy_m"):
        add_work_table(mujoco.MjSpec(), xy_m=(2.0, 0.0))


def test_unknown_kind_lists_the_valid_kinds() -> None:
    with pytest.raises(InvalidCellConfig, match="OccluderSpec.kind") as info:
        OccluderSpec("sofa", (0.0, 0.0))
    for kind in OCCLUDER_KINDS:
        assert kind in str(info.value)
    assert info.value.field == "OccluderSpec.kind"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"xy_m": (0.0,)}, "OccluderSpec.xy_m"),
        ({"xy_m": (0.0, np.nan)}, "OccluderSpec.xy_m"),
        ({"yaw_rad": np.inf}, "OccluderSpec.yaw_rad"),
        ({"yaw_rad": "north"}, "OccluderSpec.yaw_rad"),
        ({"size_m": (1.0, -0.4, 1.9)}, "OccluderSpec.size_m"),
        ({"size_m": (1.0, 0.4)}, "OccluderSpec.size_m"),
        ({"name": "has space"}, "OccluderSpec.name"),
    ],
)
def test_invalid_occluder_fields_raise_value_error_naming_the_field(kwargs: dict, field: str) -> None:
    args = {"kind": "shelf", "xy_m": (1.0, 1.0), **kwargs}
    with pytest.raises(ValueError, match=field):
        OccluderSpec(**args)


def test_asset_sizes_that_do_not_fit_are_rejected_before_the_spec_changes() -> None:
    spec = mujoco.MjSpec()
    with pytest.raises(InvalidCellConfig, match="n_boards"):
        add_occluder(spec, OccluderSpec("shelf", (0.0, 0.0), size_m=(1.0, 0.4, 0.05)), "s")
    assert spec.body("s") is None
