"""Cross-Modal Attention Gate (CMAG), AGORP Sec. III-B.

Given ``F_rgb`` and ``F_d`` (N, C, H, W) at one scale:

1. Spatial masks. A 7x1 convolution (7 rows, 1 column, "same" padding) on the channel
   concatenation ``[F_rgb, F_d]`` (2C channels) gives two maps; a sigmoid turns them into
   ``M_rgb`` and ``M_d`` (N, 1, H, W) in (0, 1).
2. Channel weights. Squeeze-and-excitation (Hu et al., 2018) over the spatially gated features:
   global average pooling of ``[M_rgb * F_rgb, M_d * F_d]`` (2C values), a bottleneck MLP
   (2C -> 2C / r -> 2C, ReLU) and a sigmoid give ``v_rgb`` and ``v_d`` (N, C). Choice: the
   excitation is computed jointly over both streams (the paper says "over the spatially
   re-weighted features" without saying whether per stream), so each modality's channel weights
   can respond to the other modality's evidence; this is the cross-modal reading of the gate.
3. Fusion: ``F = v_rgb * (M_rgb * F_rgb) + v_d * (M_d * F_d)``.

Switches: ``spatial=False`` makes both masks identically 1 and builds no 7x1 convolution;
``channel=False`` makes both channel weights 1 and builds no SE layers; with both off the gate is
``F_rgb + F_d`` (the "no attention" baseline of Table III). ``rgb_only=True`` gates a single stream:
the 7x1 convolution sees ``F_rgb`` alone and ``F = v_rgb * (M_rgb * F_rgb)``.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import nn

__all__ = ["CrossModalAttentionGate", "GateOutput"]


class GateOutput(NamedTuple):
    """CMAG result at one scale.

    Attributes:
        fused: (N, C, H, W) fused features.
        mask_rgb: (N, 1, H, W) spatial mask of the RGB stream in [0, 1].
        mask_depth: (N, 1, H, W) spatial mask of the depth stream (zeros when ``rgb_only``).
        weight_rgb: (N, C) channel weights of the RGB stream in [0, 1].
        weight_depth: (N, C) channel weights of the depth stream (zeros when ``rgb_only``).
    """

    fused: torch.Tensor
    mask_rgb: torch.Tensor
    mask_depth: torch.Tensor
    weight_rgb: torch.Tensor
    weight_depth: torch.Tensor


class CrossModalAttentionGate(nn.Module):
    """Spatial (7x1 conv + sigmoid) then channel (SE) gating of two streams, summed.

    Args:
        channels: C, channels of each stream at this scale.
        reduction: SE bottleneck ratio r.
        spatial: build the spatial masks (False: masks are 1).
        channel: build the SE channel weights (False: weights are 1).
        rgb_only: gate only the RGB stream (no depth input).
    """

    def __init__(
        self,
        channels: int,
        reduction: int = 4,
        spatial: bool = True,
        channel: bool = True,
        rgb_only: bool = False,
    ) -> None:
        super().__init__()
        self.channels = channels
        self.streams = 1 if rgb_only else 2
        width = self.streams * channels
        self.spatial = nn.Conv2d(width, self.streams, kernel_size=(7, 1), padding=(3, 0)) if spatial else None
        if channel:
            hidden = max(1, width // reduction)
            self.excitation = nn.Sequential(
                nn.Linear(width, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, width)
            )
        else:
            self.excitation = None

    def forward(self, f_rgb: torch.Tensor, f_depth: torch.Tensor | None = None) -> GateOutput:
        """Fuse (N, C, H, W) maps; ``f_depth`` is required unless the gate is ``rgb_only``."""
        streams = [f_rgb] if self.streams == 1 else [f_rgb, f_depth]
        n, _, h, w = f_rgb.shape
        if self.spatial is not None:
            masks = torch.sigmoid(self.spatial(torch.cat(streams, dim=1)))  # (N, S, H, W)
        else:
            masks = f_rgb.new_ones(n, self.streams, h, w)
        gated = [m * f for m, f in zip(masks.split(1, dim=1), streams, strict=True)]
        if self.excitation is not None:
            squeezed = torch.cat([g.mean(dim=(2, 3)) for g in gated], dim=1)  # (N, S*C)
            weights = torch.sigmoid(self.excitation(squeezed))
        else:
            weights = f_rgb.new_ones(n, self.streams * self.channels)
        weights = weights.split(self.channels, dim=1)
        fused = gated[0] * weights[0][:, :, None, None]
        if self.streams == 2:
            fused = fused + gated[1] * weights[1][:, :, None, None]
            return GateOutput(fused, masks[:, :1], masks[:, 1:], weights[0], weights[1])
        zeros_mask = torch.zeros_like(masks)
        return GateOutput(fused, masks, zeros_mask, weights[0], torch.zeros_like(weights[0]))
