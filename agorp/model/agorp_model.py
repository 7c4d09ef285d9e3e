"""The composed AGORP model (Sec. III-A): four stages from an RGB-D window to joints and intention.

1. Dual-stream encoder: MobileViT RGB stream and depthwise-separable depth stream, fused by a
   cross-modal attention gate at strides 4, 8, 16 (``rgb_stream``, ``depth_stream``, ``cmag``).
2. Occlusion head on the stride-16 fusion and the heatmap head on all three, its 17 heatmaps
   down-weighted by the occlusion map (``occlusion_head``, ``heatmap_head``); single-frame peaks by
   a local soft-argmax (``peaks``), the occlusion map and the depth read at each peak.
3. OATT over the T-frame window (``oatt``), 4. intention TCN (``intention_tcn``), together
   :class:`~agorp.model.temporal_model.TemporalModel`.

Forward signature: ``model(rgb, depth_m)`` with ``rgb`` (B, T, 3, H, W) in [0, 1] and ``depth_m``
(B, T, 1, H, W) [m], 0 = invalid (ignored, and may be None, with ``rgb_only``), at the config's
(H, W). Returns :class:`AgorpOutput`. Pixel outputs are in the model's input image; see
``agorp.model.inference`` for the original image.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import torch
from torch import nn

from agorp.data.crops import FLIP_PERMUTATION
from agorp.model.camera_window import CameraWindow
from agorp.model.cmag import CrossModalAttentionGate
from agorp.model.config import NUM_KEYPOINTS, AgorpConfig, HeadConfig
from agorp.model.coordinates import norm_to_px, px_to_norm
from agorp.model.depth_stream import DepthStream
from agorp.model.heatmap_head import HeatmapHead
from agorp.model.oatt import JointObservations
from agorp.model.occlusion_head import OcclusionHead
from agorp.model.peaks import heatmap_peaks, sample_at
from agorp.model.person_detector import PersonDetector
from agorp.model.rgb_stream import RgbStream
from agorp.model.temporal_model import TemporalModel

__all__ = [
    "HEATMAP_STRIDE",
    "AgorpModel",
    "AgorpOutput",
    "FrameOutput",
    "mirror_average",
    "read_peaks",
    "temporal_half",
    "with_mirror_images",
]

HEATMAP_STRIDE = 4  # input pixels per heatmap / occlusion-map pixel


class FrameOutput(NamedTuple):
    """Single-frame stage for N = B*T frames (pixels in the model's input image).

    Attributes:
        heatmaps: (N, 17, H/4, W/4) heatmaps after the occlusion down-weighting.
        occlusion_logits: (N, 1, H/4, W/4) occlusion logits.
        occlusion: (N, 1, H/4, W/4) occlusion probability map O.
        peaks_uv_px: (N, 17, 2) peak coordinates [input px].
        peak_confidence: (N, 17) peak values clamped to [0, 1].
        peak_occlusion: (N, 17) O at each peak (bilinear).
        peak_depth_m: (N, 17) input depth at each peak (nearest pixel) [m], 0 = invalid or rgb_only.
        masks_rgb, masks_depth: three (N, 1, h_s, w_s) CMAG spatial masks each, strides 4, 8, 16.
    """

    heatmaps: torch.Tensor
    occlusion_logits: torch.Tensor
    occlusion: torch.Tensor
    peaks_uv_px: torch.Tensor
    peak_confidence: torch.Tensor
    peak_occlusion: torch.Tensor
    peak_depth_m: torch.Tensor
    masks_rgb: tuple[torch.Tensor, ...]
    masks_depth: tuple[torch.Tensor, ...]


class AgorpOutput(NamedTuple):
    """Everything the model predicts for a (B, T) window (pixels in the model's input image).

    Attributes:
        heatmaps: (B, T, 17, H/4, W/4) down-weighted heatmaps.
        occlusion_logits: (B, T, 1, H/4, W/4) occlusion logits.
        occlusion: (B, T, 1, H/4, W/4) occlusion probability map O.
        peaks_uv_px: (B, T, 17, 2) single-frame peaks [input px].
        peak_confidence: (B, T, 17) peak confidence in [0, 1].
        peak_occlusion: (B, T, 17) O at each peak.
        peak_depth_m: (B, T, 17) depth measured at each peak [m], 0 = invalid.
        keep: (B, T, 17) 1 where the OATT kept the peak, 0 where it masked it (no_oatt: 1).
        keypoints_uv_px: (B, T, 17, 2) OATT-recovered coordinates [input px] (no_oatt: the peaks).
        depth_m: (B, T, 17) recovered camera z [m] (no_oatt: the measured depth).
        intention_logits: (B, T, 12) per-frame intention logits.
        intention_probs: (B, T, 12) their softmax.
    """

    heatmaps: torch.Tensor
    occlusion_logits: torch.Tensor
    occlusion: torch.Tensor
    peaks_uv_px: torch.Tensor
    peak_confidence: torch.Tensor
    peak_occlusion: torch.Tensor
    peak_depth_m: torch.Tensor
    keep: torch.Tensor
    keypoints_uv_px: torch.Tensor
    depth_m: torch.Tensor
    intention_logits: torch.Tensor
    intention_probs: torch.Tensor


class AgorpModel(nn.Module):
    """AGORP: RGB-D window -> heatmaps, occlusion map, recovered 2-D + depth joints, intention."""

    def __init__(self, config: AgorpConfig) -> None:
        super().__init__()
        self.config = config
        channels = config.feature_channels
        self.rgb_stream = RgbStream(config.rgb_backbone, pretrained=config.rgb_pretrained)
        self.depth_stream = (
            None
            if config.rgb_only
            else DepthStream(
                channels, config.depth.stem_channels, config.depth.blocks_per_stage, config.oatt.depth_scale_m
            )
        )
        self.gates = nn.ModuleList(
            CrossModalAttentionGate(
                c,
                reduction=config.heads.se_reduction,
                spatial=not config.no_spatial_attention,
                channel=not config.no_channel_attention,
                rgb_only=config.rgb_only,
            )
            for c in channels
        )
        self.occlusion_head = OcclusionHead(channels[2], config.heads.occlusion_channels)
        self.heatmap_head = HeatmapHead(channels, config.heads.heatmap_channels, NUM_KEYPOINTS)
        self.temporal = TemporalModel(config)
        self.person_detector = None if config.detector is None else PersonDetector(config.detector.width)

    @property
    def image_size(self) -> tuple[int, int]:
        """(H, W) input size [pixels]."""
        return self.config.image_height, self.config.image_width

    def forward_frames(self, rgb: torch.Tensor, depth_m: torch.Tensor | None) -> FrameOutput:
        """Single-frame stage on (N, 3, H, W) RGB in [0, 1] and (N, 1, H, W) depth [m].

        With ``flip_test`` (inference only, not in training mode) the heatmaps and occlusion
        logits are the mean of the frame's and of its mirror image's, mirrored back (left and right
        joints swapped); the CMAG masks are the unmirrored frame's."""
        flip = self.config.flip_test and not self.training
        rgb_in, depth_in = (with_mirror_images(rgb), with_mirror_images(depth_m)) if flip else (rgb, depth_m)
        f_rgb = self.rgb_stream(rgb_in)
        f_depth = self.depth_stream(depth_in) if self.depth_stream is not None else [None, None, None]
        gated = [gate(fr, fd) for gate, fr, fd in zip(self.gates, f_rgb, f_depth, strict=True)]
        fused = [g.fused for g in gated]
        occlusion_logits = self.occlusion_head(fused[2])
        occlusion = torch.sigmoid(occlusion_logits)
        heatmaps = self.heatmap_head(fused, occlusion)
        masks_rgb = tuple(g.mask_rgb for g in gated)
        masks_depth = tuple(g.mask_depth for g in gated)
        if flip:
            n = rgb.shape[0]
            heatmaps = mirror_average(heatmaps, n, FLIP_PERMUTATION)
            occlusion_logits = mirror_average(occlusion_logits, n)
            occlusion = torch.sigmoid(occlusion_logits)
            masks_rgb = tuple(m[:n] for m in masks_rgb)
            masks_depth = tuple(m[:n] for m in masks_depth)
        uv_px, confidence, peak_occlusion, peak_depth = read_peaks(
            heatmaps, occlusion, depth_m if self.depth_stream is not None else None, self.config.heads
        )
        return FrameOutput(
            heatmaps,
            occlusion_logits,
            occlusion,
            uv_px,
            confidence,
            peak_occlusion,
            peak_depth,
            masks_rgb,
            masks_depth,
        )

    def forward(
        self, rgb: torch.Tensor, depth_m: torch.Tensor | None = None, camera: CameraWindow | None = None
    ) -> AgorpOutput:
        """(B, T, 3, H, W) RGB in [0, 1] and (B, T, 1, H, W) depth [m] -> :class:`AgorpOutput`;
        ``camera``: the window's calibration, for a robot-base-frame TCN."""
        if rgb.ndim != 5 or rgb.shape[2] != 3 or tuple(rgb.shape[-2:]) != self.image_size:
            raise ValueError(
                f"rgb must be (B, T, 3, {self.image_size[0]}, {self.image_size[1]}), got {tuple(rgb.shape)}"
            )
        b, t = rgb.shape[:2]
        flat_depth = None
        if self.depth_stream is not None:
            if depth_m is None or tuple(depth_m.shape) != (b, t, 1, *self.image_size):
                got = None if depth_m is None else tuple(depth_m.shape)
                raise ValueError(
                    f"depth_m must be (B, T, 1, H, W) = {(b, t, 1, *self.image_size)}, got {got}"
                )
            flat_depth = depth_m.reshape(b * t, 1, *self.image_size)
        frames = self.forward_frames(rgb.reshape(b * t, 3, *self.image_size), flat_depth)

        def unflat(x: torch.Tensor) -> torch.Tensor:
            return x.reshape(b, t, *x.shape[1:])

        obs = JointObservations(
            px_to_norm(unflat(frames.peaks_uv_px), self.image_size),
            unflat(frames.peak_confidence),
            unflat(frames.peak_occlusion),
            unflat(frames.peak_depth_m),
        )
        temporal = self.temporal(obs, camera)
        peaks_uv_px = unflat(frames.peaks_uv_px)
        if self.temporal.oatt is None:
            keypoints_uv_px = peaks_uv_px  # exactly the peaks, no round trip through normalised coordinates
        else:
            keypoints_uv_px = norm_to_px(temporal.uv_norm, self.image_size)
        return AgorpOutput(
            heatmaps=unflat(frames.heatmaps),
            occlusion_logits=unflat(frames.occlusion_logits),
            occlusion=unflat(frames.occlusion),
            peaks_uv_px=peaks_uv_px,
            peak_confidence=obs.confidence,
            peak_occlusion=obs.occlusion,
            peak_depth_m=obs.depth_m,
            keep=temporal.keep,
            keypoints_uv_px=keypoints_uv_px,
            depth_m=temporal.depth_m,
            intention_logits=temporal.intention_logits,
            intention_probs=temporal.intention_probs,
        )


def with_mirror_images(images: torch.Tensor | None) -> torch.Tensor | None:
    """(N, C, H, W) images followed by their N mirror images (2N, C, H, W); None stays None."""
    return None if images is None else torch.cat([images, images.flip(-1)])


def mirror_average(maps: torch.Tensor, n: int, channels: Sequence[int] | None = None) -> torch.Tensor:
    """Mean of maps (2N, C, h, w) of N frames followed by their N mirror images: the second half
    mirrored back, its channels reordered by ``channels`` (the mirror's channel of each channel,
    e.g. :data:`FLIP_PERMUTATION` for joint heatmaps; None: unchanged)."""
    mirrored = maps[n:].flip(-1)
    if channels is not None:
        mirrored = mirrored[:, list(channels)]
    return 0.5 * (maps[:n] + mirrored)


def read_peaks(
    heatmaps: torch.Tensor, occlusion: torch.Tensor, depth_m: torch.Tensor | None, heads: HeadConfig
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Peaks (N, 17, 2) [input px] and their confidence, occlusion and depth [m] (N, 17) (0 without
    ``depth_m``) of (N, 17, h, w) heatmaps and the (N, 1, h, w) occlusion map."""
    uv_px, confidence = heatmap_peaks(heatmaps, HEATMAP_STRIDE, heads.peak_window, heads.peak_beta)
    peak_occlusion = sample_at(occlusion, uv_px, HEATMAP_STRIDE)[..., 0]
    if depth_m is not None:
        peak_depth = sample_at(depth_m, uv_px.detach(), 1, mode="nearest")[..., 0]
    else:
        peak_depth = torch.zeros_like(confidence)
    return uv_px, confidence, peak_occlusion, peak_depth


def temporal_half(model: nn.Module) -> nn.Module:
    """The OATT + TCN of ``model``: a full model's ``temporal``, or a temporal-stage ``model`` itself."""
    return model.temporal if isinstance(model, AgorpModel) else model
