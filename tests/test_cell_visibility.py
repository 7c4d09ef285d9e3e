"""KeypointVisibility: furniture and other people hide joints, glass and the own body do not,
the field of view is the camera's, and the rays agree with a rendered segmentation."""

from __future__ import annotations

import os

import mujoco
import numpy as np
import pytest

from robots.cell import (
    FLOOR_Z_M,
    CameraSpec,
    CellSpec,
    GeomKind,
    HumanSpec,
    InvalidCellConfig,
    OccluderSpec,
    RendererUnavailable,
    RgbdRenderer,
    build_cell,
)
from robots.cell.visibility import KeypointVisibility
from robots.human import BodyDimensions
from robots.human.keypoints import Keypoint
from robots.human.motion import HumanStart, MotionSequence

os.environ.setdefault("MUJOCO_GL", "egl")

W, H = 320, 240
DIMS = BodyDimensions.from_height(1.75)
RAY_GROUPS_WITH_OWN_BODY = np.array([1, 1, 1, 0, 1, 0], dtype=np.uint8)  # scene, humans, robot, glass


def standing(x: float, y: float, heading_rad: float) -> np.ndarray:
    """(17, 3) keypoints [m] of a person standing at (x, y) facing ``heading_rad``."""
    motion = MotionSequence(DIMS, HumanStart((x, y), heading_rad), (), seed=0)
    return motion.keypoints(np.array([0.0]))[0]


@pytest.fixture(scope="module")
def cell():
    # front: a shelf's side upright (0.4 m x 1.9 m) stands face-on between the camera and alice;
    # glass_cam: a glass partition between the camera and bob; side: carol seen side-on, nothing
    # between; overview: looks at the robot.
    return build_cell(
        CellSpec(
            occluders=(
                OccluderSpec("shelf", (2.0, 0.0), name="shelf"),
                OccluderSpec("glass_partition", (2.0, 2.5), np.pi / 2, name="glass"),
            ),
            humans=(HumanSpec("alice", DIMS), HumanSpec("bob", DIMS), HumanSpec("carol", DIMS)),
            cameras=(
                CameraSpec(
                    "front",
                    position_m=(0.5, 0.0, 1.2),
                    look_at_m=(2.9, 0.0, FLOOR_Z_M + 1.0),
                    width_px=W,
                    height_px=H,
                ),
                CameraSpec(
                    "glass_cam",
                    position_m=(0.5, 2.5, 0.6),
                    look_at_m=(2.7, 2.5, FLOOR_Z_M + 1.0),
                    width_px=W,
                    height_px=H,
                ),
                CameraSpec(
                    "side",
                    position_m=(0.5, -2.5, 0.3),
                    look_at_m=(2.6, -2.5, FLOOR_Z_M + 1.0),
                    width_px=W,
                    height_px=H,
                ),
                CameraSpec(
                    "overview", position_m=(1.5, 1.5, 1.0), look_at_m=(0.0, 0.0, 0.3), width_px=W, height_px=H
                ),
            ),
        )  # fmt: skip
    )


def posed(cell, **people: np.ndarray) -> mujoco.MjData:
    """A fresh state with each named person posed at its keypoints, kinematics current."""
    data = cell.new_data()
    for name, keypoints in people.items():
        binding = cell.mannequins[name]
        binding.apply(data, *binding.part_poses(keypoints))
    mujoco.mj_forward(cell.model, data)
    return data


def first_hit(cell, data, camera: str, point: np.ndarray) -> str:
    """Name of the first geom on the ray from ``camera`` to ``point``, own body and glass included."""
    origin = data.cam_xpos[cell.model.camera(camera).id]
    direction = (point - origin) / np.linalg.norm(point - origin)
    geom = np.zeros(1, dtype=np.int32)
    mujoco.mj_ray(cell.model, data, origin, direction, RAY_GROUPS_WITH_OWN_BODY, 1, -1, geom)
    return cell.model.geom(int(geom[0])).name if geom[0] >= 0 else ""


def test_shelf_hides_then_moved_away_reveals(cell):
    alice = standing(2.9, 0.0, np.pi)
    data = posed(cell, alice=alice)
    vis = KeypointVisibility(cell, "front")
    assert vis.in_view(data, alice).all()  # in the image: only the shelf hides her
    assert not vis.visible(data, alice, "alice").any()
    owners = {cell.geom_owner[int(g)].name for g in vis.occluder_ids(data, alice, "alice")}
    assert owners == {"shelf"}

    shelf = cell.model.body("shelf").id
    saved = cell.model.body_pos[shelf].copy()
    try:
        cell.model.body_pos[shelf] += (0.0, 3.0, 0.0)  # the shelf moves out of the line of sight
        mujoco.mj_forward(cell.model, data)
        assert vis.visible(data, alice, "alice").all()
        assert (vis.occluder_ids(data, alice, "alice") == -1).all()
    finally:
        cell.model.body_pos[shelf] = saved


def test_partial_occlusion_counts_joints(cell):
    alice = standing(2.9, 0.5, np.pi)  # half out from behind the upright
    data = posed(cell, alice=alice)
    vis = KeypointVisibility(cell, "front")
    visible = vis.visible(data, alice, "alice")
    assert 0 < visible.sum() < 17
    assert vis.visibility_fraction(data, alice, "alice") == pytest.approx(visible.mean())


def test_glass_does_not_hide(cell):
    bob = standing(2.7, 2.5, np.pi)
    data = posed(cell, bob=bob)
    vis = KeypointVisibility(cell, "glass_cam")
    assert all(first_hit(cell, data, "glass_cam", p) == "glass/pane" for p in bob)  # glass is in the way
    assert vis.visible(data, bob, "bob").all()


