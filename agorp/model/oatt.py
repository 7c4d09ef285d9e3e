"""Occlusion-Aware Temporal Transformer (OATT), AGORP Sec. III-D.

Input: for T frames x K = 17 joints, what the single-frame stage saw (:class:`JointObservations`):
the heatmap peak (normalised image coordinates), its confidence, the occlusion map at the peak,
and the depth measured at the peak. Output: every joint's image coordinates and its depth (camera
z) for every frame, occluded joints included (the depth output goes beyond the paper, so that a
hidden joint is recovered in 3-D).

Tokens (Sec. III-D: "concatenating the spatial heatmap peak coordinates, the heatmap confidence
score, and a learned positional encoding [...] of the joint and its temporal index"). Each token
is ``content + joint_encoding[k] + time_encoding[t]`` (width D), where ``content`` is a two-layer
MLP of the features ``(u, v, c, o, z / depth_scale, z_valid)``; summing a learned encoding is the
same as concatenating it and projecting. ``o`` and ``z`` are this implementation's additions: the
paper's OATT is told by the occlusion map which joints are degraded, and depth lets it regress z.

Masking (Sec. III-D: joints whose confidence falls below a learnable threshold theta become a
learned [MASK] embedding). Choice for learning a hard threshold: a straight-through estimator.
``theta = sigmoid(theta_logit)``; the forward pass uses the hard gate ``h = [c >= theta]``
exactly; the backward pass uses the gradient of ``sigmoid((c - theta) / tau)``, so theta moves
towards the cut-off that lowers the loss. A masked token's content is the [MASK] embedding
(``zero_mask``: zeros, the ablation); its joint and time encodings are kept, so a masked token
knows which joint at which time it stands for, and that is what it attends with.

Layers (L of them, pre-norm, each: cross-attention, self-attention, feed-forward):

- cross-attention: visible tokens are the queries, all T*K tokens (visible and masked) the keys and
  values ("visible joint tokens serve as queries attending over all tokens"); masked tokens are
  not updated by this sublayer (their residual update is multiplied by the gate);
- self-attention over all T*K tokens, every token a query, so masked joints gather information
  from visible neighbours in their own frame and from adjacent frames ("incorporate information
  from temporally adjacent frames");
- a feed-forward block.

Head: an MLP from each final token to a residual and an absolute estimate. A kept token refines its
own peak, ``uv = uv_peak + delta_uv`` (``kept_joints="pass"``: ``uv = uv_peak``, only masked joints
are recovered); a masked token regresses ``uv`` absolutely ("replaces masked token embeddings with
predicted joint coordinates"; ``masked_joints="from_last_kept"``: as a displacement of the same
joint's newest kept observation in the window, where there is one; ``masked_joints="gated"``: a
blend ``g uv_peak + (1 - g) uv_abs`` of the masked observation and the absolute regression, the
weight ``g`` in (0, 1) from a small MLP over the final token and the observation's own feature
embedding, so the model can keep a low-confidence guess that the context confirms; the token itself
is still the [MASK] embedding). Depth likewise: measured depth + residual
where the token is kept and its depth valid, an absolute regression otherwise. Depth [m] = camera
z of the joint centre (OpenCV camera frame), not the surface depth the sensor sees.

Coordinates: normalised, ``u_n = (u + 0.5) / W``, ``v_n = (v + 0.5) / H`` for pixel coordinates
``(u, v)`` with pixel centres at integers; (0, 0) is the top-left corner of the image, (1, 1) the
bottom-right, so the OATT does not depend on the input resolution.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
from torch import nn

from agorp.model.config import NUM_KEYPOINTS, OattConfig

__all__ = ["JointObservations", "OattOutput", "OcclusionAwareTemporalTransformer", "TokenEmbedding"]

NUM_FEATURES = 6  # u_n, v_n, confidence, occlusion, depth / scale, depth valid


class JointObservations(NamedTuple):
    """What the single-frame stage reports for a window of frames.

    Attributes:
        uv_norm: (B, T, K, 2) peak coordinates, normalised (see module docstring).
        confidence: (B, T, K) peak confidence in [0, 1].
        occlusion: (B, T, K) occlusion probability at the peak in [0, 1].
        depth_m: (B, T, K) depth measured at the peak [m], 0 = invalid.
    """

    uv_norm: torch.Tensor
    confidence: torch.Tensor
    occlusion: torch.Tensor
    depth_m: torch.Tensor


class OattOutput(NamedTuple):
    """Recovered joints.

    Attributes:
        uv_norm: (B, T, K, 2) recovered coordinates, normalised.
        depth_m: (B, T, K) recovered camera z [m].
        keep: (B, T, K) 1 where the token kept its observation, 0 where it became [MASK] (the
            forward value is exactly 0/1; its gradient is the sigmoid surrogate's).
    """

    uv_norm: torch.Tensor
    depth_m: torch.Tensor
    keep: torch.Tensor


class TokenEmbedding(nn.Module):
    """Features -> tokens, with the learnable threshold and the [MASK] substitution."""

    def __init__(self, config: OattConfig, sequence_length: int, zero_mask: bool, use_depth: bool) -> None:
        super().__init__()
        d = config.width
        self.depth_scale_m = config.depth_scale_m
        self.temperature = config.threshold_temperature
        self.use_depth = use_depth
        self.features = nn.Sequential(nn.Linear(NUM_FEATURES, d), nn.GELU(), nn.Linear(d, d))
        self.threshold_logit = nn.Parameter(
            torch.tensor(math.log(config.threshold_init / (1 - config.threshold_init)))
        )
        self.mask_token = None if zero_mask else nn.Parameter(torch.randn(d) * 0.02)
        self.joint_encoding = nn.Parameter(torch.randn(NUM_KEYPOINTS, d) * 0.02)
        self.time_encoding = nn.Parameter(torch.randn(sequence_length, d) * 0.02)

    @property
    def threshold(self) -> torch.Tensor:
        """theta in (0, 1): joints with confidence below it are masked."""
        return torch.sigmoid(self.threshold_logit)

    def keep_gate(self, confidence: torch.Tensor) -> torch.Tensor:
        """(..., K) hard gate [c >= theta] in the forward pass, sigmoid((c - theta) / tau) gradient."""
        soft = torch.sigmoid((confidence - self.threshold) / self.temperature)
        hard = (confidence >= self.threshold).to(confidence.dtype)
        return hard + (soft - soft.detach())

    def depth_features(self, obs: JointObservations) -> tuple[torch.Tensor, torch.Tensor]:
        """(depth / scale, valid), both (B, T, K); zeros when the model does not use depth."""
        if not self.use_depth:
            zeros = torch.zeros_like(obs.confidence)
            return zeros, zeros
        valid = (obs.depth_m > 0.0).to(obs.depth_m.dtype)
        return obs.depth_m * valid / self.depth_scale_m, valid

    def observed(self, obs: JointObservations) -> torch.Tensor:
        """(B, T, K, D) embedding of every joint's observation features, before masking."""
        z, valid = self.depth_features(obs)
        feats = torch.cat(
            [
                obs.uv_norm,
                obs.confidence[..., None],
                obs.occlusion[..., None],
                z[..., None],
                valid[..., None],
            ],
            dim=-1,
        )
        return self.features(feats)

    def content(
        self, obs: JointObservations, observed: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Token contents (B, T, K, D) after masking, and the keep gate (B, T, K); ``observed`` is
        :meth:`observed` of ``obs`` when the caller has it already."""
        keep = self.keep_gate(obs.confidence)
        content = keep[..., None] * (self.observed(obs) if observed is None else observed)
        if self.mask_token is not None:
            content = content + (1.0 - keep[..., None]) * self.mask_token
        return content, keep

    def forward(
        self, obs: JointObservations, observed: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Tokens (B, T, K, D) with joint and time encodings, and the keep gate (B, T, K).

        A window shorter than the configured T uses the last time encodings, so the newest frame
        always has the same encoding. ``observed``: as for :meth:`content`.
        """
        content, keep = self.content(obs, observed)
        t = content.shape[1]
        if t > self.time_encoding.shape[0]:
            raise ValueError(
                f"OATT window of {t} frames exceeds sequence_length {self.time_encoding.shape[0]}"
            )
        tokens = content + self.joint_encoding[None, None] + self.time_encoding[-t:][None, :, None]
        return tokens, keep


class OattLayer(nn.Module):
    """Cross-attention (visible queries over all tokens), self-attention, feed-forward; pre-norm.

    Dropout acts on each sublayer's output (as in timm's ViT, not on the attention weights).
    """

    def __init__(self, width: int, heads: int, ffn_multiple: int, dropout: float) -> None:
        super().__init__()
        self.norm_cross = nn.LayerNorm(width)
        self.cross = nn.MultiheadAttention(width, heads, batch_first=True)
        self.norm_self = nn.LayerNorm(width)
        self.self_attn = nn.MultiheadAttention(width, heads, batch_first=True)
        self.norm_ffn = nn.LayerNorm(width)
        self.ffn = nn.Sequential(
            nn.Linear(width, ffn_multiple * width),
            nn.GELU(),
            nn.Dropout(dropout),
            nn.Linear(ffn_multiple * width, width),
        )
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor, keep: torch.Tensor) -> torch.Tensor:
        """x (B, N, D) tokens, keep (B, N) gate; returns updated tokens."""
        h = self.norm_cross(x)
        update, _ = self.cross(h, h, h, need_weights=False)
        x = x + keep[..., None] * self.dropout(update)
        h = self.norm_self(x)
        update, _ = self.self_attn(h, h, h, need_weights=False)
        x = x + self.dropout(update)
        return x + self.dropout(self.ffn(self.norm_ffn(x)))


class OcclusionAwareTemporalTransformer(nn.Module):
    """OATT over a (B, T, K) window of joint observations.

    Args:
        config: sizes, threshold and depth settings.
        sequence_length: T, frames in the window.
        zero_mask: masked tokens carry zeros instead of a learned [MASK] embedding (ablation).
        use_depth: tokens see the measured depth (False for the ``rgb_only`` ablation).
    """

    def __init__(
        self, config: OattConfig, sequence_length: int, zero_mask: bool = False, use_depth: bool = True
    ) -> None:
        super().__init__()
        self.config = config
        self.embedding = TokenEmbedding(config, sequence_length, zero_mask=zero_mask, use_depth=use_depth)
        self.layers = nn.ModuleList(
            OattLayer(config.width, config.heads, config.ffn_multiple, config.dropout)
            for _ in range(config.layers)
        )
        self.norm = nn.LayerNorm(config.width)
        # outputs: residual (du, dv), absolute (u, v), residual dz, absolute z (depth / scale)
        self.head = nn.Sequential(
            nn.Linear(config.width, config.width), nn.GELU(), nn.Linear(config.width, 6)
        )
        final = self.head[-1]  # small initial outputs: residuals near 0, absolute estimates near their biases
        nn.init.normal_(final.weight, std=1e-3)
        with torch.no_grad():
            final.bias.copy_(
                torch.tensor([0.0, 0.0, 0.5, 0.5, 0.0, config.default_depth_m / config.depth_scale_m])
            )
        # masked_joints="gated": the logit of g from [final token, observation embedding]
        self.observation_gate = (
            nn.Sequential(nn.Linear(2 * config.width, config.width), nn.GELU(), nn.Linear(config.width, 1))
            if config.masked_joints == "gated"
            else None
        )

    def forward(self, obs: JointObservations) -> OattOutput:
        """Recover (B, T, K) joints from observations; see the module docstring."""
        b, t, k = obs.confidence.shape
        observed = self.embedding.observed(obs)  # (B, T, K, D): the tokens' and the gate's input
        tokens, keep = self.embedding(obs, observed)
        x = tokens.reshape(b, t * k, -1)
        keep_flat = keep.reshape(b, t * k)
        for layer in self.layers:
            x = layer(x, keep_flat)
        final = self.norm(x)
        out = self.head(final).reshape(b, t, k, 6)
        keep_uv = keep[..., None]
        kept_uv = obs.uv_norm if self.config.kept_joints == "pass" else obs.uv_norm + out[..., 0:2]
        masked_uv, masked_z = out[..., 2:4], out[..., 5]
        z_meas, valid = self.embedding.depth_features(obs)
        if self.config.masked_joints == "from_last_kept":
            # the residual outputs, unused by a masked token otherwise, displace the newest kept
            # observation of the same joint; no anchor in the window: the absolute regression
            uv_anchor, has_uv = _last_kept(obs.uv_norm, keep.detach() > 0.5)
            z_anchor, has_z = _last_kept(z_meas[..., None], (keep.detach() * valid) > 0.5)
            masked_uv = torch.where(has_uv[..., None], uv_anchor + out[..., 0:2], masked_uv)
            masked_z = torch.where(has_z, z_anchor[..., 0] + out[..., 4], masked_z)
        if self.observation_gate is not None:
            features = torch.cat([final.reshape(b, t, k, -1), observed], dim=-1)
            g = torch.sigmoid(self.observation_gate(features))  # (B, T, K, 1)
            masked_uv = g * obs.uv_norm + (1.0 - g) * masked_uv
        uv = keep_uv * kept_uv + (1.0 - keep_uv) * masked_uv
        use_measured = keep * valid
        scale = self.config.depth_scale_m
        depth = use_measured * (z_meas + out[..., 4]) * scale + (1.0 - use_measured) * masked_z * scale
        return OattOutput(uv, depth, keep)


def _last_kept(values: torch.Tensor, kept: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """For (B, T, K, C) `values` and a (B, T, K) boolean `kept`: the value of the newest kept
    frame at or before each frame, (B, T, K, C), and whether there is one, (B, T, K)."""
    anchors, found = [], []
    last = torch.zeros_like(values[:, 0])
    seen = torch.zeros_like(kept[:, 0])
    for i in range(values.shape[1]):
        last = torch.where(kept[:, i, :, None], values[:, i], last)
        seen = seen | kept[:, i]
        anchors.append(last)
        found.append(seen)
    return torch.stack(anchors, dim=1), torch.stack(found, dim=1)
