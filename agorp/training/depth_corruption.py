"""Depth corruption for the temporal stage: the failure modes of a joint's measured depth, added in training.

The depth measured at a joint's heatmap peak is the nearest surface along that pixel's ray, which
is often not the person: an occluder in front (the robot's table under a camera mounted behind
it, a shelf, the arm), the background behind a limb's edge, or no reading at all. The datasets
show these only in the ranges their camera placements produce (no occluder nearer than the
camera clearance); a loop camera above the robot's table sees its edge 0.3 m away in front of a
person's legs, and an OATT trained without such readings places the whole person metres away.
In training windows (never in validation) :func:`corrupt_depth` replaces measured depths with:

- a *static occluder* over the lower body, with probability ``occluder_prob`` per window: every
  joint below a row drawn between the window's mean shoulder and mean ankle height reads one
  depth drawn from ``[near_m, z_min - gap_m]`` (z_min: the nearest true joint of the window), in
  every frame;
- per joint and frame, independently: with ``front_prob`` a surface in front of it, uniform in
  ``[near_m, z - gap_m]``; with ``back_prob`` one behind it, ``z + U(gap_m, far_extra_m)``; with
  ``invalid_prob`` no reading (0).

Confidences and occlusion probabilities are left as the detector gave them: a detector is often
sure of a joint it sees through a gap whose depth reads the occluder. Draws come from the batch's
generator, so a run replays exactly.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Self

import numpy as np
import torch
from pydantic import model_validator

from agorp.errors import invalid_input
from agorp.model.oatt import JointObservations
from robots.config_model import FieldError, PositiveFloat, Probability, config_model

__all__ = ["DepthCorruption", "corrupt_depth"]

_SHOULDERS, _ANKLES = (5, 6), (15, 16)  # COCO


@config_model(invalid_input)
class DepthCorruption:
    """Probabilities and ranges of :func:`corrupt_depth` (probabilities in [0, 1], the three per-joint
    ones summing to at most 1; distances [m], > 0)."""

    occluder_prob: Probability = 0.3
    front_prob: Probability = 0.08
    back_prob: Probability = 0.08
    invalid_prob: Probability = 0.04
    near_m: PositiveFloat = 0.2
    gap_m: PositiveFloat = 0.3
    far_extra_m: PositiveFloat = 3.0

    @model_validator(mode="after")
    def _per_joint_total(self) -> Self:
        if self.front_prob + self.back_prob + self.invalid_prob > 1.0:
            raise FieldError("front_prob", "front_prob + back_prob + invalid_prob must not exceed 1")
        return self


_DEFAULT_CORRUPTION = DepthCorruption()


def corrupt_depth(
    obs: JointObservations,
    batch: Mapping[str, torch.Tensor],
    rng: np.random.Generator,
    config: DepthCorruption = _DEFAULT_CORRUPTION,
) -> JointObservations:
    """``obs`` (B, T, K) with its ``depth_m`` corrupted as the module docstring says; the true
    joint depths are ``batch["keypoints_camera_m"][..., 2]``."""
    depth = obs.depth_m.detach().cpu().numpy().astype(np.float64).copy()
    z = batch["keypoints_camera_m"][..., 2].detach().cpu().numpy().astype(np.float64)
    v = obs.uv_norm[..., 1].detach().cpu().numpy().astype(np.float64)  # image row, normalised
    b, t, k = depth.shape
    c = config
    for n in range(b):
        if rng.random() < c.occluder_prob:
            top, bottom = v[n][:, _SHOULDERS].mean(), v[n][:, _ANKLES].mean()
            cut = rng.uniform(min(top, bottom), max(top, bottom))
            far = z[n].min() - c.gap_m
            if far > c.near_m:
                depth[n][v[n] > cut] = rng.uniform(c.near_m, far)
    u = rng.random((b, t, k))
    front = u < c.front_prob
    back = (u >= c.front_prob) & (u < c.front_prob + c.back_prob)
    invalid = (u >= c.front_prob + c.back_prob) & (u < c.front_prob + c.back_prob + c.invalid_prob)
    span = np.maximum(z - c.gap_m - c.near_m, 0.0)
    depth = np.where(front & (span > 0), c.near_m + span * rng.random((b, t, k)), depth)
    depth = np.where(back, z + rng.uniform(c.gap_m, c.far_extra_m, (b, t, k)), depth)
    depth = np.where(invalid, 0.0, depth)
    return obs._replace(depth_m=torch.from_numpy(depth).to(obs.depth_m.dtype))
