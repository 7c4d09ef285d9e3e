"""Image coordinate conventions shared by the model, the losses and the inference API.

Pixel coordinates ``(u, v)``: u right, v down, pixel centres at integer coordinates (COCO, and the
dataset's ``u = fx X / Z + cx``). The image spans ``[-0.5, W - 0.5] x [-0.5, H - 0.5]``.

Normalised coordinates ``(u_n, v_n) = ((u + 0.5) / W, (v + 0.5) / H)`` span [0, 1] over the image
and do not depend on its resolution; the OATT and the TCN work in them.

Resizing an image from ``(H0, W0)`` to ``(H, W)`` maps ``u`` to ``(u + 0.5) W / W0 - 0.5``: the
normalised coordinates of a point are the same in both images.
"""

from __future__ import annotations

import torch

__all__ = ["norm_to_px", "px_to_norm", "rescale_px"]


def px_to_norm(uv_px: torch.Tensor, image_size: tuple[int, int]) -> torch.Tensor:
    """(..., 2) pixel coordinates in an ``image_size = (H, W)`` image -> normalised coordinates."""
    h, w = image_size
    scale = uv_px.new_tensor([w, h])
    return (uv_px + 0.5) / scale


def norm_to_px(uv_norm: torch.Tensor, image_size: tuple[int, int]) -> torch.Tensor:
    """(..., 2) normalised coordinates -> pixel coordinates in an ``image_size = (H, W)`` image."""
    h, w = image_size
    scale = uv_norm.new_tensor([w, h])
    return uv_norm * scale - 0.5


def rescale_px(uv_px: torch.Tensor, from_size: tuple[int, int], to_size: tuple[int, int]) -> torch.Tensor:
    """(..., 2) pixel coordinates in a ``from_size`` image -> the same points in a ``to_size`` image."""
    return norm_to_px(px_to_norm(uv_px, from_size), to_size)
