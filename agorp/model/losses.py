"""AGORP multi-task loss, Sec. III-F: ``1.0 L_kp + 0.5 L_occ + 0.8 L_temp + 0.3 L_int``.

The weights are :class:`agorp.model.config.LossWeights`. Each term, as implemented:

- ``L_kp`` (paper: "mean squared error between predicted and ground-truth keypoint heatmaps
  (restricted to visible joints)"): targets are unit-peak Gaussians, std ``heatmap_sigma_px``
  [heatmap px], centred on each joint's heatmap coordinates; only joints with COCO v = 2 count.
  Normalisation (a choice; the paper gives none): the squared error summed over a heatmap's pixels,
  divided by the energy of a target Gaussian ``pi sigma^2``, averaged over visible joints. This is
  the per-pixel MSE times the constant ``h w / (pi sigma^2)``: it is 0 for a perfect prediction and
  about 1 for an all-zero heatmap, the same scale as the other terms at any resolution.
- ``L_occ`` (binary cross-entropy of the occlusion map): the target is the dataset's 0/1 occlusion
  mask averaged onto the stride-4 grid (area average, so a partly occluded cell has a soft
  target); BCE with logits, averaged over pixels. For a soft target the minimum is that target's
  entropy, not 0.
- ``L_temp`` (paper: "L1 reconstruction loss on the OATT-recovered joint coordinates for masked
  tokens"). Choice: every joint labelled in the image (v >= 1) counts, not only the tokens the model
  masked: restricting it to the model's own masks would reward masking nothing (and the runtime
  uses the recovered value of every joint). To keep the paper's emphasis on recovery, the occluded
  (v = 1) and visible (v = 2) joints are averaged separately and the two means averaged (a group
  that is empty in a batch drops out). Per joint the error is ``|du_n| + |dv_n| +
  temp_depth_per_m * |dz|`` with normalised coordinates (fractions of the image side) and the
  camera z of the joint [m]; the depth term is left out when the model has no depth estimate
  (``no_oatt``). Joints outside the image (v = 0) have no 2-D label and do not count.
- ``L_int``: cross-entropy of the per-frame intention logits against each frame's label.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

import torch
import torch.nn.functional as F

from agorp.model.agorp_model import HEATMAP_STRIDE, AgorpOutput
from agorp.model.config import AgorpConfig, LossWeights
from agorp.model.coordinates import px_to_norm
from agorp.model.peaks import image_px_to_heatmap
from agorp.model.temporal_model import TemporalOutput

__all__ = [
    "LossTerms",
    "agorp_loss",
    "gaussian_heatmaps",
    "intention_loss",
    "keypoint_heatmap_loss",
    "occlusion_loss",
    "temporal_loss",
    "temporal_reconstruction_loss",
]

VISIBLE = 2  # COCO visibility: 2 visible, 1 in the image but occluded, 0 outside the image
OCCLUDED = 1


class LossTerms(NamedTuple):
    """Scalar loss tensors: the weighted ``total`` and each unweighted term."""

    total: torch.Tensor
    kp: torch.Tensor
    occ: torch.Tensor
    temp: torch.Tensor
    intention: torch.Tensor

    def as_floats(self) -> dict[str, float]:
        """Plain floats keyed ``loss``, ``l_kp``, ``l_occ``, ``l_temp``, ``l_int`` (for logs)."""
        return {
            "loss": float(self.total.detach()),
            "l_kp": float(self.kp.detach()),
            "l_occ": float(self.occ.detach()),
            "l_temp": float(self.temp.detach()),
            "l_int": float(self.intention.detach()),
        }


def gaussian_heatmaps(
    keypoints_px: torch.Tensor, heatmap_size: tuple[int, int], stride: int, sigma: float
) -> torch.Tensor:
    """(..., K, 2) input-image pixel coordinates -> (..., K, h, w) unit-peak Gaussian heatmaps."""
    h, w = heatmap_size
    xy = image_px_to_heatmap(keypoints_px, stride)
    ys = torch.arange(h, dtype=xy.dtype, device=xy.device)
    xs = torch.arange(w, dtype=xy.dtype, device=xy.device)
    gx = torch.exp(-((xs - xy[..., 0:1]) ** 2) / (2.0 * sigma**2))  # (..., K, w)
    gy = torch.exp(-((ys - xy[..., 1:2]) ** 2) / (2.0 * sigma**2))  # (..., K, h)
    return gy[..., :, None] * gx[..., None, :]


def keypoint_heatmap_loss(
    heatmaps: torch.Tensor, keypoints_px: torch.Tensor, visibility: torch.Tensor, sigma: float
) -> torch.Tensor:
    """L_kp for (..., K, h, w) heatmaps, (..., K, 2) labels [input px] and (..., K) COCO v."""
    target = gaussian_heatmaps(keypoints_px, tuple(heatmaps.shape[-2:]), HEATMAP_STRIDE, sigma)
    visible = (visibility == VISIBLE).to(heatmaps.dtype)
    per_joint = ((heatmaps - target) ** 2).sum(dim=(-2, -1)) / (math.pi * sigma**2)
    return (per_joint * visible).sum() / visible.sum().clamp(min=1.0)


def occlusion_loss(occlusion_logits: torch.Tensor, occlusion_mask: torch.Tensor) -> torch.Tensor:
    """L_occ for (..., 1, h, w) logits and the (..., 1, H, W) 0/1 mask at input resolution."""
    lead = occlusion_mask.shape[:-3]
    mask = occlusion_mask.reshape(-1, 1, *occlusion_mask.shape[-2:]).to(occlusion_logits.dtype)
    target = F.adaptive_avg_pool2d(mask, tuple(occlusion_logits.shape[-2:])).reshape(
        *lead, 1, *occlusion_logits.shape[-2:]
    )
    return F.binary_cross_entropy_with_logits(occlusion_logits, target)


def temporal_reconstruction_loss(
    uv_norm: torch.Tensor,
    depth_m: torch.Tensor | None,
    target_uv_norm: torch.Tensor,
    target_depth_m: torch.Tensor,
    visibility: torch.Tensor,
    depth_weight_per_m: float,
) -> torch.Tensor:
    """L_temp for (..., K, 2) recovered/target normalised coordinates, (..., K) depths [m], COCO v.

    ``depth_m=None`` leaves the depth term out.
    """
    error = (uv_norm - target_uv_norm).abs().sum(dim=-1)
    if depth_m is not None:
        error = error + depth_weight_per_m * (depth_m - target_depth_m).abs()
    means = []
    for v in (OCCLUDED, VISIBLE):
        selected = (visibility == v).to(error.dtype)
        count = selected.sum()
        means.append(((error * selected).sum() / count.clamp(min=1.0), count > 0))
    present = [m for m, has in means if bool(has)]
    if not present:
        return error.sum() * 0.0
    return torch.stack(present).mean()


def intention_loss(logits: torch.Tensor, intention: torch.Tensor) -> torch.Tensor:
    """L_int for (..., 12) logits and (...) integer labels."""
    return F.cross_entropy(logits.reshape(-1, logits.shape[-1]), intention.reshape(-1).long())


def _weighted(weights: LossWeights, kp, occ, temp, intention) -> LossTerms:
    total = weights.kp * kp + weights.occ * occ + weights.temp * temp + weights.intention * intention
    return LossTerms(total, kp, occ, temp, intention)


def agorp_loss(output: AgorpOutput, batch: Mapping[str, torch.Tensor], config: AgorpConfig) -> LossTerms:
    """The full multi-task loss for a :class:`SequenceDataset` batch (pixels in the model's input).

    ``batch`` needs ``keypoints_2d`` (B, T, 17, 2) [px], ``visibility`` (B, T, 17), ``occlusion_mask``
    (B, T, 1, H, W), ``keypoints_camera_m`` (B, T, 17, 3) and ``intention`` (B, T).
    """
    image_size = (config.image_height, config.image_width)
    keypoints = batch["keypoints_2d"]
    visibility = batch["visibility"]
    kp = keypoint_heatmap_loss(output.heatmaps, keypoints, visibility, config.heads.heatmap_sigma_px)
    occ = occlusion_loss(output.occlusion_logits, batch["occlusion_mask"])
    temp = temporal_reconstruction_loss(
        px_to_norm(output.keypoints_uv_px, image_size),
        None if config.no_oatt else output.depth_m,
        px_to_norm(keypoints, image_size),
        batch["keypoints_camera_m"][..., 2],
        visibility,
        config.loss.temp_depth_per_m,
    )
    intention = intention_loss(output.intention_logits, batch["intention"])
    return _weighted(config.loss, kp, occ, temp, intention)


def temporal_loss(
    output: TemporalOutput,
    batch: Mapping[str, torch.Tensor],
    image_size: tuple[int, int],
    config: AgorpConfig,
) -> LossTerms:
    """``0.8 L_temp + 0.3 L_int`` for the temporal stage (L_kp = L_occ = 0: no image model).

    ``batch`` is a :class:`KeypointSequenceDataset` batch whose ``keypoints_2d`` are pixels of an
    ``image_size = (H, W)`` image.
    """
    temp = temporal_reconstruction_loss(
        output.uv_norm,
        None if config.no_oatt else output.depth_m,
        px_to_norm(batch["keypoints_2d"], image_size),
        batch["keypoints_camera_m"][..., 2],
        batch["visibility"],
        config.loss.temp_depth_per_m,
    )
    intention = intention_loss(output.intention_logits, batch["intention"])
    zero = temp.new_zeros(())
    return _weighted(config.loss, zero, zero, temp, intention)
