"""Keypoints, anthropometry, body-part capsules and the MuJoCo mannequin."""

import mujoco
import numpy as np
import pytest

from robots.human import (
    BODY_PART_NAMES,
    BODY_PARTS,
    COCO_KEYPOINTS,
    FLOOR_Z_M,
    BodyDimensions,
    BodyPart,
    HumanParameterError,
    Keypoint,
    add_mannequin,
    body_part_lengths,
    body_part_segments,
)
from robots.human.motion import HumanStart, Intention, MotionSequence, MotionStep


def test_keypoint_order_matches_coco():
    assert len(COCO_KEYPOINTS) == 17
    assert [k.name.lower() for k in Keypoint] == list(COCO_KEYPOINTS)
    assert FLOOR_Z_M == -0.80


def test_dimensions_follow_drillis_contini():
    d = BodyDimensions.from_height(1.80)
    assert d.shoulder_height_m == pytest.approx(0.818 * 1.80)
    assert d.hip_height_m == pytest.approx(0.530 * 1.80)
    assert d.upper_arm_m == pytest.approx(0.186 * 1.80)
    assert d.thigh_m == pytest.approx((0.530 - 0.285) * 1.80)


@pytest.mark.parametrize("height", [1.2, 2.5, float("nan")])
def test_dimensions_reject_non_human_height(height):
    with pytest.raises(HumanParameterError, match="height_m"):
        BodyDimensions.from_height(height)


def test_dimension_variation_is_seeded_and_bounded():
    a = BodyDimensions.from_height(1.7, rng=3, variation=0.05)
    b = BodyDimensions.from_height(1.7, rng=3, variation=0.05)
    c = BodyDimensions.from_height(1.7, rng=4, variation=0.05)
    base = BodyDimensions.from_height(1.7)
    assert a == b and a != c
    assert abs(a.upper_arm_m / base.upper_arm_m - 1.0) <= 0.1 + 1e-12
    with pytest.raises(HumanParameterError, match="rng"):
        BodyDimensions.from_height(1.7, variation=0.02)
    with pytest.raises(HumanParameterError, match="variation"):
        BodyDimensions.from_height(1.7, rng=0, variation=0.5)


def test_body_part_validation_names_field():
    with pytest.raises(HumanParameterError, match="proximal"):
        BodyPart("x", "belly", "nose", 0.1, 0.03)
    with pytest.raises(HumanParameterError, match="radius_m"):
        BodyPart("x", "nose", "left_eye", -0.1, 0.03)


def test_din_safety_radii_contain_body_radii():
    d = BodyDimensions.from_height(2.1)
    for p in BODY_PARTS:
        assert p.body_radius_m(d) < p.radius_m
    assert dict(zip(BODY_PART_NAMES, [p.radius_m for p in BODY_PARTS], strict=True))["left_forearm"] == 0.066


def _sequence_keypoints(dims, n=50):
    steps = [
        MotionStep(Intention.REACH, target_m=(0.8, 0.1, 0.1)),
        MotionStep(Intention.APPROACH, to_xy_m=(0.9, 0.4), speed_mps=1.0),
    ]
    seq = MotionSequence(dims, HumanStart((1.3, 0.0)), steps, seed=0)
    return seq.keypoints(np.linspace(0.0, seq.duration_s, n))


def test_segments_shape_and_rigid_lengths():
    dims = BodyDimensions.from_height(1.75)
    kp = _sequence_keypoints(dims)
    seg = body_part_segments(kp, dims)
    assert seg.shape == (kp.shape[0], len(BODY_PARTS), 2, 3)
    lengths = np.linalg.norm(seg[:, :, 1] - seg[:, :, 0], axis=-1)
    np.testing.assert_allclose(lengths, np.broadcast_to(body_part_lengths(dims), lengths.shape), atol=1e-6)


def test_mannequin_compiles_without_warnings_and_matches_segments():
    dims = BodyDimensions.from_height(1.75)
    spec = mujoco.MjSpec()
    layout = add_mannequin(spec, "human0", dims)
    model = spec.compile()
    data = mujoco.MjData(model)
    binding = layout.bind(model)
    kp = _sequence_keypoints(dims, n=7)
    pos, quat = binding.part_poses(kp)
    assert pos.shape == (7, len(BODY_PARTS), 3) and quat.shape == (7, len(BODY_PARTS), 4)
    segments = body_part_segments(kp, dims)
    for i in range(kp.shape[0]):
        binding.apply(data, pos[i], quat[i])
        mujoco.mj_forward(model, data)
        mujoco.mj_step(model, data)
        mujoco.mj_forward(model, data)
        gid = np.asarray(binding.geom_ids)
        axis = data.geom_xmat[gid].reshape(-1, 3, 3)[:, :, 2]
        half = model.geom_size[gid, 1][:, None]
        np.testing.assert_allclose(data.geom_xpos[gid] - half * axis, segments[i, :, 0], atol=1e-6)
        np.testing.assert_allclose(data.geom_xpos[gid] + half * axis, segments[i, :, 1], atol=1e-6)
    assert int(np.sum(data.warning.number)) == 0
    g = binding.geom_ids[0]
    assert model.geom_contype[g] == 2 and model.geom_conaffinity[g] == 1 and model.geom_group[g] == 1


def test_mannequin_rejects_bad_prefix():
    with pytest.raises(HumanParameterError, match="prefix"):
        add_mannequin(mujoco.MjSpec(), "a/b", BodyDimensions.from_height(1.7))
