"""agorp.datagen rendering: keypoints on the body, occlusion masks, head box, glass depth, determinism."""

from __future__ import annotations

import os

import numpy as np
import pytest

from agorp.datagen.config import GenerationConfig
from agorp.datagen.scene import pose_frame
from agorp.datagen.template import CAMERA_NAME, OTHER, TARGET, SceneTemplate
from robots.cell import CameraSpec, CellSpec, HumanSpec, KeypointVisibility, RendererUnavailable, build_cell
from robots.human import BodyDimensions

pytestmark = pytest.mark.slow  # builds datasets or ONNX graphs: not in the fast tier

os.environ.setdefault("MUJOCO_GL", "egl")

W, H = 128, 96
CONFIG = GenerationConfig(seed=11, num_sequences=6, width=W, height=H, sequence_length=8)


@pytest.fixture(scope="module")
def generator():
    from agorp.datagen.sequence import SequenceGenerator

    try:
        g = SequenceGenerator(CONFIG)
    except RendererUnavailable as e:
        pytest.skip(f"no offscreen OpenGL here: {e}")
    yield g
    g.close()


@pytest.fixture(scope="module")
def frames(generator):
    return [(s, frame) for s in range(4) for frame in generator.annotate(s)]


def _near(mask: np.ndarray, u: float, v: float, radius: int) -> bool:
    c, r = int(round(u)), int(round(v))
    return bool(mask[max(0, r - radius) : r + radius + 1, max(0, c - radius) : c + radius + 1].any())


@pytest.mark.slow
def test_visible_keypoints_reproject_onto_the_visible_body(frames):
    checked = 0
    for _, f in frames:
        ann, img = f.annotation, f.image
        kp = np.array(ann["keypoints"], dtype=float).reshape(17, 3)
        T, K = np.array(img["T_world_camera"]), np.array(img["K"])
        p_cam = (np.array(ann["keypoints_world_m"]) - T[:3, 3]) @ T[:3, :3]
        np.testing.assert_allclose(p_cam, ann["keypoints_camera_m"], atol=2e-6)
        uv = (p_cam @ K.T)[:, :2] / p_cam[:, 2:3]
        for j in np.flatnonzero(kp[:, 2] == 2):
            np.testing.assert_allclose(uv[j], kp[j, :2], atol=0.01)  # u = fx X / Z + cx as written
            assert _near(f.rendered.visible_mask, *kp[j, :2], 2), (ann["id"], j)
            checked += 1
        assert np.all(kp[kp[:, 2] == 0, :2] == 0.0)
    assert checked > 200


def test_occluded_keypoints_lie_on_the_amodal_but_not_the_modal_mask(frames):
    amodal_near, modal_absent = [], []
    for _, f in frames:
        for j in np.flatnonzero(f.visibility == 1):
            u, v = f.keypoints_px[j]
            amodal_near.append(_near(f.amodal_mask, u, v, 1))
            c, r = int(round(u)), int(round(v))
            if 0 <= c < W and 0 <= r < H:
                modal_absent.append(not f.rendered.visible_mask[r, c])
    assert len(modal_absent) >= 30
    assert np.mean(amodal_near) == 1.0
    # Measured 0.92 here (166 joints at 128x96) and 0.993 at 320x240 over 16 sequences: the rest are
    # joints behind the edge of a thin occluder where the pixel centre, half a pixel off, sees the body.
    assert np.mean(modal_absent) >= 0.85


def test_masks_are_consistent_and_occlusion_is_amodal_minus_modal(frames):
    for _, f in frames:
        modal, amodal, occlusion = f.rendered.visible_mask, f.amodal_mask, f.occlusion_mask
        assert np.count_nonzero(modal & ~amodal) <= max(2, 0.003 * np.count_nonzero(modal))
        np.testing.assert_array_equal(occlusion, amodal & ~modal)
        bbox, area = f.annotation["bbox"], f.annotation["area"]
        assert area == np.count_nonzero(amodal)
        if area:
            rows, cols = np.nonzero(amodal)
            assert bbox == [
                cols.min() - 0.5,
                rows.min() - 0.5,
                cols.max() - cols.min() + 1,
                rows.max() - rows.min() + 1,
            ]


def test_amodal_mask_and_head_box_match_a_render_of_the_target_alone(generator):
    template, sampler = generator.template, generator.sampler
    renderer = generator.renderer.renderer
    head = template.human_geoms[TARGET][template.part_names.index("head")]
    ious, head_checked = [], 0
    for s in range(2):
        scene = sampler.sample(s)
        frames = list(generator.annotate(s, scene))
        data = template.new_data()
        for k, f in enumerate(frames):
            pose_frame(template, data, scene, k)
            with template.only_drawn(template.human_geoms[TARGET]):
                rendered = np.isin(
                    renderer.render(data, CAMERA_NAME).segmentation, template.human_geoms[TARGET]
                )
            with template.only_drawn(
                np.array([head])
            ):  # the head capsule alone (the torso overlaps its base)
                seg = renderer.render(data, CAMERA_NAME).segmentation
            union = np.count_nonzero(rendered | f.amodal_mask)
            ious.append(np.count_nonzero(rendered & f.amodal_mask) / max(union, 1))
            assert np.count_nonzero(rendered & ~f.amodal_mask) <= 2  # the rendered polygons are inscribed
            rows, cols = np.nonzero(seg == head)
            x, y, w, h = f.annotation["head_box"]
            if rows.size and x > 0 and y > 0 and x + w < W - 1 and y + h < H - 1:
                assert abs(cols.min() - 0.5 - x) <= 1.0 and abs(cols.max() + 0.5 - (x + w)) <= 1.0
                assert abs(rows.min() - 0.5 - y) <= 1.0 and abs(rows.max() + 0.5 - (y + h)) <= 1.0
                head_checked += 1
    assert min(ious) > 0.95 and np.mean(ious) > 0.98
    assert head_checked >= 4


