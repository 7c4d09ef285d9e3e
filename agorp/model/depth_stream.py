"""Depth stream: a depthwise-separable CNN with the RGB stream's strides and channels.

AGORP Sec. III-B: depth is processed by its own depthwise-separable network that shares no weights
with the RGB stream. Its maps at strides 4, 8, 16 have the channels of the RGB maps at the same
stride, because the cross-modal attention gate sums the two (``F_rgb`` and ``F_d`` are both
H x W x C in the paper).

Input: depth [m] with 0 = invalid (glass, out of range), as the dataset stores it. The network sees
two channels, ``depth / depth_scale_m`` and the validity mask ``depth > 0``, so an invalid pixel is
not mistaken for a surface at 0 m. Blocks are MobileNet-v1 style (3x3 depthwise + BN + ReLU6,
1x1 pointwise + BN + ReLU6); the extra blocks of each stage are residual.
"""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["DepthStream", "DepthwiseSeparable"]


class DepthwiseSeparable(nn.Module):
    """3x3 depthwise conv (stride ``stride``) then 1x1 pointwise conv, each with BN and ReLU6.

    With ``stride == 1`` and equal channels the block is residual.
    """

    def __init__(self, in_channels: int, out_channels: int, stride: int = 1) -> None:
        super().__init__()
        self.residual = stride == 1 and in_channels == out_channels
        self.depthwise = nn.Sequential(
            nn.Conv2d(in_channels, in_channels, 3, stride=stride, padding=1, groups=in_channels, bias=False),
            nn.BatchNorm2d(in_channels),
            nn.ReLU6(inplace=True),
        )
        self.pointwise = nn.Sequential(
            nn.Conv2d(in_channels, out_channels, 1, bias=False),
            nn.BatchNorm2d(out_channels),
            nn.ReLU6(inplace=True),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.pointwise(self.depthwise(x))
        return x + y if self.residual else y


class DepthStream(nn.Module):
    """Depth feature pyramid at strides 4, 8, 16.

    Args:
        channels: output channels at strides 4, 8, 16 (the RGB stream's).
        stem_channels: channels of the stride-2 stem.
        blocks_per_stage: extra residual blocks per stage.
        depth_scale_m: depth normalisation [m].
    """

    def __init__(
        self,
        channels: tuple[int, int, int],
        stem_channels: int = 16,
        blocks_per_stage: tuple[int, int, int] = (1, 2, 2),
        depth_scale_m: float = 4.0,
    ) -> None:
        super().__init__()
        self.depth_scale_m = float(depth_scale_m)
        self.stem = nn.Sequential(
            nn.Conv2d(2, stem_channels, 3, stride=2, padding=1, bias=False),
            nn.BatchNorm2d(stem_channels),
            nn.ReLU6(inplace=True),
        )
        stages = []
        in_channels = stem_channels
        for out_channels, extra in zip(channels, blocks_per_stage, strict=True):
            blocks = [DepthwiseSeparable(in_channels, out_channels, stride=2)]
            blocks += [DepthwiseSeparable(out_channels, out_channels) for _ in range(extra)]
            stages.append(nn.Sequential(*blocks))
            in_channels = out_channels
        self.stages = nn.ModuleList(stages)

    def forward(self, depth_m: torch.Tensor) -> list[torch.Tensor]:
        """(N, 1, H, W) depth [m], 0 = invalid -> maps (N, C_i, H / s, W / s) for s = 4, 8, 16."""
        valid = (depth_m > 0.0).to(depth_m.dtype)
        x = self.stem(torch.cat([depth_m * valid / self.depth_scale_m, valid], dim=1))
        features = []
        for stage in self.stages:
            x = stage(x)
            features.append(x)
        return features
