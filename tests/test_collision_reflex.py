"""The arm's collision reflex: the simulated Panda stops and holds on a contact, the loop stops
with it and resumes from where the arm stands."""

from __future__ import annotations

import numpy as np
from loop_driver import warmed_up

from control.monitor import FaultCode
from robots.cell import CellSpec, build_cell
from robots.interface import JointSetpoint, RobotState
from robots.panda import HOME_Q_RAD
from robots.simulation import MujocoRobot


def test_reflex_holds_the_arm_where_it_stopped_and_clears_from_there():
    cell = build_cell(CellSpec())
    data = cell.new_data(HOME_Q_RAD)
    robot = MujocoRobot(cell, data)
    robot.send(JointSetpoint(0.1, HOME_Q_RAD + 0.1, np.zeros(7), np.zeros(7)))
    assert not robot.read_state().collision_reflex
    robot.trigger_reflex()
    state = robot.read_state()
    assert state.collision_reflex
    held = robot.servo_targets(np.array([0.05, 0.09]))
    np.testing.assert_allclose(held, np.broadcast_to(state.q_rad, (2, 7)))  # not the setpoint
    robot.clear_reflex()
    assert not robot.read_state().collision_reflex
    np.testing.assert_allclose(robot.servo_targets(np.array([0.2])), state.q_rad[None])  # at rest there


def test_loop_stops_with_the_reflex_and_commands_where_the_arm_stands(task):  # noqa: F811
    driver = warmed_up(task)
    q_stopped = driver.state.q_rad + 0.01
    reflex = RobotState(driver.now_s, q_stopped, np.zeros(7), collision_reflex=True)
    outs = driver.run(5, state=reflex)
    for out in outs:
        assert out.protective_stop and any(
            r.startswith(FaultCode.COLLISION_REFLEX.value) for r in out.reasons
        )
        np.testing.assert_allclose(out.setpoint.q_rad, q_stopped, atol=1e-12)
        assert np.all(out.setpoint.qd_radps == 0.0)
    # cleared: the stop releases after the hold and the task goes on from where the arm stood
    outs = driver.run(45)
    assert not outs[-1].protective_stop and np.max(np.abs(outs[-1].setpoint.qd_radps)) > 0.01
    assert np.max(np.abs(outs[0].setpoint.q_rad - q_stopped)) < 1e-3
