"""Keypoint heatmap head, AGORP Sec. III-C: 17 heatmaps at stride 4, down-weighted where occluded.

Decoder (the paper does not describe it; this is a light FPN-style choice): each fused map (strides
4, 8, 16) is projected by a 1x1 convolution to ``channels``, bilinearly upsampled to stride 4 and
summed; two 3x3 conv + BN + ReLU layers and a 1x1 convolution (initial weights N(0, 1e-3), so
training starts from near-zero heatmaps) give raw heatmaps ``H_raw`` (N, 17, H/4, W/4). They are
regressed to unit-peak Gaussians (``agorp.model.losses``), so no activation is applied.

Down-weighting (Sec. III-C: the occlusion map "guides the keypoint heatmap decoder by
down-weighting heatmap predictions in highly occluded regions"). Choice: multiplicative,
``H = H_raw * (1 - O)`` per pixel, with ``O`` the occlusion probability at the same stride. A
visible joint lies where ``O`` is near 0 and keeps its peak; a peak inside a predicted occluded
region is scaled towards 0, so its confidence (the peak value) falls below the OATT threshold and
the joint is masked there (Sec. III-D: masking "conditioned on the occlusion map O"). The gradient
flows into ``O`` too (end-to-end).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

__all__ = ["HeatmapHead"]


def _conv_bn_relu(in_channels: int, out_channels: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(in_channels, out_channels, 3, padding=1, bias=False),
        nn.BatchNorm2d(out_channels),
        nn.ReLU(inplace=True),
    )


class HeatmapHead(nn.Module):
    """Fused maps at strides 4/8/16 and the occlusion map -> down-weighted heatmaps.

    Args:
        in_channels: channels of the fused maps at strides 4, 8, 16.
        channels: decoder width.
        num_keypoints: heatmaps produced (17 COCO joints).
    """

    def __init__(
        self, in_channels: tuple[int, int, int], channels: int = 64, num_keypoints: int = 17
    ) -> None:
        super().__init__()
        self.lateral = nn.ModuleList(nn.Conv2d(c, channels, 1) for c in in_channels)
        self.refine = nn.Sequential(_conv_bn_relu(channels, channels), _conv_bn_relu(channels, channels))
        self.out = nn.Conv2d(channels, num_keypoints, 1)
        nn.init.normal_(
            self.out.weight, std=1e-3
        )  # start from near-zero heatmaps (L_kp ~ 1), as in SimpleBaseline
        nn.init.zeros_(self.out.bias)

    def raw(self, fused: list[torch.Tensor]) -> torch.Tensor:
        """(N, 17, H/4, W/4) heatmaps before the occlusion down-weighting."""
        size = fused[0].shape[-2:]
        x = self.lateral[0](fused[0])
        for lateral, f in zip(self.lateral[1:], fused[1:], strict=True):
            x = x + F.interpolate(lateral(f), size=size, mode="bilinear", align_corners=False)
        return self.out(self.refine(x))

    def forward(self, fused: list[torch.Tensor], occlusion: torch.Tensor) -> torch.Tensor:
        """``H = H_raw * (1 - O)``; ``occlusion`` is ``O`` (N, 1, H/4, W/4) in [0, 1]."""
        return self.raw(fused) * (1.0 - occlusion)
