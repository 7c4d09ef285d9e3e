"""The ``crop`` training stage: the single-frame half of AGORP on person crops (top-down).

Each item is one native-size frame (a :class:`SequenceDataset` window of T = 1) with the target's
amodal box. The box becomes a crop window of the config's input size (``agorp.data.crops``); in
training the window is jittered (scale x U(0.85, 1.2), centre shift U(-0.1, 0.1) of its side)
and mirrored with probability 0.5 (left/right joints swapped), all drawn from the batch's
generator, so a run is reproducible and resumes exactly. Validation crops the box as the
runtime does (no jitter, no mirror).

Loss: the paper's single-frame terms with its weights, ``1.0 L_kp + 0.5 L_occ``
(``agorp.model.losses``), on the crop's heatmaps and occlusion map; joints that fall outside the
crop are unlabelled there (v = 0). The OATT and TCN are not trained here: they run on the
full-image coordinates of the crops' peaks and come from a temporal-stage checkpoint
(``--init-temporal``), so the released model holds both halves.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import torch

from agorp.data.crops import FLIP_PERMUTATION, crop_frames, crop_windows, to_crop_px
from agorp.model.agorp_model import AgorpModel
from agorp.model.config import AgorpConfig
from agorp.model.losses import LossTerms, keypoint_heatmap_loss, occlusion_loss

__all__ = ["CropBatch", "crop_batch", "crop_stage_loss"]

SCALE_JITTER = (0.85, 1.2)
SHIFT_JITTER = 0.1  # of the window side
FLIP_PROBABILITY = 0.5


class CropBatch(dict):
    """``rgb`` (N, 3, H, W), ``depth`` (N, 1, H, W) [m], ``occlusion_mask`` (N, 1, H, W),
    ``keypoints_2d`` (N, 17, 2) [crop px], ``visibility`` (N, 17), ``windows`` (N, 4) [image px]."""


def crop_batch(
    batch: Mapping[str, torch.Tensor], crop_hw: tuple[int, int], rng: np.random.Generator | None
) -> CropBatch:
    """Crop a batch of (B, 1, ...) native frames at their targets' boxes; jittered when ``rng``."""
    first = {k: v[:, 0] for k, v in batch.items() if isinstance(v, torch.Tensor) and v.ndim >= 2}
    windows = crop_windows(first["bbox"].double(), crop_hw)
    n = windows.shape[0]
    flip = None
    if rng is not None:
        scale = torch.from_numpy(rng.uniform(*SCALE_JITTER, size=n))
        shift = torch.from_numpy(rng.uniform(-SHIFT_JITTER, SHIFT_JITTER, size=(n, 2)))
        flip = torch.from_numpy(rng.random(n) < FLIP_PROBABILITY)
        windows = torch.stack(
            [
                windows[:, 0] + shift[:, 0] * windows[:, 3],
                windows[:, 1] + shift[:, 1] * windows[:, 2],
                windows[:, 2] * scale,
                windows[:, 3] * scale,
            ],
            dim=-1,
        )
    rgb, (depth, occlusion) = crop_frames(
        windows.float(), crop_hw, first["rgb"], (first["depth"], first["occlusion_mask"]), flip
    )
    uv = to_crop_px(first["keypoints_2d"].double(), windows, crop_hw)
    visibility = first["visibility"].clone()
    if flip is not None:
        H, W = crop_hw
        mirrored = torch.stack([(W - 1) - uv[..., 0], uv[..., 1]], dim=-1)[:, list(FLIP_PERMUTATION)]
        uv = torch.where(flip[:, None, None], mirrored, uv)
        visibility = torch.where(flip[:, None], visibility[:, list(FLIP_PERMUTATION)], visibility)
    H, W = crop_hw
    inside = (uv[..., 0] >= -0.5) & (uv[..., 0] <= W - 0.5) & (uv[..., 1] >= -0.5) & (uv[..., 1] <= H - 0.5)
    visibility = torch.where(inside, visibility, torch.zeros_like(visibility))
    return CropBatch(
        rgb=rgb,
        depth=depth,
        occlusion_mask=occlusion,
        keypoints_2d=uv.float(),
        visibility=visibility,
        windows=windows.float(),
    )


def crop_stage_loss(model: AgorpModel, crops: CropBatch, config: AgorpConfig) -> LossTerms:
    """``1.0 L_kp + 0.5 L_occ`` (the config's weights) of the single-frame stage on ``crops``."""
    frames = model.forward_frames(crops["rgb"], None if config.rgb_only else crops["depth"])
    l_kp = keypoint_heatmap_loss(
        frames.heatmaps, crops["keypoints_2d"], crops["visibility"], config.heads.heatmap_sigma_px
    )
    l_occ = occlusion_loss(frames.occlusion_logits, crops["occlusion_mask"])
    zero = l_kp.new_zeros(())
    w = config.loss
    return LossTerms(w.kp * l_kp + w.occ * l_occ, l_kp, l_occ, zero, zero)
