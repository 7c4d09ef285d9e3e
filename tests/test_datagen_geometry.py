"""agorp.datagen pure parts: projection, capsule silhouettes, floor plan, depth sensor, splits, config."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agorp.datagen.config import GenerationConfig
from agorp.datagen.depth_sensor import DepthSensorModel
from agorp.datagen.placement import Footprint, point_segment_distance
from agorp.datagen.projection import (
    ball_extents,
    camera_points,
    capsule_boxes,
    capsule_mask,
    pixel_rays,
    project,
)
from agorp.datagen.severity import severity_bucket
from agorp.datagen.splits import assign_splits
from agorp.errors import AgorpInputError
from robots.cell import camera_intrinsics

W, H = 160, 120
K = camera_intrinsics(58.0, W, H)


def test_projection_uses_K_and_T_as_documented():
    rng = np.random.default_rng(0)
    R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R * np.sign(np.linalg.det(R)), rng.normal(size=3)
    p_cam = rng.uniform([-1, -1, 1], [1, 1, 4], size=(20, 3))
    p_world = p_cam @ T[:3, :3].T + T[:3, 3]
    np.testing.assert_allclose(camera_points(T, p_world), p_cam, atol=1e-12)
    uv = project(K, p_cam)
    np.testing.assert_allclose(uv[:, 0], K[0, 0] * p_cam[:, 0] / p_cam[:, 2] + K[0, 2])
    np.testing.assert_allclose(uv[:, 1], K[1, 1] * p_cam[:, 1] / p_cam[:, 2] + K[1, 2])


def _sphere_samples(center: np.ndarray, radius: float, n: int = 20000) -> np.ndarray:
    d = np.random.default_rng(1).normal(size=(n, 3))
    return center + radius * d / np.linalg.norm(d, axis=1, keepdims=True)


def test_ball_extents_bound_the_projected_sphere_tightly():
    for center, r in (((0.3, -0.2, 2.0), 0.1), ((-1.0, 0.5, 1.5), 0.3), ((0.0, 0.0, 0.5), 0.2)):
        uv = project(K, _sphere_samples(np.array(center), r))
        box = ball_extents(K, np.array([center]), np.array([r]))[0]
        sampled = np.array([uv[:, 0].min(), uv[:, 1].min(), uv[:, 0].max(), uv[:, 1].max()])
        assert np.all(box[:2] <= sampled[:2] + 1e-9) and np.all(box[2:] >= sampled[2:] - 1e-9)
        np.testing.assert_allclose(box, sampled, atol=0.05)  # 20k samples get within 0.05 px of the extremes


def test_capsule_box_and_mask_match_brute_force_sampling():
    seg = np.array([[[0.1, -0.3, 2.0], [-0.2, 0.4, 2.6]], [[0.3, 0.1, 1.6], [0.35, 0.15, 1.7]]])
    radii = np.array([0.08, 0.12])
    rays = pixel_rays(K, W, H)
    mask = capsule_mask(K, rays, seg, radii)
    # brute force: a ray hits a capsule iff its distance to a densely sampled axis is <= r
    d = rays.reshape(-1, 3)
    expected = np.zeros(d.shape[0], dtype=bool)
    for (a, b), r in zip(seg, radii, strict=True):
        best = np.full(d.shape[0], np.inf)
        for t in np.linspace(0.0, 1.0, 801):
            p = a + t * (b - a)
            along = d @ p
            best = np.minimum(best, np.sqrt(np.maximum(p @ p - along * along, 0.0)))
        expected |= best <= r
    assert np.count_nonzero(mask.reshape(-1) != expected) <= 2  # axis sampling resolution only
    boxes = capsule_boxes(K, seg, radii)
    rows, cols = np.nonzero(mask)
    assert cols.min() >= boxes[:, 0].min() - 1e-9 and cols.max() <= boxes[:, 2].max() + 1e-9
    assert rows.min() >= boxes[:, 1].min() - 1e-9 and rows.max() <= boxes[:, 3].max() + 1e-9
    assert cols.min() - boxes[:, 0].min() < 1.0 and boxes[:, 3].max() - rows.max() < 1.0


def test_footprint_distances():
    fp = Footprint((1.0, 2.0), math.pi / 2, (0.5, 0.2))  # long side along world y
    np.testing.assert_allclose(
        fp.distance_to_points(np.array([[1.0, 2.0], [1.5, 2.0], [1.0, 3.0]])), [0, 0.3, 0.5]
    )
    assert fp.distance_to_segment(np.array([0.0, 2.0]), np.array([2.0, 2.0])) == 0.0  # crosses it
    assert fp.distance_to_segment(np.array([0.0, 3.0]), np.array([2.0, 3.0])) == pytest.approx(0.5)
    other = Footprint((1.6, 2.0), 0.0, (0.2, 0.2))
    assert fp.distance_to(other) == pytest.approx(0.2)
    assert fp.distance_to(Footprint((1.1, 2.0), 0.3, (0.2, 0.2))) == 0.0
    np.testing.assert_allclose(
        point_segment_distance(np.array([[0.0, 1.0]]), np.zeros(2), np.array([2.0, 0])), [1.0]
    )


def test_depth_sensor_range_noise_and_glass():
    sensor = DepthSensorModel()
    z = np.full((200, 200), 2.0, dtype=np.float32)
    z[:, :10] = 0.0  # glass / no return
    z[:, 10:20] = 0.1  # closer than the minimum range
    z[:, 20:30] = 7.0  # beyond the maximum range
    mm = sensor.apply(z, 400.0, np.random.default_rng(0))
    assert mm.dtype == np.uint16
    assert not mm[:, :30].any()
    valid = mm[:, 32:] > 0
    assert valid.mean() > 0.99
    err = mm[:, 32:][valid].astype(float) / 1000.0 - 2.0
    assert float(np.std(err)) == pytest.approx(float(sensor.sigma_m(2.0)), rel=0.05)  # sigma = c z^2
    assert float(sensor.sigma_m(2.0)) == pytest.approx(0.08 * 4.0 / (sensor.native_focal_px * 0.05))


def test_stereo_shadow_width_follows_the_baseline_geometry():
    sensor = DepthSensorModel(edge_dropout_prob=0.0)
    z = np.full((4, 200), 3.0)
    z[:, 120:] = 1.0  # foreground on the right: the shadow falls left of its edge
    fx = 500.0
    shadow = sensor.stereo_shadow(z, fx)
    expected = fx * sensor.baseline_m * (1.0 / 1.0 - 1.0 / 3.0)  # 16.7 px
    width = np.count_nonzero(shadow[0])
    assert abs(width - expected) <= 1.0
    assert shadow[0, 120 - width : 120].all() and not shadow[0, 120:].any()
    assert not sensor.stereo_shadow(np.fliplr(z), fx)[0, :80].any()  # foreground on the left: no shadow


def test_severity_buckets():
    assert [severity_bucket(k / 17) for k in (0, 1, 4, 5, 8, 9, 17)] == [
        "unoccluded", "light", "light", "moderate", "moderate", "severe", "severe"
    ]  # fmt: skip


def test_splits_are_disjoint_seeded_and_complete():
    splits = assign_splits(7, 50, 0.1, 0.1)
    ids = [i for s in splits.values() for i in s]
    assert sorted(ids) == list(range(50)) and len(set(ids)) == 50
    assert len(splits["val"]) == 5 and len(splits["test"]) == 5
    assert splits == assign_splits(7, 50, 0.1, 0.1)
    assert splits != assign_splits(8, 50, 0.1, 0.1)
    small = assign_splits(0, 3, 0.1, 0.1)
    assert all(len(small[s]) == 1 for s in small)


def test_config_rejects_bad_values_naming_the_field():
    with pytest.raises(AgorpInputError, match="frames"):
        GenerationConfig.from_frames(0, seed=0)
    with pytest.raises(AgorpInputError, match="sequence_length"):
        GenerationConfig(seed=0, num_sequences=1, sequence_length=4)
    with pytest.raises(AgorpInputError, match="width"):
        GenerationConfig(seed=0, num_sequences=1, width=8)
    with pytest.raises(AgorpInputError, match="val_fraction"):
        GenerationConfig(seed=0, num_sequences=1, val_fraction=0.6, test_fraction=0.5)
    assert GenerationConfig.from_frames(17, sequence_length=8, seed=0).num_sequences == 3


def test_camera_field_of_view_range_is_an_option():
    from agorp.datagen.camera_pose import sample_camera_pose
    from agorp.datagen.config import GenerationConfig
    from agorp.errors import AgorpInputError

    rng = np.random.default_rng(0)
    fovs = [
        sample_camera_pose(rng, np.array([1.5, 0.0, 0.3]), fovy_range_deg=(70.0, 80.0)).fovy_deg
        for _ in range(20)
    ]
    assert min(fovs) >= 70.0 and max(fovs) <= 80.0
    # a dataset written before the option resumes as what it was generated with: 42-62 deg
    assert (
        GenerationConfig.field_default("fovy_min_deg"),
        GenerationConfig.field_default("fovy_max_deg"),
    ) == (42.0, 62.0)
    with pytest.raises(AgorpInputError, match="fovy_min_deg"):
        GenerationConfig(seed=0, num_sequences=1, fovy_min_deg=80.0, fovy_max_deg=60.0)
    with pytest.raises(AgorpInputError, match="fovy_max_deg"):
        GenerationConfig(seed=0, num_sequences=1, fovy_max_deg=170.0)
