"""Emulated single-frame detector (noise statistics, confidences, displaced occluded joints, depth of
the occluder, determinism, config checks) and the learning-rate schedule (50/80 and 70/80)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_agorp_training import IMAGE_SIZE, SyntheticKeypointSequences
from torch.utils.data import default_collate

from agorp.data.crops import FLIP_PERMUTATION
from agorp.errors import AgorpInputError
from agorp.model.coordinates import norm_to_px
from agorp.training import EmulatedDetector, EmulatedDetectorConfig, make_scheduler, milestones


@pytest.fixture(scope="module")
def batch():
    data = SyntheticKeypointSequences(96, 7)
    batch = default_collate([data[i] for i in range(len(data))])
    batch["visibility"][:16, :, 15:] = 0  # ankles below the image in a sixth of the windows
    batch["keypoints_2d"][:16, :, 15:] = 0.0
    return batch


@pytest.fixture(scope="module")
def emulated(batch):
    obs = EmulatedDetector()(batch, IMAGE_SIZE, np.random.default_rng(0))
    return obs, norm_to_px(obs.uv_norm.double(), IMAGE_SIZE)


def test_deterministic_per_generator(batch, emulated):
    obs, _ = emulated
    again = EmulatedDetector()(batch, IMAGE_SIZE, np.random.default_rng(0))
    other = EmulatedDetector()(batch, IMAGE_SIZE, np.random.default_rng(1))
    assert all(torch.equal(a, b) for a, b in zip(obs, again, strict=True))
    assert not torch.equal(obs.uv_norm, other.uv_norm)
    assert obs.uv_norm.dtype == torch.float32 and tuple(obs.confidence.shape) == (96, 8, 17)


def test_visible_joints_get_pixel_noise_and_high_confidence(batch, emulated):
    obs, uv = emulated
    c = EmulatedDetectorConfig()
    visible = batch["visibility"] == 2
    error = (uv - batch["keypoints_2d"].double())[visible]
    inside = (batch["keypoints_2d"][visible] > 30).all(-1) & (batch["keypoints_2d"][visible] < 450).all(-1)
    std = error[inside].std(dim=0)
    assert torch.allclose(std, torch.full((2,), c.visible_noise_frac * 640, dtype=torch.float64), rtol=0.1)
    conf = obs.confidence[visible]
    low = conf < c.visible_confidence[0]
    assert abs(float(low.float().mean()) - c.visible_low_confidence_prob) < 0.02
    assert conf.max() <= 1.0 and conf[~low].min() >= c.visible_confidence[0]
    assert obs.occlusion[visible].max() <= c.visible_occlusion[1]


def test_visible_depth_is_the_body_surface(batch, emulated):
    obs, _ = emulated
    c = EmulatedDetectorConfig()
    visible = batch["visibility"] == 2
    depth, z = obs.depth_m[visible], batch["keypoints_camera_m"][..., 2][visible]
    valid = depth > 0
    assert abs(1.0 - float(valid.float().mean()) - c.depth_invalid_prob) < 0.015
    offset = (z - depth)[valid]
    assert offset.mean() == pytest.approx(np.mean(c.surface_offset_m), abs=0.005)
    assert offset.min() > c.surface_offset_m[0] - 5 * c.depth_noise_m


def test_occluded_joints_are_displaced_with_low_confidence(batch, emulated):
    obs, uv = emulated
    c = EmulatedDetectorConfig()
    occluded = batch["visibility"] == 1
    conf = obs.confidence[occluded]
    confident = conf > c.occluded_confidence[1]
    assert abs(float(confident.float().mean()) - c.occluded_confident_prob) < 0.03
    assert conf.max() <= c.confident_error[1]
    assert float(obs.confidence[batch["visibility"] == 2].median()) > 2 * float(conf.median())
    error = (uv - batch["keypoints_2d"].double()).norm(dim=-1)[occluded]
    assert float(error.median()) > 5 * EmulatedDetectorConfig().visible_noise_frac * 640
    # about swap_prob of the joints with a left/right partner sit on the partner's label
    partner = batch["keypoints_2d"][:, :, list(FLIP_PERMUTATION)].double()
    has_partner = torch.tensor([i != j for i, j in enumerate(FLIP_PERMUTATION)]).expand_as(occluded)
    near_partner = (uv - partner).norm(dim=-1) < 4 * c.visible_noise_frac * 640
    separated = (batch["keypoints_2d"].double() - partner).norm(dim=-1) > 40
    chosen = occluded & has_partner & separated
    assert abs(float(near_partner[chosen].float().mean()) - c.swap_prob) < 0.04
    assert obs.occlusion[occluded].min() >= c.occluded_occlusion[0]
    # the occluder is in front of the joint, or the depth is invalid
    depth, z = obs.depth_m[occluded], batch["keypoints_camera_m"][..., 2][occluded]
    assert bool(((depth == 0) | (depth < z)).all())
    assert abs(float((depth == 0).float().mean()) - c.occluded_depth_invalid_prob) < 0.04


def test_outside_joints_have_no_confidence_and_everything_stays_in_the_image(batch, emulated):
    obs, uv = emulated
    outside = batch["visibility"] == 0
    assert outside.sum() >= 16 * 8 * 2
    assert obs.confidence[outside].max() <= EmulatedDetectorConfig().outside_confidence[1]
    assert obs.uv_norm.min() >= 0 and obs.uv_norm.max() <= 1


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("visible_confidence", (0.9, 0.5)),
        ("swap_prob", 1.5),
        ("occluded_confidence", (0.0, 1.5)),
        ("displacement_m", -1),
    ],
)
def test_config_rejects_bad_values(field, value):
    with pytest.raises(AgorpInputError, match=field):
        EmulatedDetectorConfig(**{field: value})


def test_schedule_decays_at_50_and_70_of_80():
    assert milestones(80) == (50, 70)
    assert milestones(8) == (5, 7) and milestones(4) == (3, 4) and milestones(1) == (1, 1)
    param = torch.nn.Parameter(torch.zeros(1))
    optimizer = torch.optim.Adam([param], lr=1e-4)
    scheduler = make_scheduler(optimizer, 80)
    lrs = []
    for _ in range(80):
        lrs.append(optimizer.param_groups[0]["lr"])
        optimizer.step()
        scheduler.step()
    assert lrs[:50] == [1e-4] * 50
    assert lrs[50:70] == pytest.approx([1e-5] * 20) and lrs[70:] == pytest.approx([1e-6] * 10)
