"""The runtime Perceiver: world-frame keypoints are the camera back-projection moved by
T_world_camera, estimates carry sense times, streaming equals the windowed inference API, bad
calibration fails at construction, and the detection-only path."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_export import save_random_checkpoint

from agorp.errors import AgorpInputError
from agorp.estimate import HumanEstimate
from agorp.model.inference import load_model, predict_window, recover_sequence
from agorp.runtime import CameraCalibration, DetectionPerceiver, Perceiver

pytestmark = pytest.mark.slow  # trains or builds models and checkpoints: not in the fast tier

torch.set_num_threads(1)

K = np.array([[100.0, 0.0, 47.5], [0.0, 110.0, 63.5], [0.0, 0.0, 1.0]])  # a 96x128 (W x H) image


def pose(yaw_rad: float, t) -> np.ndarray:
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = t
    return T


T_WC = pose(np.pi / 2, [1.0, 2.0, 3.0])


@pytest.fixture(scope="module")
def frames():
    g = np.random.default_rng(0)
    rgb = g.integers(0, 256, size=(10, 128, 96, 3), dtype=np.uint8)
    depth = g.uniform(0.5, 4.0, size=(10, 128, 96))
    depth[:, :5] = 0.0  # an invalid band
    return rgb, depth


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory, frames):
    """A full-stage checkpoint whose OATT threshold sits at the median peak confidence of the test
    frames (random heatmaps peak far below the trained threshold, which would mask every joint),
    and a temporal-stage one."""
    root = tmp_path_factory.mktemp("perceiver")
    plain = save_random_checkpoint(root / "plain.pt")
    rgb, depth = frames
    confidence = predict_window(load_model(plain), rgb[:8], depth[:8]).peak_confidence
    theta = float(np.median(confidence[confidence > 0]))

    def set_threshold(model) -> None:
        with torch.no_grad():
            model.temporal.oatt.embedding.threshold_logit.fill_(float(np.log(theta / (1.0 - theta))))

    return (
        save_random_checkpoint(root / "full.pt", edit=set_threshold),
        save_random_checkpoint(root / "temporal.pt", stage="temporal", image_size=(128, 96)),
    )


def test_calibration_hand_case():
    cal = CameraCalibration(np.array([[100.0, 0, 50], [0, 200.0, 40], [0, 0, 1]]), pose(np.pi / 2, [1, 2, 3]))
    # pixel (150, 40) at z = 2 m: X = (150 - 50) 2 / 100 = 2, Y = 0, Z = 2; yaw +90 deg maps x to y
    np.testing.assert_allclose(cal.back_project([150.0, 40.0], 2.0), [2.0, 0.0, 2.0])
    np.testing.assert_allclose(cal.pixel_to_world([150.0, 40.0], 2.0), [1.0, 4.0, 5.0], atol=1e-12)


@pytest.mark.slow
def test_world_keypoints_are_the_back_projection_moved_by_the_pose(checkpoints, frames):
    rgb, depth = frames
    perceiver = Perceiver(checkpoints[0], K, T_WC, min_kept_joints=0)
    for i in range(10):
        estimate = perceiver.push(0.1 * i, rgb[i], depth[i], frame_index=100 + i)
    assert perceiver.frames == 8 and estimate.frame_index == 109  # the camera's counter, carried
    pred = predict_window(load_model(checkpoints[0]), rgb[2:], depth[2:], K, T_world_camera=T_WC)  # last 8
    u, v = pred.keypoints_uv_px[-1, :, 0], pred.keypoints_uv_px[-1, :, 1]
    z = pred.depth_m[-1]
    camera = np.stack([(u - 47.5) * z / 100.0, (v - 63.5) * z / 110.0, z], axis=-1)
    world = camera @ T_WC[:3, :3].T + T_WC[:3, 3]
    np.testing.assert_allclose(estimate.keypoints_world_m, world, atol=1e-4)
    # occluded: masked by the OATT or distrusted by the depth fusion (confidence 0)
    np.testing.assert_array_equal(estimate.occluded, pred.masked[-1] | pred.distrusted[-1])
    assert 0 < estimate.occluded.sum() < 17  # kept and masked joints both
    trusted = ~pred.masked & ~pred.distrusted & (pred.depth_m > 0.0)  # a joint without depth has no velocity
    kept = trusted[-1] & trusted[-2]
    assert kept.any()
    velocity = (world - (pred.keypoints_camera_m[-2] @ T_WC[:3, :3].T + T_WC[:3, 3])) / 0.1
    np.testing.assert_allclose(estimate.velocity_world_mps[kept], velocity[kept], atol=2e-3)
    assert np.isnan(estimate.velocity_world_mps[~kept]).all()
    confidence = np.where(pred.distrusted[-1], 0.0, pred.peak_confidence[-1])
    np.testing.assert_allclose(estimate.confidence, confidence, atol=1e-6)
    np.testing.assert_allclose(estimate.intention_probs, pred.intention_probs[-1], atol=1e-6)
    assert estimate.intention_probs.sum() == pytest.approx(1.0, abs=1e-12)
    assert isinstance(estimate, HumanEstimate) and estimate.source == "agorp" and estimate.track_id == 0


def test_before_t_frames_the_window_is_shorter_not_padded(checkpoints, frames):
    rgb, depth = frames
    perceiver = Perceiver(checkpoints[0], K, T_WC, min_kept_joints=0)
    perceiver.push(0.0, rgb[0], depth[0])
    estimate = perceiver.push(0.1, rgb[1], depth[1])
    pred = predict_window(load_model(checkpoints[0]), rgb[:2], depth[:2], K, T_world_camera=T_WC)
    world = pred.keypoints_camera_m[-1] @ T_WC[:3, :3].T + T_WC[:3, 3]
    np.testing.assert_allclose(estimate.keypoints_world_m, world, atol=1e-4)


def test_stamps_are_sense_times_and_must_increase(checkpoints, frames):
    rgb, depth = frames
    perceiver = Perceiver(checkpoints[0], K, T_WC, min_kept_joints=0)
    assert perceiver.push(12.345, rgb[0], depth[0]).stamp_s == 12.345
    assert perceiver.push(12.4, rgb[1], depth[1]).stamp_s == 12.4
    for stamp in (12.4, 12.0, float("nan")):
        with pytest.raises(AgorpInputError, match="stamp_s"):
            perceiver.push(stamp, rgb[2], depth[2])


def test_uint16_millimetres_equal_float_metres(checkpoints, frames):
    rgb, depth = frames
    mm = np.round(depth[0] * 1000.0).astype(np.uint16)
    a = Perceiver(checkpoints[0], K, T_WC, min_kept_joints=0).push(0.0, rgb[0], mm)
    b = Perceiver(checkpoints[0], K, T_WC, min_kept_joints=0).push(0.0, rgb[0], mm / 1000.0)
    np.testing.assert_allclose(a.keypoints_world_m, b.keypoints_world_m, atol=1e-5)


@pytest.mark.parametrize(
    ("camera_K", "T", "match"),
    [
        (np.where(np.eye(3) == 1, np.nan, K), T_WC, "camera_K.*finite"),
        (K[:2], T_WC, "camera_K must have shape"),
        (np.diag([-100.0, 100.0, 1.0]), T_WC, "fx"),
        (K + np.array([[0, 1.0, 0], [0, 0, 0], [0, 0, 0]]), T_WC, "skew"),
        (K, np.diag([2.0, 2.0, 2.0, 1.0]), "not a rigid transform"),
        (K, np.diag([1.0, 1.0, -1.0, 1.0]), "not a rigid transform"),  # a reflection
        (K, T_WC + np.array([[0, 0, 0, 0]] * 3 + [[0, 0, 1.0, 0]]), "last row"),
        (K, np.full((4, 4), np.inf), "T_world_camera.*finite"),
    ],
)
def test_bad_calibration_fails_at_construction(tmp_path, camera_K, T, match):
    missing = tmp_path / "not_loaded.pt"  # the calibration is checked before the checkpoint is read
    with pytest.raises(AgorpInputError, match=match):
        Perceiver(missing, camera_K, T)
    with pytest.raises(AgorpInputError, match=match):
        DetectionPerceiver(missing, camera_K, T, (128, 96))


def test_bad_frames_and_checkpoints(checkpoints, frames):
    rgb, depth = frames
    with pytest.raises(AgorpInputError, match="no image model"):
        Perceiver(checkpoints[1], K, T_WC)
    perceiver = Perceiver(checkpoints[0], K, T_WC, min_kept_joints=0)
    with pytest.raises(AgorpInputError, match="uint8"):
        perceiver.push(0.0, rgb[0].astype(np.float32), depth[0])
    with pytest.raises(AgorpInputError, match="depth must be"):
        perceiver.push(0.0, rgb[0], depth[0, :10])
    perceiver.push(0.0, rgb[0], depth[0])
    with pytest.raises(AgorpInputError, match="expected 96x128"):
        perceiver.push(0.1, rgb[0, :64], depth[0, :64])


def _detections(g: np.random.Generator, confidence: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    uv = g.uniform([10.0, 10.0], [86.0, 118.0], size=(17, 2))
    return uv, np.full(17, confidence), g.uniform(1.0, 3.0, size=17)


def test_detection_perceiver_equals_recover_sequence_and_differences_velocity(checkpoints):
    g = np.random.default_rng(1)
    dets = [_detections(g, 0.9) for _ in range(3)]
    dets[2][1][[0, 5]] = 0.0  # two joints lost in the newest frame: below the threshold, masked
    stamps = [1.0, 1.1, 1.2]
    # random joints make no skeleton: the OATT's own depths (depth fusion: tests/test_depth_fusion.py)
    perceiver = DetectionPerceiver(checkpoints[1], K, T_WC, (128, 96), fusion=None)
    first = perceiver.push(stamps[0], *dets[0])
    assert np.isnan(first.velocity_world_mps).all()  # one frame: no velocity
    perceiver.push(stamps[1], *dets[1])
    estimate = perceiver.push(stamps[2], *dets[2])
    uv, conf, depth = (np.stack([d[i] for d in dets]) for i in range(3))
    pred = recover_sequence(
        load_model(checkpoints[1]), uv, conf, np.zeros_like(conf), depth, (128, 96), K, fusion=None
    )
    world = pred.keypoints_camera_m @ T_WC[:3, :3].T + T_WC[:3, 3]  # (3, 17, 3)
    np.testing.assert_allclose(estimate.keypoints_world_m, world[-1], atol=1e-4)
    assert estimate.occluded[[0, 5]].all() and not estimate.occluded[[1, 2, 3]].any()
    velocity = (world[-1] - world[-2]) / 0.1
    kept = ~pred.masked[-1] & ~pred.masked[-2]
    np.testing.assert_allclose(estimate.velocity_world_mps[kept], velocity[kept], atol=2e-3)
    assert np.isnan(estimate.velocity_world_mps[~kept]).all() and kept.sum() == 15
    assert estimate.source == "agorp-detections" and estimate.stamp_s == 1.2


def test_detection_perceiver_window_rules(checkpoints):
    g = np.random.default_rng(2)
    perceiver = DetectionPerceiver(checkpoints[0], K, T_WC, (128, 96), max_gap_s=0.5, max_velocity_gap_s=0.2)
    assert perceiver.push(0.0, *_detections(g, 0.0)) is None  # nothing kept: no person seen
    perceiver.push(0.1, *_detections(g, 0.9))
    assert perceiver.frames == 2
    after_gap = perceiver.push(5.0, *_detections(g, 0.9))  # a stale history is dropped
    assert perceiver.frames == 1 and np.isnan(after_gap.velocity_world_mps).all()
    slow = perceiver.push(5.3, *_detections(g, 0.9))  # 0.3 s > max_velocity_gap_s: no velocity
    assert perceiver.frames == 2 and np.isnan(slow.velocity_world_mps).all()
    for _ in range(10):
        perceiver.push(perceiver.last_window.stamps_s[-1] + 0.1, *_detections(g, 0.9))
    assert perceiver.frames == 8
    uv, conf, depth = _detections(g, 0.9)
    uv[3] = np.nan  # a missed joint: confidence 0, masked
    missed = perceiver.push(7.0, uv, conf, depth)
    assert missed.occluded[3] and missed.confidence[3] == 0.0
    with pytest.raises(AgorpInputError, match=r"keypoints_uv_px must be \(17, 2\)"):
        perceiver.push(8.0, uv[:5], conf, depth)
