"""The loop's scene view: the empty cell's depth for a static camera (the background filter)."""

import mujoco
import numpy as np
import pytest

from control.scenario import load_scenario
from control.scenario.build import build_world
from control.scene_view import LoopSceneView
from robots.simulation import CellSimulator, MujocoRobot


@pytest.fixture(scope="module")
def shared_reach():
    """shared_reach's cell posed at its start: a static camera and one on the robot's hand."""
    world = build_world(load_scenario("shared_reach"))
    cell = world.cell
    data = cell.new_data(world.q_start_rad)
    motions = {n: m.keypoints for n, m in world.motions.items()}
    sim = CellSimulator(cell, data, MujocoRobot(cell, data), motions, world.contact_monitor, steps_per_tick=1)
    sim.pose_humans()
    mujoco.mj_kinematics(cell.model, data)
    return world, data, sim.human_keypoints()


def test_a_static_camera_gets_the_empty_cell_and_a_robot_camera_none(shared_reach):
    world, data, truth = shared_reach
    cell = world.cell
    static = LoopSceneView(cell, data, tuple(world.motions), None, "cam_front").at(0.0, truth, {})
    try:
        frame = static.render(320, 240)
        background = static.background_depth(frame)
        assert background.shape == (240, 320)
        person = np.isin(frame.segmentation, sorted(cell.human_geom_ids))
        robot = np.asarray(static.robot_pixels(frame))
        assert person.sum() > 200 and robot.sum() > 200
        # where the person or the arm stands, the empty cell is farther (or nothing: 0); elsewhere
        # it is the frame
        behind = background[person | robot]
        assert np.all((behind > frame.depth_m[person | robot]) | (behind == 0.0)) and behind.max() > 0
        rest = ~(person | robot)
        np.testing.assert_allclose(background[rest], frame.depth_m[rest], atol=1e-4)
        assert static.background_depth(frame) is background  # recorded once
    finally:
        static.close()
    hand = LoopSceneView(cell, data, tuple(world.motions), None, "cam_hand").at(0.0, truth, {})
    try:
        assert hand.background_depth(hand.render(320, 240)) is None
    finally:
        hand.close()
