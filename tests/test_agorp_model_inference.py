"""Inference API: a checkpoint loads as an eval-mode model with its config; predictions on frames of
another size come back in the original image's pixels (and camera frame with K), equal to running
the model on the resized frames."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_agorp_training import IMAGE_SIZE, SyntheticKeypointSequences, SyntheticSequences

from agorp.errors import AgorpInputError
from agorp.model import AgorpModel, TemporalModel, get_config
from agorp.model.inference import load_model, predict_window, preprocess, recover_sequence
from agorp.training import TrainOptions, train

pytestmark = pytest.mark.slow  # trains or builds models and checkpoints: not in the fast tier

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    config = get_config("tiny")
    full = train(
        TrainOptions(config=config, out_dir=root / "full", epochs=1, progress=False),
        SyntheticSequences(2, 0, config),
        None,
        (64, 64),
    )
    temporal = train(
        TrainOptions(config=config, out_dir=root / "temporal", epochs=1, stage="temporal", progress=False),
        SyntheticKeypointSequences(2, 0),
        None,
        IMAGE_SIZE,
    )
    return full.best_checkpoint, temporal.best_checkpoint


@pytest.mark.slow
def test_load_model_gives_an_eval_model_and_its_config(checkpoints):
    loaded = load_model(checkpoints[0])
    assert isinstance(loaded.model, AgorpModel) and not loaded.model.training
    assert loaded.config == get_config("tiny") and loaded.stage == "full" and loaded.epoch == 1
    temporal = load_model(checkpoints[1])
    assert isinstance(temporal.model, TemporalModel) and temporal.image_size == IMAGE_SIZE
    with pytest.raises(AgorpInputError, match="not found"):
        load_model(checkpoints[0].parent / "nope.pt")


def test_predict_window_maps_back_to_original_pixels(checkpoints):
    loaded = load_model(checkpoints[0])
    g = np.random.default_rng(0)
    rgb = g.integers(0, 256, size=(5, 128, 96, 3), dtype=np.uint8)  # original 128x96, model input 64x64
    depth = g.uniform(0.5, 4.0, size=(5, 128, 96))
    K = np.array([[100.0, 0.0, 47.5], [0.0, 100.0, 63.5], [0.0, 0.0, 1.0]])
    pred = predict_window(loaded, rgb, depth, K)
    x, d = preprocess(rgb, depth, (64, 64))
    with torch.no_grad():
        out = loaded.model(x, d)
    sx, sy = 96 / 64, 128 / 64
    expected = (out.peaks_uv_px[0].double() + 0.5) * torch.tensor([sx, sy], dtype=torch.float64) - 0.5
    np.testing.assert_allclose(pred.peaks_uv_px, expected.numpy(), rtol=0, atol=1e-4)
    expected = (out.keypoints_uv_px[0].double() + 0.5) * torch.tensor([sx, sy], dtype=torch.float64) - 0.5
    np.testing.assert_allclose(pred.keypoints_uv_px, expected.numpy(), rtol=0, atol=1e-4)
    assert pred.image_size == (128, 96) and pred.peaks_uv_px.shape == (5, 17, 2)
    assert pred.masked.dtype == bool and pred.intention_probs.shape == (5, 12)
    np.testing.assert_allclose(pred.intention_probs.sum(-1), 1.0, atol=1e-5)
    cam = pred.keypoints_camera_m
    np.testing.assert_allclose(cam[..., 2], pred.depth_m)
    np.testing.assert_allclose(
        cam[..., 0] / cam[..., 2] * 100.0 + 47.5, pred.keypoints_uv_px[..., 0], atol=1e-6
    )
    with pytest.raises(ValueError, match="exceeds sequence_length"):
        predict_window(loaded, np.zeros((9, 64, 64, 3), np.uint8), np.zeros((9, 64, 64)))


def test_preprocess_keeps_invalid_depth_unmixed():
    depth = np.zeros((1, 8, 8))
    depth[:, :, 4:] = 2.0
    _, d = preprocess(np.zeros((1, 8, 8, 3), np.uint8), depth, (4, 4))
    assert set(np.unique(d.numpy()).tolist()) == {0.0, 2.0}


def test_recover_sequence_on_detections(checkpoints):
    loaded = load_model(checkpoints[1])
    g = np.random.default_rng(1)
    uv = g.uniform(0, 400, size=(8, 17, 2))
    conf = np.full((8, 17), 0.9)
    conf[3, 5] = 0.01
    pred = recover_sequence(loaded, uv, conf, np.zeros((8, 17)), np.full((8, 17), 2.0), IMAGE_SIZE)
    assert pred.masked[3, 5] and pred.masked.sum() == 1
    assert pred.keypoints_uv_px.shape == (8, 17, 2) and pred.occlusion_map is None
    assert np.abs(pred.keypoints_uv_px[~pred.masked] - uv[~pred.masked]).max() < 0.05 * 640  # near the peaks
    full = recover_sequence(
        load_model(checkpoints[0]), uv, conf, np.zeros((8, 17)), np.full((8, 17), 2.0), IMAGE_SIZE
    )
    assert full.keypoints_uv_px.shape == (8, 17, 2)
