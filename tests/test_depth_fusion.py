"""Depth fusion: the sensor's depth where it sees the person, the person's depth elsewhere, and
implausible bones resolved by distrusting a joint (agorp.model.depth_fusion)."""

from __future__ import annotations

import numpy as np
import pytest

from agorp.estimate import BONE_LENGTH_RANGE_M, SKELETON_BONES
from agorp.model.depth_fusion import (
    DepthFusion,
    distrust_implausible_bones,
    fuse_depth,
    fuse_window,
)

K = np.array([[150.0, 0.0, 160.0], [0.0, 150.0, 120.0], [0.0, 0.0, 1.0]])
# a standing person 2 m in front of the camera: COCO joints in the camera frame [m] (y down)
_BODY = np.array(
    [
        [0.0, -0.75, 1.95], [-0.03, -0.78, 1.95], [0.03, -0.78, 1.95], [-0.07, -0.76, 2.0],
        [0.07, -0.76, 2.0], [-0.2, -0.55, 2.0], [0.2, -0.55, 2.0], [-0.25, -0.27, 2.0],
        [0.25, -0.27, 2.0], [-0.27, 0.0, 1.95], [0.27, 0.0, 1.95], [-0.12, 0.0, 2.0],
        [0.12, 0.0, 2.0], [-0.12, 0.42, 2.0], [0.12, 0.42, 2.0], [-0.12, 0.85, 2.0],
        [0.12, 0.85, 2.0],
    ]
)  # fmt: skip
UV = (_BODY @ K.T)[:, :2] / _BODY[:, 2:3]
TRUE_Z = _BODY[:, 2]
SURFACE = TRUE_Z - 0.06  # what the sensor sees: the skin in front of each joint centre


def _lengths(uv: np.ndarray, z: np.ndarray) -> np.ndarray:
    p = np.c_[(uv[:, 0] - K[0, 2]) * z / K[0, 0], (uv[:, 1] - K[1, 2]) * z / K[1, 1], z]
    return np.array([np.linalg.norm(p[a] - p[b]) for a, b in SKELETON_BONES])


def test_the_body_is_plausible():
    lo, hi = BONE_LENGTH_RANGE_M
    assert ((lo <= _lengths(UV, TRUE_Z)) & (_lengths(UV, TRUE_Z) <= hi)).all()


def test_measured_joints_take_the_measurement_and_hidden_ones_the_persons_depth():
    recovered = TRUE_Z + 1.2  # the OATT off by 1.2 m along the axis, as through a 75 deg camera
    recovered[9] += 0.1  # its body shape: the left wrist 0.1 m behind the rest
    kept = np.ones(17, bool)
    kept[9] = False  # masked: no measurement used
    measured = SURFACE.copy()
    measured[10] = 0.0  # invalid depth at the right wrist
    occlusion = np.zeros(17)
    occlusion[15] = 0.9  # the left ankle measures the workbench in front of it
    measured[15] = 1.2
    fused = fuse_depth(recovered, kept, measured, occlusion)
    on = np.ones(17, bool)
    on[[9, 10, 15]] = False
    np.testing.assert_array_equal(fused.measured, on)
    np.testing.assert_allclose(fused.depth_m[on], TRUE_Z[on], atol=1e-12)
    assert fused.person_depth_m == pytest.approx(2.0)  # median of the torso's measurements + offset
    # hidden: the person's depth + the OATT's shape relative to its measured joints
    assert fused.depth_m[9] == pytest.approx(2.0 + (recovered[9] - np.median(recovered[on])))
    assert fused.depth_m[15] == pytest.approx(2.0)


def test_a_measurement_behind_an_edge_is_not_the_persons():
    measured = SURFACE.copy()
    measured[7] = 3.9  # the elbow's peak one pixel off the silhouette: the wall behind
    fused = fuse_depth(TRUE_Z, np.ones(17, bool), measured, np.zeros(17))
    assert not fused.measured[7] and fused.measured.sum() == 16
    assert fused.depth_m[7] == pytest.approx(2.0)


def test_too_few_measured_joints_leave_the_oatts_depth():
    recovered = TRUE_Z + 0.5
    measured = np.zeros(17)
    measured[[0, 1]] = SURFACE[[0, 1]]  # two joints: fewer than min_joints = 3
    fused = fuse_depth(recovered, np.ones(17, bool), measured, np.zeros(17))
    np.testing.assert_array_equal(fused.depth_m, recovered)
    assert not fused.measured.any() and np.isnan(fused.person_depth_m)


