"""Intention TCN, AGORP Sec. III-E: residual dilated 1-D convolutions over the recovered joints.

Input per frame, by ``IntentionConfig.frame``:

- ``"camera"``: the 17 recovered joints (normalised image coordinates ``(u_n, v_n)`` as in
  ``agorp.model.oatt``, camera z [m]), split into where the person is and what pose they hold, 54
  channels: the joints' offsets from their centroid times the centroid's depth, ``(uv - c_uv) z_c``
  (about metric offsets, up to the constant W / fx), the depth offsets ``z - z_c`` [m], the centroid
  ``c_uv`` and ``z_c / depth_scale_m``.
- ``"robot_base"``: the recovered joints back-projected with each frame's calibration into the
  robot base frame (``agorp.model.camera_window``, z up), expressed in the person's own frame:
  origin at the mid-hip, x forward (the horizontal normal of the hip and shoulder lines), y to the
  person's left, z up. 55 channels: the 17 joints in that frame [m], the robot base's position in
  it [m] and its horizontal distance [m]. Why: intentions are about the robot (approach, leave,
  hand over, reach into the cell) and about the body's own motion; in camera coordinates the same
  motion looks different from every camera and the robot is nowhere (measurements: README, "The
  loop on AGORP").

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

from agorp.model.camera_window import CameraWindow, joints_in_base
from agorp.model.config import NUM_INTENTIONS, NUM_KEYPOINTS, IntentionConfig

__all__ = ["IntentionTCN"]

_L_SHOULDER, _R_SHOULDER, _L_HIP, _R_HIP = 5, 6, 11, 12  # COCO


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
        self.frame = config.frame
        extra = 3 if config.frame == "camera" else 4
        self.lift = nn.Conv1d(3 * NUM_KEYPOINTS + extra, config.channels, 1)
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

    @staticmethod
    def base_features(joints_base_m: torch.Tensor) -> torch.Tensor:
        """(B, T, K, 3) joints in the robot base frame [m] -> (B, T, 3K + 4) person-frame features."""
        b, t, k, _ = joints_base_m.shape
        hip = 0.5 * (joints_base_m[:, :, _L_HIP] + joints_base_m[:, :, _R_HIP])  # (B, T, 3)
        lateral = (
            joints_base_m[:, :, _L_HIP]
            - joints_base_m[:, :, _R_HIP]
            + joints_base_m[:, :, _L_SHOULDER]
            - joints_base_m[:, :, _R_SHOULDER]
        )[..., :2]
        left = lateral / lateral.norm(dim=-1, keepdim=True).clamp_min(1e-6)  # (B, T, 2) horizontal
        forward = torch.stack([left[..., 1], -left[..., 0]], dim=-1)

        def in_person_frame(v: torch.Tensor) -> torch.Tensor:  # (B, T, ..., 3) base-frame vectors
            f = forward.reshape(b, t, *([1] * (v.dim() - 3)), 2)
            l_ = left.reshape(b, t, *([1] * (v.dim() - 3)), 2)
            return torch.stack([(v[..., :2] * f).sum(-1), (v[..., :2] * l_).sum(-1), v[..., 2]], dim=-1)

        joints = in_person_frame(joints_base_m - hip[:, :, None])  # (B, T, K, 3)
        base = in_person_frame(-hip)  # (B, T, 3): where the robot base is, seen from the person
        return torch.cat([joints.reshape(b, t, 3 * k), base, hip[..., :2].norm(dim=-1, keepdim=True)], dim=-1)

    def forward(
        self, uv_norm: torch.Tensor, depth_m: torch.Tensor, camera: CameraWindow | None = None
    ) -> torch.Tensor:
        """(B, T, K, 2) normalised coordinates and (B, T, K) depth [m] -> (B, T, 12) logits;
        ``camera``: the window's calibration, required for ``frame = "robot_base"``."""
        if self.frame == "camera":
            x = self.features(uv_norm, depth_m)
        elif camera is None:
            raise ValueError("IntentionTCN(frame='robot_base') needs the window's camera calibration")
        else:
            x = self.base_features(joints_in_base(uv_norm, depth_m, camera))
        h = self.layers(self.lift(x.transpose(1, 2)))  # (B, C, T)
        return self.classifier(h.transpose(1, 2))
