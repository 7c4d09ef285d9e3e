"""RgbdRenderer: metric depth of known geometry, glass is invalid depth, segmentation finds the human."""

from __future__ import annotations

import os

import mujoco
import numpy as np
import pytest

from robots.cell import (
    FLOOR_Z_M,
    CameraSpec,
    CellSpec,
    HumanSpec,
    OccluderSpec,
    RendererUnavailable,
    RgbdRenderer,
    build_cell,
)
from robots.human.anthropometry import BodyDimensions

# Headless: EGL on Mesa llvmpipe. RgbdRenderer reads this when it is created, so it may be set after
# mujoco was imported (by this or another test module); without GL the render tests skip.
os.environ.setdefault("MUJOCO_GL", "egl")

W, H = 160, 120  # small images keep the software renderer fast


@pytest.fixture(scope="module")
def cell():
    return build_cell(
        CellSpec(
            occluders=(OccluderSpec("glass_partition", (3.0, 0.0), 0.0, name="glass"),),
            humans=(HumanSpec("alice", BodyDimensions.from_height(1.75), (0.9, 0.1, 0.1, 1.0)),),
            cameras=(
                CameraSpec(
                    "down",
                    position_m=(-2.0, 2.5, FLOOR_Z_M + 2.0),
                    look_at_m=(-2.0, 2.5, FLOOR_Z_M),
                    width_px=W,
                    height_px=H,
                ),
                CameraSpec(
                    "oblique",
                    position_m=(-1.0, 3.0, 0.6),
                    look_at_m=(-2.5, 1.5, FLOOR_Z_M),
                    width_px=W,
                    height_px=H,
                ),
                CameraSpec(
                    "at_glass",
                    position_m=(3.0, -2.0, FLOOR_Z_M + 1.0),
                    look_at_m=(3.0, 0.0, FLOOR_Z_M + 1.0),
                    width_px=W,
                    height_px=H,
                ),
            ),
        )  # fmt: skip
    )


@pytest.fixture(scope="module")
def renderer(cell):
    try:
        r = RgbdRenderer(cell.model, W, H)
    except RendererUnavailable as e:
        pytest.skip(f"no offscreen OpenGL here: {e}")
    yield r
    r.close()


def _place_torso(cell, data, position) -> int:
    """Move alice's torso capsule (vertical) to ``position``; return its geom id."""
    binding = cell.mannequins["alice"]
    j = [p.name for p in binding.layout.parts].index("torso")
    data.mocap_pos[binding.mocap_ids[j]] = position
    data.mocap_quat[binding.mocap_ids[j]] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mj_forward(cell.model, data)
    return binding.geom_ids[j]


def test_depth_of_the_floor_seen_straight_down_is_the_camera_height(cell, renderer) -> None:
    frame = renderer.render(cell.new_data(), "down")
    assert frame.rgb.shape == (H, W, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth_m.shape == (H, W) and frame.depth_m.dtype == np.float32
    floor = cell.model.geom("floor").id
    assert np.all(frame.segmentation == floor)
    np.testing.assert_allclose(frame.depth_m, 2.0, atol=2e-3)  # z-depth of a fronto-parallel plane
    assert not frame.glass_mask.any()


def test_back_projected_depth_lies_on_the_floor(cell, renderer) -> None:
    frame = renderer.render(cell.new_data(), "oblique", stamp_s=1.5)
    assert frame.stamp_s == 1.5 and frame.camera_name == "oblique"
    floor = frame.segmentation == cell.model.geom("floor").id
    assert floor.mean() > 0.5
    v, u = np.nonzero(floor & (frame.depth_m > 0))
    z = frame.depth_m[v, u].astype(float)
    p_cam = np.linalg.inv(frame.K) @ np.stack([u * z, v * z, z])  # (3, N) OpenCV camera frame
    p_world = frame.T_world_camera[:3, :3] @ p_cam + frame.T_world_camera[:3, 3:4]
    np.testing.assert_allclose(p_world[2], FLOOR_Z_M, atol=5e-3)


def test_glass_pixels_have_invalid_depth_and_the_human_is_segmented_behind_them(cell, renderer) -> None:
    data = cell.new_data()
    frame_empty = renderer.render(data, "at_glass")
    torso = _place_torso(cell, data, (3.0, 1.0, FLOOR_Z_M + 1.0))
    frame = renderer.render(data, "at_glass")
    c = (H // 2, W // 2)  # looks through the pane at the torso, 3 m away
    assert frame.glass_mask[c] and frame.depth_m[c] == 0.0
    assert frame.glass_mask.mean() > 0.2
    assert np.all(frame.depth_m[frame.glass_mask] == 0.0)
    assert np.any(frame.depth_m[~frame.glass_mask] > 0.0)  # the frame posts and floor are valid
    assert frame.segmentation[c] == torso and cell.geom_owner[torso].name == "alice"
    # RGB shows the (red) torso through the transparent glass.
    r, g, b = frame.rgb[c].astype(int)
    assert r > g + 30 and r > b + 30
    assert not np.array_equal(frame.rgb[c], frame_empty.rgb[c])


def test_segmentation_identifies_the_human_and_depth_matches_its_distance(cell, renderer) -> None:
    data = cell.new_data()
    torso = _place_torso(cell, data, (-2.0, 2.5, FLOOR_Z_M + 0.5))  # under the "down" camera
    frame = renderer.render(data, "down")
    mask = frame.segmentation == torso
    assert mask[H // 2, W // 2] and 0.01 < mask.mean() < 0.9
    radius, half_length = cell.model.geom_size[torso][:2]
    top = 1.5 - half_length - radius  # the vertical capsule's upper cap, seen from above
    assert frame.depth_m[H // 2, W // 2] == pytest.approx(top, abs=5e-3)


def test_frames_are_read_only_and_the_renderer_closes(cell) -> None:
    try:
        renderer = RgbdRenderer(cell.model, W, H, robot_geometry="capsules")
    except RendererUnavailable as e:
        pytest.skip(f"no offscreen OpenGL here: {e}")
    with renderer:
        frame = renderer.render(cell.new_data(), "down")
        with pytest.raises(ValueError):
            frame.depth_m[0, 0] = 1.0
    assert renderer.closed
    renderer.close()  # idempotent
    with pytest.raises(Exception, match="after close"):
        renderer.render(cell.new_data(), "down")


def test_invalid_renderer_arguments_name_the_field(cell) -> None:
    with pytest.raises(ValueError, match="robot_geometry"):
        RgbdRenderer(cell.model, W, H, robot_geometry="wireframe")
    with pytest.raises(ValueError, match="width/height"):
        RgbdRenderer(cell.model, 5000, 4000)
    with pytest.raises(ValueError, match="depth_range_m"):
        RgbdRenderer(cell.model, W, H, depth_range_m=(2.0, 1.0))
