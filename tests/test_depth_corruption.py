"""Depth corruption of the temporal stage's training windows: each failure mode where it belongs."""

import numpy as np
import pytest
import torch

from agorp.model.oatt import JointObservations
from agorp.training.depth_corruption import DepthCorruption, corrupt_depth


def _window(b=3, t=4, z=2.5):
    v = torch.linspace(0.1, 0.9, 17).expand(b, t, 17)  # joints ordered top to bottom in the image
    uv = torch.stack([torch.full_like(v, 0.5), v], dim=-1)
    obs = JointObservations(uv, torch.ones(b, t, 17), torch.zeros(b, t, 17), torch.full((b, t, 17), z))
    batch = {"keypoints_camera_m": torch.cat([torch.zeros(b, t, 17, 2), torch.full((b, t, 17, 1), z)], -1)}
    return obs, batch


def test_a_static_occluder_covers_the_lower_body_in_front_of_the_person():
    obs, batch = _window()
    only = DepthCorruption(occluder_prob=1.0, front_prob=0.0, back_prob=0.0, invalid_prob=0.0)
    out = corrupt_depth(obs, batch, np.random.default_rng(0), only).depth_m.numpy()
    for n in range(3):
        changed = out[n] != 2.5
        assert changed[:, 16].all() and not changed[:, 5].any()  # ankles hidden, shoulders not
        assert np.all(changed == changed[0])  # the same joints in every frame: a static occluder
        values = np.unique(out[n][changed])
        assert len(values) == 1 and 0.2 <= values[0] <= 2.5 - 0.3
    assert torch.equal(
        corrupt_depth(obs, batch, np.random.default_rng(0), only).depth_m, torch.from_numpy(out)
    )


@pytest.mark.parametrize(
    "mode, check",
    [
        ("front_prob", lambda d: (d >= 0.2).all() and (d <= 2.2).all()),
        ("back_prob", lambda d: (d >= 2.8).all() and (d <= 5.5).all()),
        ("invalid_prob", lambda d: (d == 0.0).all()),
    ],
)
def test_per_joint_modes(mode, check):
    obs, batch = _window()
    config = DepthCorruption(
        **{"occluder_prob": 0.0, "front_prob": 0.0, "back_prob": 0.0, "invalid_prob": 0.0, mode: 1.0}
    )
    out = corrupt_depth(obs, batch, np.random.default_rng(1), config)
    assert check(out.depth_m.numpy())
    assert torch.equal(out.confidence, obs.confidence) and torch.equal(out.uv_norm, obs.uv_norm)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="front_prob"):
        DepthCorruption(front_prob=1.5)
    with pytest.raises(ValueError, match="must not exceed 1"):
        DepthCorruption(front_prob=0.6, back_prob=0.6)
    with pytest.raises(ValueError, match="near_m"):
        DepthCorruption(near_m=0.0)
