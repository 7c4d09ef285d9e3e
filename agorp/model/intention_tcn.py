"""Intention TCN, AGORP Sec. III-E: residual dilated 1-D convolutions over the recovered joints.

Input per frame: the 17 recovered joints (normalised image coordinates ``(u_n, v_n)`` as in
``agorp.model.oatt``, camera z [m]). Choice (the paper feeds "the joint coordinate sequences"
without saying how they are normalised): each frame is split into where the person is and what
pose they hold, so that the classifier does not memorise image positions. Features, 54 channels:
the joints' offsets from their centroid times the centroid's depth, ``(uv - c_uv) z_c`` (about
metric offsets, up to the constant W / fx: a pose looks the same near and far), the depth offsets
``z - z_c`` [m], the centroid ``c_uv`` and ``z_c / depth_scale_m`` (the position, which matters
for approaching and leaving). On a 4800-frame synthetic set this raised the last-frame validation
accuracy of a TCN trained on true joints from about 0.2 to about 0.33 (12 classes).

A 1x1 convolution lifts the features to ``channels``; three residual layers (Bai et al., 2018
style) follow, each a dilated *causal* convolution (kernel 3, dilations 1, 2, 4: receptive field
15 frames >= T = 8) + ReLU + dropout + 1x1 convolution, added to its input and passed through a
ReLU. A linear layer gives 12 logits per frame and a softmax the probabilities. Choice: causal,
per-frame outputs, so the logits at frame t use frames <= t only and the newest frame of the
window is the current intention; the loss uses every frame's label.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from agorp.model.config import NUM_INTENTIONS, NUM_KEYPOINTS, IntentionConfig

__all__ = ["IntentionTCN"]


class CausalResidualLayer(nn.Module):
    """x + conv1x1(dropout(relu(dilated causal conv(x)))), then ReLU; (B, C, T) -> (B, C, T)."""

    def __init__(self, channels: int, kernel_size: int, dilation: int, dropout: float) -> None:
        super().__init__()
        self.left_pad = (kernel_size - 1) * dilation
        self.conv = nn.Conv1d(channels, channels, kernel_size, dilation=dilation)
        self.mix = nn.Conv1d(channels, channels, 1)
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.conv(F.pad(x, (self.left_pad, 0)))
        return torch.relu(x + self.mix(self.dropout(torch.relu(y))))


class IntentionTCN(nn.Module):
    """Joint sequences -> per-frame intention logits.

    Args:
        config: channels, kernel size, dilations, dropout.
        depth_scale_m: depth normalisation [m].
    """

    def __init__(self, config: IntentionConfig, depth_scale_m: float = 4.0) -> None:
        super().__init__()
        self.depth_scale_m = float(depth_scale_m)
        self.lift = nn.Conv1d(3 * NUM_KEYPOINTS + 3, config.channels, 1)
        self.layers = nn.Sequential(
            *(
                CausalResidualLayer(config.channels, config.kernel_size, d, config.dropout)
                for d in config.dilations
            )
        )
        self.classifier = nn.Linear(config.channels, NUM_INTENTIONS)

    def features(self, uv_norm: torch.Tensor, depth_m: torch.Tensor) -> torch.Tensor:
        """(B, T, K, 2) normalised coordinates, (B, T, K) depth [m] -> (B, T, 3K + 3) features."""
        b, t, k, _ = uv_norm.shape
        centre_uv = uv_norm.mean(dim=2, keepdim=True)  # (B, T, 1, 2)
        centre_z = depth_m.mean(dim=2, keepdim=True)  # (B, T, 1)
        offsets = (uv_norm - centre_uv) * centre_z[..., None]  # (B, T, K, 2), about metres x W / fx
        return torch.cat(
            [
                offsets.reshape(b, t, 2 * k),
                (depth_m - centre_z).reshape(b, t, k),
                centre_uv.reshape(b, t, 2),
                centre_z.reshape(b, t, 1) / self.depth_scale_m,
            ],
            dim=-1,
        )

    def forward(self, uv_norm: torch.Tensor, depth_m: torch.Tensor) -> torch.Tensor:
        """(B, T, K, 2) normalised coordinates and (B, T, K) depth [m] -> (B, T, 12) logits."""
        x = self.features(uv_norm, depth_m).transpose(1, 2)  # (B, 3K + 3, T)
        h = self.layers(self.lift(x))  # (B, C, T)
        return self.classifier(h.transpose(1, 2))
