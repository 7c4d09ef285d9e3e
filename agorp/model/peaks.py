"""Heatmap peaks: differentiable sub-pixel peak extraction and sampling of maps at keypoints.

Choice (the paper only says OATT tokens carry "the spatial heatmap peak coordinates" and "the
heatmap confidence score"): a *local* soft-argmax. For each heatmap the hard arg-max picks a
window of ``window x window`` heatmap pixels around it; inside the window the coordinates are the
expectation under ``softmax(beta * H)``. It is differentiable with respect to the heatmap values
in the window (so L_temp trains the heatmaps through the peaks), sub-pixel accurate, and free of
the pull towards the image centre that a global soft-argmax suffers from on flat or multi-modal
maps. The confidence is the heatmap maximum clamped to [0, 1] (the targets are unit-peak
Gaussians, so a well-localised visible joint scores near 1). All operations (arg-max, comparisons,
masked softmax) export to ONNX.

Coordinates: heatmap pixel ``(x, y)`` at stride ``s`` maps to input-image pixel
``u = (x + 0.5) s - 0.5`` (pixel centres at integer coordinates in both grids, COCO style).
"""

from __future__ import annotations

from typing import NamedTuple

import torch
import torch.nn.functional as F

__all__ = ["Peaks", "heatmap_peaks", "heatmap_to_image_px", "image_px_to_heatmap", "sample_at"]


class Peaks(NamedTuple):
    """Single-frame keypoints read off heatmaps.

    Attributes:
        uv_px: (..., K, 2) peak coordinates (u right, v down) [input-image pixels].
        confidence: (..., K) peak value clamped to [0, 1].
    """

    uv_px: torch.Tensor
    confidence: torch.Tensor


def heatmap_to_image_px(xy_hm: torch.Tensor, stride: int) -> torch.Tensor:
    """Heatmap-pixel coordinates -> input-image pixel coordinates (pixel centres at integers)."""
    return (xy_hm + 0.5) * stride - 0.5


def image_px_to_heatmap(uv_px: torch.Tensor, stride: int) -> torch.Tensor:
    """Input-image pixel coordinates -> heatmap-pixel coordinates (inverse of the above)."""
    return (uv_px + 0.5) / stride - 0.5


def heatmap_peaks(heatmaps: torch.Tensor, stride: int, window: int = 5, beta: float = 20.0) -> Peaks:
    """Local soft-argmax peaks of (N, K, h, w) heatmaps at ``stride`` [input px per heatmap px].

    Args:
        heatmaps: (N, K, h, w) heatmaps (unit-peak Gaussian targets).
        stride: input-image pixels per heatmap pixel.
        window: odd side of the soft-argmax window around the arg-max [heatmap px].
        beta: inverse temperature of the softmax inside the window.

    Returns:
        :class:`Peaks` with ``uv_px`` (N, K, 2) [input px] and ``confidence`` (N, K).
    """
    n, k, h, w = heatmaps.shape
    flat = heatmaps.reshape(n, k, h * w)
    peak, index = flat.max(dim=2)  # (N, K)
    iy = torch.div(index, w, rounding_mode="floor")
    ix = index - iy * w
    ys = torch.arange(h, device=heatmaps.device, dtype=heatmaps.dtype)
    xs = torch.arange(w, device=heatmaps.device, dtype=heatmaps.dtype)
    radius = window // 2
    in_x = (xs[None, None, :] - ix[..., None].to(xs.dtype)).abs() <= radius  # (N, K, w)
    in_y = (ys[None, None, :] - iy[..., None].to(ys.dtype)).abs() <= radius  # (N, K, h)
    inside = (in_y[..., :, None] & in_x[..., None, :]).reshape(n, k, h * w)
    logits = (beta * (flat - peak[..., None])).masked_fill(~inside, -1.0e4)
    weights = torch.softmax(logits, dim=2).reshape(n, k, h, w)
    x = (weights.sum(dim=2) * xs).sum(dim=2)
    y = (weights.sum(dim=3) * ys).sum(dim=2)
    uv = heatmap_to_image_px(torch.stack([x, y], dim=-1), stride)
    return Peaks(uv, peak.clamp(0.0, 1.0))


def sample_at(maps: torch.Tensor, uv_px: torch.Tensor, stride: int, mode: str = "bilinear") -> torch.Tensor:
    """Values of (N, C, h, w) maps at (N, K, 2) input-image pixel coordinates -> (N, K, C).

    ``stride`` is input pixels per map pixel (1 for a full-resolution map). Points outside the map
    read 0 (``padding_mode="zeros"``). Use ``mode="nearest"`` for maps where interpolation would mix
    invalid values in (depth with 0 = invalid).
    """
    h, w = maps.shape[-2:]
    xy = image_px_to_heatmap(uv_px, stride)
    grid = torch.stack([(xy[..., 0] + 0.5) / w * 2.0 - 1.0, (xy[..., 1] + 0.5) / h * 2.0 - 1.0], dim=-1)
    sampled = F.grid_sample(maps, grid[:, :, None, :], mode=mode, padding_mode="zeros", align_corners=False)
    return sampled[..., 0].transpose(1, 2)