def test_depth_is_millimetres_and_zero_where_glass_is_in_front(generator):
    for s in range(12):
        scene = generator.sampler.sample(s)
        if "glass_partition" not in {p.name for p in scene.furniture}:
            continue
        for f in generator.annotate(s, scene):
            r = f.rendered
            if np.count_nonzero(r.glass_mask) < 50:
                continue
            assert r.depth_mm.dtype == np.uint16
            assert not r.depth_mm[r.glass_mask].any()
            valid = r.depth_mm > 0
            ideal = r.ideal_depth_m.astype(float)
            err = r.depth_mm[valid] / 1000.0 - ideal[valid]
            sigma = generator.renderer.sensor.sigma_m(ideal[valid])
            assert np.mean(np.abs(err) <= 5.0 * sigma + 0.0006) > 0.999  # noise + 1 mm quantisation
            return
    pytest.fail("no frame with glass in front of the camera in 12 sequences")


@pytest.mark.slow
def test_same_sequence_is_identical_whatever_was_generated_before(generator):
    from agorp.datagen.sequence import SequenceGenerator

    list(generator.annotate(5))  # leave the template in another sequence's state
    again = list(generator.annotate(2))
    with SequenceGenerator(CONFIG) as fresh:
        first = list(fresh.annotate(2))
    for a, b in zip(first, again, strict=True):
        assert a.annotation == b.annotation and a.image == b.image
        np.testing.assert_array_equal(a.rendered.rgb, b.rendered.rgb)
        np.testing.assert_array_equal(a.rendered.depth_mm, b.rendered.depth_mm)


def test_resized_mannequin_matches_a_model_compiled_for_that_body():
    template = SceneTemplate(W, H)
    dims = BodyDimensions.from_height(1.92, rng=3, variation=0.03)
    template.set_body_shape(TARGET, dims)
    camera = CameraSpec("c", position_m=(2.0, 0.0, 1.0), look_at_m=(0.0, 0.0, 0.0), width_px=W, height_px=H)
    reference = build_cell(CellSpec(humans=(HumanSpec(TARGET, dims),), cameras=(camera,))).model
    mine = template.model
    for name in template.cell.mannequins[TARGET].layout.body_names:
        g, r = mine.geom(name).id, reference.geom(name).id
        np.testing.assert_allclose(mine.geom_size[g], reference.geom_size[r], atol=1e-12)
        np.testing.assert_allclose(mine.geom_rbound[g], reference.geom_rbound[r], atol=1e-12)
        np.testing.assert_allclose(mine.geom_aabb[g], reference.geom_aabb[r], atol=1e-12)
        b, rb = mine.geom_bodyid[g], reference.geom_bodyid[r]
        np.testing.assert_allclose(
            mine.bvh_aabb[mine.body_bvhadr[b]], reference.bvh_aabb[reference.body_bvhadr[rb]], atol=1e-12
        )


def test_visibility_follows_moved_furniture():
    from robots.human.motion import HumanStart, Intention, MotionSequence, MotionStep

    template = SceneTemplate(W, H)
    dims = BodyDimensions.from_height(1.75)
    motion = MotionSequence(dims, HumanStart((2.0, 0.0), np.pi), [MotionStep(Intention.IDLE, duration_s=1.0)])
    keypoints = motion.keypoints(np.array([0.5]))[0]
    template.set_body_shape(TARGET, dims)
    template.set_camera(np.array([4.5, 0.0, 0.0]), np.array([2.0, 0.0, 0.0]), 60.0)
    data = template.new_data()
    template.park_human(data, OTHER)
    pos, quat = template.part_poses(TARGET, keypoints)
    template.pose_human(data, TARGET, pos, quat)
    cached = template.visibility()
    template.update(data)
    assert cached.visible(data, keypoints, TARGET).all()
    template.place_furniture("tool_cabinet", (3.0, 0.0), np.pi / 2)  # between the camera and the legs
    template.update(data)
    hidden = ~cached.visible(data, keypoints, TARGET)
    np.testing.assert_array_equal(
        hidden, ~KeypointVisibility(template.cell, CAMERA_NAME).visible(data, keypoints, TARGET)
    )
    assert hidden[[13, 14, 15, 16]].all() and not hidden[[0, 5, 6]].any()  # knees and ankles, not the head