def test_an_implausible_bone_distrusts_its_unmeasured_joint_and_moves_it_to_the_person():
    depth = TRUE_Z.copy()
    depth[9] = 3.4  # the left wrist recovered 1.45 m behind: forearm 7-9 is 1.45 m long
    measured = np.ones(17, bool)
    measured[9] = False
    fixed, distrusted = distrust_implausible_bones(UV, depth, K, measured, 2.0)
    assert np.flatnonzero(distrusted).tolist() == [9]
    assert fixed[9] == 2.0 and (fixed[~distrusted] == depth[~distrusted]).all()
    lo, hi = BONE_LENGTH_RANGE_M
    assert ((lo <= _lengths(UV, fixed)) & (_lengths(UV, fixed) <= hi)).all()


def test_the_joint_in_most_bad_bones_goes_first():
    depth = TRUE_Z.copy()
    depth[5] = 3.0  # the left shoulder: bones 5-7 and 5-6 both too long; its neighbours measured
    _, distrusted = distrust_implausible_bones(UV, depth, K, np.ones(17, bool), 2.0)
    assert np.flatnonzero(distrusted).tolist() == [5]


def test_a_plausible_skeleton_is_left_alone():
    fixed, distrusted = distrust_implausible_bones(UV, TRUE_Z, K, np.ones(17, bool), 2.0)
    assert not distrusted.any()
    np.testing.assert_array_equal(fixed, TRUE_Z)


def test_fuse_window_takes_each_frames_camera():
    depth = np.stack([TRUE_Z + 1.0, TRUE_Z + 1.0])
    measured = np.stack([SURFACE, SURFACE])
    Ks = np.stack([K, K])
    fused, distrusted, measured = fuse_window(
        np.stack([UV, UV]), depth, np.ones((2, 17), bool), measured, np.zeros((2, 17)), Ks
    )
    np.testing.assert_allclose(fused, np.stack([TRUE_Z, TRUE_Z]), atol=1e-12)
    assert not distrusted.any() and measured.all()


@pytest.mark.parametrize(
    ("field", "value"),
    [("surface_offset_m", -0.1), ("max_occlusion", 0.0), ("body_half_depth_m", 2.0), ("min_joints", 1)],
)
def test_bad_parameters_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        DepthFusion(**{field: value})


def test_an_unsure_occlusion_head_still_fuses_and_the_mode_beats_the_background():
    # another camera: the occlusion head says 0.35 for every joint (over max_occlusion = 0.3), so the
    # gate would leave no candidate; and 9 of 17 peaks fall beside a thin person, on background
    # spread over 2.7-4.5 m: their median is not the person's depth, the densest cluster is
    occlusion = np.full(17, 0.35)
    measured = SURFACE.copy()
    beside = [0, 1, 2, 3, 4, 7, 8, 9, 10]
    measured[beside] = np.linspace(2.7, 4.5, len(beside))
    assert np.median(measured + 0.06) > 2.5
    fused = fuse_depth(TRUE_Z + 1.2, np.ones(17, bool), measured, occlusion)
    assert fused.person_depth_m == pytest.approx(2.0, abs=0.06)  # the body, not the background
    assert not fused.measured[beside].any() and fused.measured.sum() == 8


def _looking_down(pitch_rad: float) -> np.ndarray:
    """T_world_camera of a camera looking along world +y, tilted down by ``pitch_rad`` (z up)."""
    c, s = np.cos(pitch_rad), np.sin(pitch_rad)
    T = np.eye(4)
    T[:3, :3] = np.c_[[1.0, 0.0, 0.0], [0.0, -s, -c], [0.0, c, -s]]  # columns: camera x, y, z
    return T


def test_hidden_ankles_may_lie_as_deep_as_an_upright_body_puts_them_from_a_tilted_camera():
    """From a camera 32 deg down a standing person's ankles lie about 0.6 m deeper than the rest
    of the measured body: with the camera's pose the OATT's 0.55 m stands, without it (or for a
    wrist, whose height varies) the clip at 0.3 m does. (The floor prior off: the next tests.)"""
    from agorp.model.depth_fusion import UPRIGHT_HEIGHT_M

    T = _looking_down(np.deg2rad(32.0))
    up = T[:3, :3].T @ [0.0, 0.0, 1.0]
    assert up[2] == pytest.approx(-np.sin(np.deg2rad(32.0)))  # forward points down, away from up
    hidden = [9, 15, 16]  # the left wrist and both ankles: behind a table, no depth
    recovered = np.full(17, 2.0)
    recovered[hidden] += 0.55
    measured = np.full(17, 1.94)  # the skin: 2.0 m with the 0.06 m surface offset
    measured[hidden] = 0.0
    args = (recovered, np.ones(17, bool), measured, np.zeros(17))
    shown = np.ones(17, bool)
    shown[hidden] = False
    upright = (UPRIGHT_HEIGHT_M[15] - np.median(UPRIGHT_HEIGHT_M[shown])) * up[2]
    assert 0.55 - 0.3 < upright < 0.55 + 0.3  # 0.61 m: the OATT's 0.55 m is within its clip
    tilted, level = fuse_depth(*args, up_camera=up), fuse_depth(*args)
    np.testing.assert_allclose(tilted.depth_m[[15, 16]], 2.55)
    np.testing.assert_allclose(level.depth_m[[15, 16]], 2.3)
    assert tilted.depth_m[9] == level.depth_m[9] == pytest.approx(2.3)
    np.testing.assert_array_equal(tilted.depth_m[shown], level.depth_m[shown])
    # fuse_window reads the world's up from each frame's pose (0.4 m deeper: shins still plausible)
    recovered[hidden] = 2.4
    frames = [np.tile(a, (2, 1)) for a in (recovered, np.ones(17, bool), measured, np.zeros(17))]
    no_floor = DepthFusion(floor_z_m=None)
    depth, distrusted, _ = fuse_window(np.tile(UV, (2, 1, 1)), *frames, K, no_floor, T_world_camera=T)
    assert not distrusted.any()
    np.testing.assert_allclose(depth[:, [15, 16]], 2.4)
    np.testing.assert_allclose(fuse_window(np.tile(UV, (2, 1, 1)), *frames, K)[0][:, [15, 16]], 2.3)


