"""RGB stream: MobileViT (Mehta & Rastegari, 2022) from timm, features at strides 4, 8 and 16.

AGORP Sec. III-B: a lightweight MobileViT-XS processes the RGB image; its maps at strides 4/8/16
(120x160, 60x80, 30x40 at 480x640) meet the depth stream in the cross-modal attention gates. timm's
``features_only`` model with ``out_indices=(1, 2, 3)`` is truncated after the stride-16 stage, so
the stride-32 stage and the classifier are not built. Input: RGB in [0, 1], normalised here with
the backbone's own mean and std (identity for timm's MobileViT weights).
"""

from __future__ import annotations

import timm
import torch
from torch import nn

from agorp.errors import AgorpInputError
from agorp.model.config import BACKBONE_CHANNELS

__all__ = ["RgbStream"]


class RgbStream(nn.Module):
    """MobileViT feature pyramid.

    Args:
        backbone: timm model name, a key of :data:`agorp.model.config.BACKBONE_CHANNELS`.
        pretrained: load timm's ImageNet weights (downloads them; needs network access).
    """

    def __init__(self, backbone: str = "mobilevit_xs", pretrained: bool = False) -> None:
        super().__init__()
        try:
            self.body = timm.create_model(
                backbone, pretrained=pretrained, features_only=True, out_indices=(1, 2, 3)
            )
        except (OSError, RuntimeError) as e:  # hub download failures surface as these
            raise AgorpInputError(
                f"rgb_backbone {backbone!r}: cannot load pretrained weights ({e}); "
                "set rgb_pretrained=False offline"
            ) from e
        self.channels: tuple[int, int, int] = tuple(self.body.feature_info.channels())
        if self.channels != BACKBONE_CHANNELS[backbone]:
            raise AgorpInputError(
                f"rgb_backbone {backbone!r}: timm reports channels {self.channels}, "
                f"expected {BACKBONE_CHANNELS[backbone]}"
            )
        cfg = self.body.pretrained_cfg
        self.register_buffer(
            "mean", torch.tensor(cfg.get("mean", (0.0, 0.0, 0.0))).view(1, 3, 1, 1), persistent=False
        )
        self.register_buffer(
            "std", torch.tensor(cfg.get("std", (1.0, 1.0, 1.0))).view(1, 3, 1, 1), persistent=False
        )

    def forward(self, rgb: torch.Tensor) -> list[torch.Tensor]:
        """(N, 3, H, W) RGB in [0, 1] -> maps (N, C_i, H / s, W / s) for s = 4, 8, 16."""
        return self.body((rgb - self.mean) / self.std)
