"""Person crops for the top-down pose stage: box geometry and batched RGB-D cropping in torch.

A person box ``[x, y, w, h]`` [px] (COCO, pixel centres at integer coordinates) becomes a crop
window with the model's aspect ratio: centred on the box, its height ``max(h, w * H/W) * scale``
(``scale`` = :data:`CROP_SCALE` = 1.25, the margin HRNet and ViTPose use) and its width
``height * W/H``, so the person keeps its aspect and is never squeezed. A crop window is
``(cx, cy, ch, cw)``: centre [px] and size [px] in the full image.

:func:`crop_frames` samples it to ``(H, W)`` crop pixels with ``torch.nn.functional.grid_sample``
(bilinear for RGB, nearest for depth and masks, so an invalid depth 0 never blends into valid
depth; outside the image: 0). The map between the two pixel grids is affine:
``u_crop = (u - cx) * W / cw + (W - 1) / 2`` (and ``v`` alike), :func:`to_crop_px` and
:func:`from_crop_px`. With ``flip`` the crop is mirrored (``u_crop -> W - 1 - u_crop``).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = [
    "CROP_SCALE",
    "FLIP_PERMUTATION",
    "crop_frames",
    "crop_windows",
    "from_crop_px",
    "to_crop_px",
]

CROP_SCALE = 1.25
# COCO joint index after a horizontal mirror (left <-> right), in COCO order
FLIP_PERMUTATION = (0, 2, 1, 4, 3, 6, 5, 8, 7, 10, 9, 12, 11, 14, 13, 16, 15)
_MIN_SIDE_PX = 8.0  # a crop window is never smaller than this [px]


def crop_windows(
    boxes_xywh: torch.Tensor, crop_hw: tuple[int, int], scale: float = CROP_SCALE
) -> torch.Tensor:
    """(N, 4) person boxes ``[x, y, w, h]`` [px] -> (N, 4) crop windows ``(cx, cy, ch, cw)`` [px]."""
    H, W = crop_hw
    x, y, w, h = boxes_xywh.unbind(-1)
    cx, cy = x + 0.5 * w, y + 0.5 * h
    ch = (torch.maximum(h, w * (H / W)) * scale).clamp(min=_MIN_SIDE_PX)
    return torch.stack([cx, cy, ch, ch * (W / H)], dim=-1)


def to_crop_px(uv_px: torch.Tensor, windows: torch.Tensor, crop_hw: tuple[int, int]) -> torch.Tensor:
    """(N, K, 2) full-image pixels -> crop pixels of (N, 4) windows ``(cx, cy, ch, cw)``."""
    H, W = crop_hw
    cx, cy, ch, cw = (windows[:, i, None] for i in range(4))
    u = (uv_px[..., 0] - cx) * (W / cw) + 0.5 * (W - 1)
    v = (uv_px[..., 1] - cy) * (H / ch) + 0.5 * (H - 1)
    return torch.stack([u, v], dim=-1)


def from_crop_px(uv_crop: torch.Tensor, windows: torch.Tensor, crop_hw: tuple[int, int]) -> torch.Tensor:
    """(N, K, 2) crop pixels of (N, 4) windows -> full-image pixels (the inverse of :func:`to_crop_px`)."""
    H, W = crop_hw
    cx, cy, ch, cw = (windows[:, i, None] for i in range(4))
    u = (uv_crop[..., 0] - 0.5 * (W - 1)) * (cw / W) + cx
    v = (uv_crop[..., 1] - 0.5 * (H - 1)) * (ch / H) + cy
    return torch.stack([u, v], dim=-1)


def _grid(
    windows: torch.Tensor, image_hw: tuple[int, int], crop_hw: tuple[int, int], flip: torch.Tensor | None
):
    """(N, H, W, 2) grid_sample grid (align_corners=False) of each crop pixel centre in the image."""
    H, W = crop_hw
    ih, iw = image_hw
    dtype, device = windows.dtype, windows.device
    us = torch.arange(W, dtype=dtype, device=device)
    vs = torch.arange(H, dtype=dtype, device=device)
    if flip is not None:
        us = torch.where(flip[:, None], (W - 1) - us[None, :], us[None, :])  # (N, W)
    else:
        us = us[None, :].expand(windows.shape[0], W)
    cx, cy, ch, cw = (windows[:, i, None] for i in range(4))
    u_img = (us - 0.5 * (W - 1)) * (cw / W) + cx  # (N, W) full-image px
    v_img = (vs[None, :] - 0.5 * (H - 1)) * (ch / H) + cy  # (N, H)
    gx = (u_img + 0.5) * (2.0 / iw) - 1.0
    gy = (v_img + 0.5) * (2.0 / ih) - 1.0
    return torch.stack([gx[:, None, :].expand(-1, H, -1), gy[:, :, None].expand(-1, -1, W)], dim=-1)


def crop_frames(
    windows: torch.Tensor,
    crop_hw: tuple[int, int],
    rgb: torch.Tensor,
    nearest: tuple[torch.Tensor, ...] = (),
    flip: torch.Tensor | None = None,
) -> tuple[torch.Tensor, tuple[torch.Tensor, ...]]:
    """Crop (N, 4) windows out of (N, 3, h, w) RGB (bilinear) and (N, C, h, w) maps (nearest).

    Returns the (N, 3, H, W) RGB crops and one (N, C, H, W) crop per map in ``nearest`` (depth [m],
    masks); ``flip`` (N,) bool mirrors those crops horizontally.
    """
    grid = _grid(windows.to(rgb.dtype), tuple(rgb.shape[-2:]), crop_hw, flip)
    rgb_c = F.grid_sample(rgb, grid, mode="bilinear", padding_mode="zeros", align_corners=False)
    maps = tuple(
        F.grid_sample(m, grid.to(m.dtype), mode="nearest", padding_mode="zeros", align_corners=False)
        for m in nearest
    )
    return rgb_c, maps