def _camera_over_floor(pitch_rad: float, height_m: float) -> np.ndarray:
    """``_looking_down`` placed ``height_m`` above the default floor (world z up)."""
    from robots.human.floor import FLOOR_Z_M

    T = _looking_down(pitch_rad)
    T[2, 3] = FLOOR_Z_M + height_m
    return T


def test_a_pixel_ray_meets_the_floor_height_plane_where_geometry_puts_it():
    from agorp.model.depth_fusion import floor_plane_depths

    T = _camera_over_floor(np.deg2rad(32.0), 1.75)
    plane = np.full(17, np.nan)
    plane[15] = T[2, 3] - 1.75 + 0.07  # the ankles' plane, 0.07 m above the floor
    plane[16] = T[2, 3] + 0.5  # above the camera: no ray through a pixel below the horizon rises to it
    uv = np.tile([[160.0, 200.0]], (1, 17, 1))  # below the image centre: steeper than the axis
    z = floor_plane_depths(uv, K[None], T[None], plane)
    point = T[:3, :3] @ (np.linalg.solve(K, [160.0, 200.0, 1.0]) * z[0, 15]) + T[:3, 3]
    assert point[2] == pytest.approx(plane[15])
    assert 1.0 < z[0, 15] < 4.0
    assert np.isnan(z[0, 16]) and np.isnan(z[0, :15]).all()


def test_hidden_legs_of_a_standing_person_are_placed_at_their_depth_by_the_floor_prior():
    """A person standing 2.2 m ahead of a camera 1.75 m above the floor and 32 deg down, legs
    hidden (no depth) and the OATT's depths all at the body's: the knees and ankles are placed
    where their rays meet the planes at their standing heights, at their true depth; without the
    floor prior the clip around the upright depth leaves them 0.2-0.3 m off. A hidden wrist keeps
    the OATT's relative depth."""
    from agorp.model.depth_fusion import FLOOR_HEIGHT_M, UPRIGHT_HEIGHT_M
    from robots.human.floor import FLOOR_Z_M

    T = _camera_over_floor(np.deg2rad(32.0), 1.75)
    torso_above_floor = FLOOR_HEIGHT_M[15] - UPRIGHT_HEIGHT_M[15]  # ankles 0.07 m above the floor
    world = np.c_[_BODY[:, 0], np.full(17, 2.2), FLOOR_Z_M + torso_above_floor + UPRIGHT_HEIGHT_M]
    legs = [13, 14, 15, 16]
    np.testing.assert_allclose(world[legs, 2] - FLOOR_Z_M, FLOOR_HEIGHT_M[legs])
    camera = (world - T[:3, 3]) @ T[:3, :3]  # R^T (p - t), row-wise
    uv = (camera @ K.T)[:, :2] / camera[:, 2:3]
    true_z = camera[:, 2]
    hidden = [9, *legs]
    measured = true_z - 0.06
    measured[hidden] = 0.0
    recovered = np.full(17, float(np.median(true_z)))
    frames = [a[None] for a in (recovered, np.ones(17, bool), measured, np.zeros(17))]
    depth, distrusted, _ = fuse_window(uv[None], *frames, K, T_world_camera=T)
    assert not distrusted.any()
    np.testing.assert_allclose(depth[0, legs], true_z[legs], atol=1e-9)
    shown = np.setdiff1d(np.arange(17), hidden)
    np.testing.assert_allclose(depth[0, shown], true_z[shown], atol=1e-9)
    without = fuse_window(uv[None], *frames, K, DepthFusion(floor_z_m=None), T_world_camera=T)[0]
    assert (np.abs(without[0, legs] - true_z[legs]) > 0.1).all()
    assert depth[0, 9] == without[0, 9]  # the wrist: no floor prior
