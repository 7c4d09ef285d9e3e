"""ContactMonitor: one event per touch (not per step), robot speed at the contact point, scene hits."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from robots.cell import CellSpec, ContactMonitor, HumanSpec, build_cell
from robots.human.anthropometry import BodyDimensions
from robots.panda.limits import HOME_Q_RAD


@pytest.fixture(scope="module")
def cell():
    return build_cell(CellSpec(humans=(HumanSpec("alice", BodyDimensions.from_height(1.75)),)))


def _hand_position_at_joint1(cell, data, angle_rad: float) -> np.ndarray:
    """World position of panda_hand's origin after turning joint 1 from home by ``angle_rad``."""
    p = data.xpos[cell.model.body("panda_hand").id]
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]])


def _run(cell, data, monitor, seconds: float, ctrl_fn=None) -> None:
    for _ in range(round(seconds / cell.model.opt.timestep)):
        if ctrl_fn is not None:
            ctrl_fn(data)
        mujoco.mj_step(cell.model, data)
        monitor.update(data)


def test_robot_in_free_space_has_no_contacts(cell) -> None:
    data = cell.new_data()
    monitor = ContactMonitor(cell)
    _run(cell, data, monitor, 0.2)
    assert monitor.human_contact_count == 0 and monitor.scene_contact_count == 0
    assert monitor.events == () and not monitor.in_contact


def test_moving_link_hitting_a_human_capsule_is_one_contact_with_speed(cell) -> None:
    model, data = cell.model, cell.new_data()
    binding = cell.mannequins["alice"]
    part = [p.name for p in binding.layout.parts].index("right_hand")
    mocap = binding.mocap_ids[part]
    # Put the person's hand capsule (vertical) where the robot hand will be after joint 1 turns by 0.8 rad.
    data.mocap_pos[mocap] = _hand_position_at_joint1(cell, data, 0.8)
    data.mocap_quat[mocap] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mj_forward(model, data)
    assert data.ncon == 0  # no contact yet at home

    monitor = ContactMonitor(cell)
    a1 = int(cell.robot_actuator_ids[0])

    def sweep(d: mujoco.MjData) -> None:  # joint 1 towards 1.0 rad at 1 rad/s: into the person
        d.ctrl[a1] = HOME_Q_RAD[0] + min(1.0, 1.0 * d.time)

    _run(cell, data, monitor, 1.2, sweep)
    assert monitor.human_contact_count == 1, monitor.events
    (event,) = monitor.events
    assert (event.human, event.body_part) == ("alice", "right_hand")
    assert event.robot_link.startswith("panda_")
    assert event.robot_speed_mps > 0.05 and event.max_robot_speed_mps >= event.robot_speed_mps
    assert event.penetration_m >= 0.0 and event.max_penetration_m >= event.penetration_m
    assert event.end_s is None and monitor.in_contact  # still pressing
    assert np.linalg.norm(event.position_world_m - data.mocap_pos[mocap]) < 0.2

    # Separate (person steps away), then the robot comes back: a second, distinct contact.
    data.mocap_pos[mocap] += (0.0, 0.0, 10.0)
    _run(cell, data, monitor, 0.05)
    assert not monitor.in_contact and monitor.events[0].end_s is not None
    assert monitor.human_contact_count == 1
    data.mocap_pos[mocap] -= (0.0, 0.0, 10.0)
    _run(cell, data, monitor, 0.05)
    assert monitor.human_contact_count == 2


def test_point_speed_matches_the_body_jacobian(cell) -> None:
    data = cell.new_data()
    data.qvel[cell.robot_dof_adr] = np.linspace(0.3, -0.5, 7)
    mujoco.mj_forward(cell.model, data)
    body = cell.model.body("panda_link6").id
    point = data.xpos[body] + (0.05, -0.02, 0.07)
    jacp = np.zeros((3, cell.model.nv))
    mujoco.mj_jac(cell.model, data, jacp, None, point, body)
    expected = np.linalg.norm(jacp @ data.qvel)
    assert ContactMonitor(cell).point_speed_mps(data, body, point) == pytest.approx(expected, rel=1e-9)


def test_robot_hitting_the_table_counts_as_one_scene_contact(cell) -> None:
    data = cell.new_data()
    monitor = ContactMonitor(cell)
    a2 = int(cell.robot_actuator_ids[1])

    def dive(d: mujoco.MjData) -> None:  # shoulder forward: the hand goes down into the table top
        d.ctrl[a2] = HOME_Q_RAD[1] + min(1.7, 2.0 * d.time)

    _run(cell, data, monitor, 1.5, dive)
    assert monitor.human_contact_count == 0
    assert monitor.scene_contact_count >= 1
    assert all(e.scene_object == "work_table" for e in monitor.scene_events)
    assert all(data.warning[i].number == 0 for i in range(len(data.warning)))