def test_outside_the_field_of_view(cell):
    alice = standing(2.9, 0.0, np.pi)
    data = posed(cell)
    vis = KeypointVisibility(cell, "front")
    assert not vis.visible(data, alice + (0.0, 10.0, 0.0), "alice").any()  # far to the side
    assert not vis.visible(data, alice - (5.0, 0.0, 0.0), "alice").any()  # behind the camera
    # the image border: pixel edges at u = -0.5 and W - 0.5 (camera_intrinsics' convention)
    T = np.eye(4)
    T[:3, :3] = data.cam_xmat[cell.model.camera("front").id].reshape(3, 3) @ np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = data.cam_xpos[cell.model.camera("front").id]
    f = 0.5 * H / np.tan(np.deg2rad(58.0) / 2)
    u = np.array([-0.6, -0.4, W - 0.6, W - 0.4]) - 0.5 * (W - 1)
    points_cv = np.column_stack([u / f * 2.0, np.zeros(4), np.full(4, 2.0)])  # 2 m deep, on the centre row
    points_world = points_cv @ T[:3, :3].T + T[:3, 3]
    np.testing.assert_array_equal(vis.in_view(data, points_world), [False, True, True, False])
    nan = alice.copy()
    nan[Keypoint.NOSE] = np.nan
    assert not vis.in_view(data, nan)[Keypoint.NOSE]


def test_own_body_does_not_hide_the_far_wrist(cell):
    carol = standing(2.6, -2.5, np.pi / 2)  # side-on to the camera: her right side is the far side
    data = posed(cell, carol=carol)
    wrist = carol[Keypoint.RIGHT_WRIST]
    blocker = first_hit(cell, data, "side", wrist)
    assert blocker.startswith("carol/") and blocker != "carol/right_forearm"  # her near arm is in front
    assert KeypointVisibility(cell, "side").visible(data, carol, "carol").all()


def test_other_people_hide(cell):
    carol = standing(2.6, -2.5, np.pi / 2)
    bob = standing(1.4, -2.5, np.pi)  # bob steps between the camera and carol
    data = posed(cell, carol=carol, bob=bob)
    vis = KeypointVisibility(cell, "side")
    hidden = ~vis.visible(data, carol, "carol")
    assert hidden.sum() >= 12
    owners = {cell.geom_owner[int(g)] for g in vis.occluder_ids(data, carol, "carol")[hidden]}
    assert {(o.kind, o.name) for o in owners} == {(GeomKind.HUMAN, "bob")}
    # bob himself is seen wherever he is in the image (close to the camera, head and feet are not)
    np.testing.assert_array_equal(vis.visible(data, bob, "bob"), vis.in_view(data, bob))


def test_robot_meshes_hide_a_hidden_robot_does_not(cell):
    data = posed(cell)
    link4 = cell.model.body("panda_link4").id
    mesh = next(
        g
        for g in range(cell.model.ngeom)
        if cell.model.geom_bodyid[g] == link4 and cell.model.geom_group[g] == 2
    )
    centre = data.geom_xpos[mesh]
    origin = data.cam_xpos[cell.model.camera("overview").id]
    behind = centre + 0.3 * (centre - origin) / np.linalg.norm(centre - origin)  # 30 cm behind link 4
    points = np.tile(behind, (17, 1))
    assert first_hit(cell, data, "overview", behind).startswith("panda_link4")
    for geometry, expected in (("visual", False), ("capsules", False), ("hidden", True)):
        vis = KeypointVisibility(cell, "overview", robot_geometry=geometry)
        assert vis.in_view(data, points).all()
        np.testing.assert_array_equal(vis.visible(data, points, "alice"), expected, err_msg=geometry)


def test_invalid_arguments(cell):
    with pytest.raises(InvalidCellConfig, match="camera"):
        KeypointVisibility(cell, "nope")
    with pytest.raises(InvalidCellConfig, match="robot_geometry"):
        KeypointVisibility(cell, "front", robot_geometry="wire")
    with pytest.raises(InvalidCellConfig, match="tolerance_m"):
        KeypointVisibility(cell, "front", tolerance_m=-0.01)
    vis = KeypointVisibility(cell, "front")
    data = posed(cell)
    with pytest.raises(InvalidCellConfig, match="human_name"):
        vis.visible(data, np.zeros((17, 3)), "dave")
    with pytest.raises(InvalidCellConfig, match="keypoints_world_m"):
        vis.visible(data, np.zeros((16, 3)), "alice")


def test_agrees_with_rendered_segmentation(cell):
    """Where the 5x5 pixels around a keypoint all show (or all do not show) the person, the ray
    test agrees: visible <=> the segmentation shows her own body there."""
    try:
        renderer = RgbdRenderer(cell.model, W, H)
    except RendererUnavailable as e:
        pytest.skip(f"no offscreen OpenGL here: {e}")
    own = list(cell.mannequins["alice"].geom_ids)
    vis = KeypointVisibility(cell, "front")
    decided = disagree = 0
    with renderer:
        for y in np.linspace(-0.6, 0.6, 7):
            alice = standing(2.9, y, np.pi)
            data = posed(cell, alice=alice)
            visible = vis.visible(data, alice, "alice")
            frame = renderer.render(data, "front")
            T = frame.T_world_camera
            uvw = ((alice - T[:3, 3]) @ T[:3, :3]) @ frame.K.T
            for j, (u, v) in enumerate(np.round(uvw[:, :2] / uvw[:, 2:]).astype(int)):
                window = np.isin(frame.segmentation[max(v - 2, 0) : v + 3, max(u - 2, 0) : u + 3], own)
                if window.all() or not window.any():
                    decided += 1
                    disagree += bool(window.all()) != bool(visible[j])
    assert decided >= 90 and disagree == 0
