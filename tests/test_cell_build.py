"""The full cell compiles, is indexed right, and steps 1 s of random commands without a MuJoCo warning."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robots.cell import (
    LOOK_ALONG_BODY_Z_QUAT,
    OCCLUDER_KINDS,
    CameraSpec,
    CellSpec,
    GeomKind,
    HumanSpec,
    InvalidCellConfig,
    OccluderSpec,
    build_cell,
)
from robots.human.anthropometry import BodyDimensions
from robots.panda.description import ARM_JOINT_NAMES
from robots.panda.limits import HOME_Q_RAD, PANDA_LIMITS


def full_cell_spec() -> CellSpec:
    """Every occluder kind around the robot, two people, a world camera and a wrist camera."""
    occluders = tuple(
        OccluderSpec(kind, (1.6 * np.cos(a), 1.6 * np.sin(a)), a + np.pi / 2)
        for kind, a in zip(sorted(OCCLUDER_KINDS), np.linspace(0.6, 5.6, len(OCCLUDER_KINDS)), strict=True)
    )
    return CellSpec(
        occluders=occluders,
        humans=(
            ("alice", BodyDimensions.from_height(1.75), (0.2, 0.4, 0.8, 1.0)),
            HumanSpec("bob", BodyDimensions.from_height(1.62)),
        ),
        cameras=(
            CameraSpec("front", position_m=(2.4, -0.6, 1.0), look_at_m=(0.3, 0.0, 0.0)),
            CameraSpec(
                "wrist", mount="panda_hand", position_m=(0.05, 0.0, 0.04), quat_wxyz=LOOK_ALONG_BODY_Z_QUAT
            ),
        ),
    )


@pytest.fixture(scope="module")
def cell():
    return build_cell(full_cell_spec())


def test_full_cell_is_indexed(cell) -> None:
    model = cell.model
    assert model.opt.timestep == pytest.approx(1.0 / 1200.0)
    for i, name in enumerate(ARM_JOINT_NAMES):
        joint = model.joint(name)
        assert cell.robot_qpos_adr[i] == model.jnt_qposadr[joint.id]
        assert cell.robot_dof_adr[i] == model.jnt_dofadr[joint.id]
        assert model.actuator(int(cell.robot_actuator_ids[i])).name == name
    assert set(cell.mannequins) == {"alice", "bob"}
    assert cell.camera_names == ("front", "wrist")
    assert model.body(model.cam_bodyid[model.camera("wrist").id]).name == "panda_hand"
    assert model.body("panda_link0").id in cell.robot_body_ids
    assert not cell.robot_geom_ids & cell.human_geom_ids
    assert not cell.robot_geom_ids & cell.scene_geom_ids
    assert cell.glass_geom_ids <= cell.scene_geom_ids and len(cell.glass_geom_ids) == 1
    for g in cell.robot_geom_ids:
        assert cell.geom_owner[g].name == model.body(model.geom_bodyid[g]).name
    hand = model.geom("panda_hand_capsule").id
    assert cell.geom_kind[hand] == GeomKind.ROBOT and cell.geom_owner[hand].name == "panda_hand"
    binding = cell.mannequins["bob"]
    for part, g in zip(binding.layout.parts, binding.geom_ids, strict=True):
        assert cell.geom_owner[g] == (GeomKind.HUMAN, "bob", part.name)
    assert len(cell.human_geom_ids) == 2 * len(binding.geom_ids)


def test_new_data_starts_at_home_or_at_q_without_contacts(cell) -> None:
    data = cell.new_data()
    np.testing.assert_allclose(cell.robot_q(data), HOME_Q_RAD)
    assert data.ncon == 0  # parked people and the robot touch nothing
    q = HOME_Q_RAD + 0.1
    data = cell.new_data(q)
    np.testing.assert_allclose(cell.robot_q(data), q)
    np.testing.assert_allclose(data.ctrl[cell.robot_actuator_ids], q)
    with pytest.raises(InvalidCellConfig, match="q_rad"):
        cell.new_data(np.zeros(6))
    with pytest.raises(InvalidCellConfig, match="q_rad"):
        cell.new_data(PANDA_LIMITS.q_max_rad + 0.1)


def test_full_cell_steps_one_second_of_random_commands_without_warnings(cell) -> None:
    rng = np.random.default_rng(7)
    model = cell.model
    data = cell.new_data()
    lo, hi = PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad
    n_steps = round(1.0 / model.opt.timestep)
    for k in range(n_steps):
        if k % 120 == 0:  # a new random target every 0.1 s, within 0.6 rad of home
            target = np.clip(HOME_Q_RAD + rng.uniform(-0.6, 0.6, 7), lo, hi)
            data.ctrl[cell.robot_actuator_ids] = target
        mujoco.mj_step(model, data)
    assert all(data.warning[i].number == 0 for i in range(len(data.warning))), [
        (mujoco.mjtWarning(i).name, data.warning[i].number) for i in range(len(data.warning))
    ]
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert np.linalg.norm(cell.robot_q(data) - HOME_Q_RAD) > 0.05  # it moved


def test_cell_spec_rejects_bad_fields() -> None:
    dims = BodyDimensions.from_height(1.7)
    with pytest.raises(ValueError, match="CellSpec.timestep_s"):
        CellSpec(timestep_s=0.0)
    with pytest.raises(ValueError, match=r"CellSpec.humans\[1\].name"):
        CellSpec(humans=(("a", dims, (1, 0, 0, 1)), ("a", dims, (0, 1, 0, 1))))
    with pytest.raises(ValueError, match=r"CellSpec.occluders\[0\].name"):
        CellSpec(occluders=(OccluderSpec("shelf", (2.0, 0.0), name="panda_hand"),))
    with pytest.raises(ValueError, match=r"CellSpec.cameras\[0\].mount"):
        CellSpec(cameras=(CameraSpec("c", mount="table_leg", position_m=(0.0, 0.0, 0.0)),))
    with pytest.raises(ValueError, match="HumanSpec.rgba"):
        CellSpec(humans=(("a", dims, (2.0, 0.0, 0.0, 1.0)),))
    with pytest.raises(ValueError, match="HumanSpec.dims"):
        HumanSpec("a", 1.75)
