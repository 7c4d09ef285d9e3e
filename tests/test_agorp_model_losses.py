"""AGORP multi-task loss: each term is zero (or its floor) for a perfect prediction and positive
otherwise; the weights are 1.0 / 0.5 / 0.8 / 0.3; documented normalisations hold."""

from __future__ import annotations

import math

import pytest
import torch

from agorp.model import AgorpOutput, get_config
from agorp.model.config import LossWeights
from agorp.model.coordinates import norm_to_px, px_to_norm, rescale_px
from agorp.model.losses import (
    agorp_loss,
    gaussian_heatmaps,
    intention_loss,
    keypoint_heatmap_loss,
    occlusion_loss,
    temporal_reconstruction_loss,
)

CONFIG = get_config("tiny")  # 64x64 input, 16x16 heatmaps
B, T = 2, 3


def _labels(seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    visibility = torch.randint(0, 3, (B, T, 17), generator=g)
    visibility[0, 0, :3] = torch.tensor([0, 1, 2])
    mask = torch.zeros(B, T, 1, 64, 64)
    mask[..., 16:32, 8:40] = 1.0  # aligned with the 4x4 cells of the stride-4 grid
    return {
        "keypoints_2d": 8.0 + 48.0 * torch.rand(B, T, 17, 2, generator=g),
        "visibility": visibility,
        "occlusion_mask": mask,
        "keypoints_camera_m": 1.0 + 3.0 * torch.rand(B, T, 17, 3, generator=g),
        "intention": torch.randint(0, 12, (B, T), generator=g),
    }


def _perfect_output(labels: dict[str, torch.Tensor]) -> AgorpOutput:
    heatmaps = gaussian_heatmaps(labels["keypoints_2d"], (16, 16), 4, CONFIG.heads.heatmap_sigma_px)
    target = torch.nn.functional.avg_pool2d(labels["occlusion_mask"].reshape(-1, 1, 64, 64), 4).reshape(
        B, T, 1, 16, 16
    )
    logits = (target * 2 - 1) * 40.0
    intention = torch.nn.functional.one_hot(labels["intention"], 12).float() * 40.0
    zeros = torch.zeros(B, T, 17)
    return AgorpOutput(
        heatmaps=heatmaps,
        occlusion_logits=logits,
        occlusion=torch.sigmoid(logits),
        peaks_uv_px=labels["keypoints_2d"],
        peak_confidence=zeros + 1,
        peak_occlusion=zeros,
        peak_depth_m=zeros,
        keep=zeros + 1,
        keypoints_uv_px=labels["keypoints_2d"].clone(),
        depth_m=labels["keypoints_camera_m"][..., 2].clone(),
        intention_logits=intention,
        intention_probs=torch.softmax(intention, -1),
    )


def test_perfect_prediction_scores_zero_and_errors_score_positive():
    labels = _labels()
    perfect = _perfect_output(labels)
    terms = agorp_loss(perfect, labels, CONFIG)
    assert terms.kp == 0 and terms.temp == 0
    assert terms.occ < 1e-6 and terms.intention < 1e-6 and terms.total < 1e-5
    wrong = perfect._replace(
        heatmaps=perfect.heatmaps.roll(2, dims=-1),
        occlusion_logits=-perfect.occlusion_logits,
        keypoints_uv_px=perfect.keypoints_uv_px + 1.0,
        intention_logits=perfect.intention_logits.roll(1, dims=-1),
    )
    bad = agorp_loss(wrong, labels, CONFIG)
    assert bad.kp > 0.1 and bad.occ > 1.0 and bad.temp > 0 and bad.intention > 1.0


def test_weights_are_the_papers():
    w = LossWeights()
    assert (w.kp, w.occ, w.temp, w.intention) == (1.0, 0.5, 0.8, 0.3)
    labels = _labels(1)
    out = _perfect_output(labels)
    out = out._replace(heatmaps=out.heatmaps * 0.5, keypoints_uv_px=out.keypoints_uv_px + 2.0)
    terms = agorp_loss(out, labels, CONFIG)
    expected = 1.0 * terms.kp + 0.5 * terms.occ + 0.8 * terms.temp + 0.3 * terms.intention
    torch.testing.assert_close(terms.total, expected)
    assert terms.kp > 0 and terms.temp > 0


def test_keypoint_loss_counts_visible_joints_only_and_is_normalised():
    labels = _labels()
    perfect = gaussian_heatmaps(labels["keypoints_2d"], (16, 16), 4, 1.5)
    vis = labels["visibility"]
    # errors on occluded / outside joints are not counted
    spoiled = torch.where((vis == 2)[..., None, None], perfect, torch.rand_like(perfect))
    assert keypoint_heatmap_loss(spoiled, labels["keypoints_2d"], vis, 1.5) == 0
    # an all-zero heatmap scores sum(G^2) / (pi sigma^2), about 1 for an interior joint
    kp = torch.tensor([[[30.0, 34.0]]])
    zero = keypoint_heatmap_loss(torch.zeros(1, 1, 16, 16), kp, torch.tensor([[2]]), 2.0)
    assert zero == pytest.approx(1.0, abs=0.01)
    hm = gaussian_heatmaps(kp, (16, 16), 4, 2.0)
    assert float(hm.max()) == pytest.approx(1.0, abs=0.02)
    torch.testing.assert_close(
        keypoint_heatmap_loss(hm * 0.5, kp, torch.tensor([[2]]), 2.0),
        ((hm * 0.5) ** 2).sum() / (math.pi * 4.0),
    )


def test_occlusion_loss_uses_area_averaged_soft_targets():
    mask = torch.zeros(1, 1, 8, 8)
    mask[..., 0:2, 0:4] = 1.0  # the top-left 4x4 cell is half occluded
    logits = torch.zeros(1, 1, 2, 2)
    logits[0, 0, 1, 1] = -50.0
    logits[0, 0, 0, 1] = -50.0
    logits[0, 0, 1, 0] = -50.0
    loss = occlusion_loss(logits, mask)
    assert float(loss) == pytest.approx(math.log(2.0) / 4, rel=1e-5)  # the soft cell's entropy floor


def test_temporal_loss_averages_occluded_and_visible_groups():
    target = torch.full((1, 1, 17, 2), 0.5)
    depth = torch.full((1, 1, 17), 2.0)
    vis = torch.full((1, 1, 17), 2)
    vis[..., :2] = 1
    vis[..., 2] = 0
    pred = target.clone()
    pred[..., 0, 0] += 0.1  # one occluded joint off by 10 % of the width
    pred[..., 2, :] += 0.7  # an outside joint: ignored
    loss = temporal_reconstruction_loss(pred, depth.clone(), target, depth, vis, 0.2)
    assert float(loss) == pytest.approx(0.5 * (0.1 / 2), rel=1e-5)
    deeper = depth.clone()
    deeper[..., 5] += 0.5  # a visible joint 0.5 m off: 0.2 * 0.5 / 14 visible joints
    loss = temporal_reconstruction_loss(target, deeper, target, depth, vis, 0.2)
    assert float(loss) == pytest.approx(0.5 * (0.1 / 14), rel=1e-5)
    assert temporal_reconstruction_loss(target, None, target, depth * 0, vis, 0.2) == 0


def test_intention_loss_is_cross_entropy():
    logits = torch.zeros(2, 4, 12)
    assert float(intention_loss(logits, torch.zeros(2, 4, dtype=torch.long))) == pytest.approx(math.log(12))


def test_coordinate_conventions_round_trip():
    uv = torch.tensor([[-0.5, -0.5], [0.0, 0.0], [639.5, 479.5]])
    torch.testing.assert_close(
        px_to_norm(uv, (480, 640)), torch.tensor([[0.0, 0.0], [0.5 / 640, 0.5 / 480], [1.0, 1.0]])
    )
    torch.testing.assert_close(norm_to_px(px_to_norm(uv, (480, 640)), (480, 640)), uv)
    # a 2x downscale maps pixel centre 1.5 (between pixels 1 and 2) to 0.5
    torch.testing.assert_close(
        rescale_px(torch.tensor([[1.5, 3.5]]), (8, 8), (4, 4)), torch.tensor([[0.5, 1.5]])
    )
