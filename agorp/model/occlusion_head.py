"""Occlusion head, AGORP Sec. III-C: per-pixel probability that a body part is present but hidden.

Appended to the third CMAG output (stride 16): two transposed convolutions (kernel 4, stride 2,
padding 1; BN + ReLU between them) upsample by 4 to stride 4, the heatmap resolution (120x160 at
480x640), and a sigmoid gives ``O`` in [0, 1]. The head returns the logits too, so the loss uses a
numerically stable binary cross-entropy. Its target is the dataset's occlusion mask (amodal minus
modal target-person pixels) averaged onto the stride-4 grid (see ``agorp.model.losses``).
"""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["OcclusionHead"]


class OcclusionHead(nn.Module):
    """(N, C, H/16, W/16) fused features -> (N, 1, H/4, W/4) occlusion logits.

    Args:
        in_channels: channels of the third CMAG output.
        hidden_channels: channels between the two transposed convolutions.
    """

    def __init__(self, in_channels: int, hidden_channels: int = 32) -> None:
        super().__init__()
        self.up1 = nn.Sequential(
            nn.ConvTranspose2d(in_channels, hidden_channels, kernel_size=4, stride=2, padding=1, bias=False),
            nn.BatchNorm2d(hidden_channels),
            nn.ReLU(inplace=True),
        )
        self.up2 = nn.ConvTranspose2d(hidden_channels, 1, kernel_size=4, stride=2, padding=1)

    def forward(self, fused_16: torch.Tensor) -> torch.Tensor:
        """Occlusion logits; ``torch.sigmoid`` of them is the probability map ``O``."""
        return self.up2(self.up1(fused_16))
