"""Person detector on the full RGB-D frame: the first stage of top-down AGORP.

The paper reports person-detection F1 and compares with top-down estimators (HRNet, ViTPose),
which crop each detected person before estimating the pose; it does not say how people are
found. This is a CenterNet-style detector (Zhou et al., "Objects as Points", 2019): one
heatmap of box centres, the box size and the sub-pixel centre offset, all at stride 4 of its
input, from a small depthwise-separable CNN over RGB, depth and the depth-valid mask (so it
finds people from their silhouette in depth as well as their colour), with a two-level top-down
path (stride 16 -> 8 -> 4).

Input: (N, 3, h, w) RGB in [0, 1] and (N, 1, h, w) depth [m] at the detector's input size
(``DetectorConfig.input_height/width``; the frame is resized to it). Boxes are amodal (the whole
body, as if unoccluded), as the dataset labels them, so a partly hidden person's crop still
holds their hidden joints.

Loss (:func:`detector_loss`): the penalty-reduced focal loss on the centre heatmap (alpha 2,
beta 4, normalised by the number of people) plus L1 on the log box size [log heatmap px] and the
centre offset [heatmap px] at each person's centre cell (weights 0.1 and 1, CenterNet's).
Decoding (:func:`decode_detections`): 3x3 max-pool peaks above a score threshold, at most
``max_people``, then box non-maximum suppression at IoU 0.5 (``torchvision.ops.nms``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn
from torchvision.ops import nms

__all__ = [
    "DETECTOR_STRIDE",
    "Detections",
    "PersonDetector",
    "decode_detections",
    "detector_input",
    "detector_loss",
    "nms_xywh",
    "scale_boxes",
]

DETECTOR_STRIDE = 4  # detector input pixels per output cell
SIZE_WEIGHT, OFFSET_WEIGHT = 0.1, 1.0  # CenterNet's loss weights
NMS_IOU = 0.5  # boxes overlapping a better one by more than this are the same person
_DEPTH_SCALE_M = 4.0


def _separable(c_in: int, c_out: int, stride: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(c_in, c_in, 3, stride, 1, groups=c_in, bias=False),
        nn.BatchNorm2d(c_in),
        nn.ReLU(inplace=True),
        nn.Conv2d(c_in, c_out, 1, bias=False),
        nn.BatchNorm2d(c_out),
        nn.ReLU(inplace=True),
    )


class DetectorOutput(NamedTuple):
    """Raw maps at stride 4: ``center_logits`` (N, 1, h, w), ``log_size`` (N, 2, h, w) as
    log(box w, h [heatmap px]), ``offset`` (N, 2, h, w) [heatmap px]."""

    center_logits: torch.Tensor
    log_size: torch.Tensor
    offset: torch.Tensor


class Detections(NamedTuple):
    """Per frame: ``boxes_xywh`` (M, 4) [input px of the *frame* given to :func:`decode_detections`]
    and ``scores`` (M,) in (0, 1), best first."""

    boxes_xywh: torch.Tensor
    scores: torch.Tensor


class PersonDetector(nn.Module):
    """CenterNet-style person detector on RGB-D (see the module docstring)."""

    def __init__(self, width: int = 32) -> None:
        super().__init__()
        c1, c2, c3, c4 = width, 2 * width, 3 * width, 4 * width
        self.stem = nn.Sequential(
            nn.Conv2d(5, c1, 3, 2, 1, bias=False), nn.BatchNorm2d(c1), nn.ReLU(inplace=True)
        )
        self.s4 = nn.Sequential(_separable(c1, c2, 2), _separable(c2, c2, 1))
        self.s8 = nn.Sequential(_separable(c2, c3, 2), _separable(c3, c3, 1))
        self.s16 = nn.Sequential(_separable(c3, c4, 2), _separable(c4, c4, 1), _separable(c4, c4, 1))
        self.lat8 = nn.Conv2d(c3, c4, 1)
        self.lat4 = nn.Conv2d(c2, c4, 1)
        self.fuse = _separable(c4, c4, 1)
        self.center = nn.Sequential(_separable(c4, c4, 1), nn.Conv2d(c4, 1, 1))
        self.size = nn.Sequential(_separable(c4, c4, 1), nn.Conv2d(c4, 4, 1))
        nn.init.constant_(self.center[-1].bias, -math.log((1 - 0.01) / 0.01))  # prior 0.01 (focal loss)

    def forward(self, rgb: torch.Tensor, depth_m: torch.Tensor) -> DetectorOutput:
        """(N, 3, h, w) RGB in [0, 1] and (N, 1, h, w) depth [m] (0 invalid) -> stride-4 maps."""
        valid = (depth_m > 0).to(rgb.dtype)
        x = torch.cat([rgb - 0.5, depth_m / _DEPTH_SCALE_M, valid], dim=1)
        f4 = self.s4(self.stem(x))
        f8 = self.s8(f4)
        f16 = self.s16(f8)
        up8 = self.lat8(f8) + F.interpolate(f16, size=f8.shape[-2:], mode="nearest")
        up4 = self.lat4(f4) + F.interpolate(up8, size=f4.shape[-2:], mode="nearest")
        y = self.fuse(up4)
        size = self.size(y)
        return DetectorOutput(self.center(y), size[:, :2], size[:, 2:])


def detector_input(
    rgb: torch.Tensor, depth_m: torch.Tensor, size_hw: tuple[int, int]
) -> tuple[torch.Tensor, torch.Tensor]:
    """(N, 3, H, W) RGB and (N, 1, H, W) depth [m] resized to the detector's (h, w)."""
    shrink = size_hw[0] < rgb.shape[-2]
    small = F.interpolate(rgb, size=size_hw, mode="bilinear", align_corners=False, antialias=shrink)
    return small.clamp(0.0, 1.0), F.interpolate(depth_m, size=size_hw, mode="nearest-exact")


def scale_boxes(boxes_xywh: torch.Tensor, sx: float, sy: float) -> torch.Tensor:
    """(M, 4) boxes ``[x, y, w, h]`` of an image scaled by (sx, sy), pixel centres at integers."""
    x, y, w, h = boxes_xywh.unbind(-1)
    return torch.stack([(x + 0.5) * sx - 0.5, (y + 0.5) * sy - 0.5, w * sx, h * sy], dim=-1)


def nms_xywh(boxes_xywh: torch.Tensor, scores: torch.Tensor, iou: float) -> torch.Tensor:
    """Indices of the (M, 4) boxes ``[x, y, w, h]`` kept by non-maximum suppression at ``iou``,
    by descending ``scores`` (M,) (``torchvision.ops.nms`` on their corners)."""
    return nms(torch.cat([boxes_xywh[:, :2], boxes_xywh[:, :2] + boxes_xywh[:, 2:]], dim=-1), scores, iou)


def _center_targets(
    boxes: list[torch.Tensor], shape: tuple[int, int], dtype: torch.dtype
) -> tuple[torch.Tensor, list[tuple[int, int, int, torch.Tensor, torch.Tensor]]]:
    """(N, 1, h, w) Gaussian centre targets and, per person, (frame, row, col, log size, offset)."""
    h, w = shape
    target = torch.zeros((len(boxes), 1, h, w), dtype=dtype)
    ys = torch.arange(h, dtype=dtype)[:, None]
    xs = torch.arange(w, dtype=dtype)[None, :]
    cells = []
    for n, frame_boxes in enumerate(boxes):
        for x, y, bw, bh in frame_boxes.tolist():
            cx, cy = (
                (x + 0.5 * bw + 0.5) / DETECTOR_STRIDE - 0.5,
                (y + 0.5 * bh + 0.5) / DETECTOR_STRIDE - 0.5,
            )
            col, row = round(cx), round(cy)
            if not (0 <= col < w and 0 <= row < h):
                continue
            sw, sh = max(bw / DETECTOR_STRIDE, 1.0), max(bh / DETECTOR_STRIDE, 1.0)
            sigma = max(0.15 * math.sqrt(sw * sh), 0.8)
            g = torch.exp(-((xs - col) ** 2 + (ys - row) ** 2) / (2 * sigma**2))
            target[n, 0] = torch.maximum(target[n, 0], g)
            target[n, 0, row, col] = 1.0
            cells.append(
                (
                    n,
                    row,
                    col,
                    torch.tensor([math.log(sw), math.log(sh)], dtype=dtype),
                    torch.tensor([cx - col, cy - row], dtype=dtype),
                )
            )
    return target, cells


def detector_loss(output: DetectorOutput, boxes: list[torch.Tensor]) -> torch.Tensor:
    """CenterNet loss for ``boxes``: per frame an (M, 4) tensor ``[x, y, w, h]`` [detector input px]."""
    logits = output.center_logits
    target, cells = _center_targets(boxes, tuple(logits.shape[-2:]), logits.dtype)
    target = target.to(logits.device)
    p = torch.sigmoid(logits).clamp(1e-4, 1 - 1e-4)
    positive = target.eq(1.0)
    pos_loss = -(torch.log(p) * (1 - p) ** 2)[positive].sum()
    neg_loss = -(torch.log(1 - p) * p**2 * (1 - target) ** 4)[~positive].sum()
    n_people = max(len(cells), 1)
    loss = (pos_loss + neg_loss) / n_people
    if cells:
        idx_n = torch.tensor([c[0] for c in cells])
        idx_r = torch.tensor([c[1] for c in cells])
        idx_c = torch.tensor([c[2] for c in cells])
        size_t = torch.stack([c[3] for c in cells]).to(logits.device)
        off_t = torch.stack([c[4] for c in cells]).to(logits.device)
        size_p = output.log_size[idx_n, :, idx_r, idx_c]
        off_p = output.offset[idx_n, :, idx_r, idx_c]
        loss = loss + SIZE_WEIGHT * F.l1_loss(size_p, size_t) + OFFSET_WEIGHT * F.l1_loss(off_p, off_t)
    return loss


def decode_detections(
    output: DetectorOutput, threshold: float, max_people: int, scale_xy: tuple[float, float] = (1.0, 1.0)
) -> list[Detections]:
    """Boxes of every centre peak (3x3 local maximum) with score >= ``threshold``, per frame.

    ``scale_xy`` = (frame width / detector input width, frame height / detector input height):
    boxes come back in frame pixels (pixel centres at integer coordinates).
    """
    heat = torch.sigmoid(output.center_logits)
    peaks = heat == F.max_pool2d(heat, 3, stride=1, padding=1)
    sx, sy = scale_xy
    result = []
    for n in range(heat.shape[0]):
        scores = torch.where(peaks[n, 0], heat[n, 0], torch.zeros_like(heat[n, 0])).flatten()
        top = torch.topk(scores, min(max_people, scores.numel()))
        keep = top.values >= threshold
        idx, score = top.indices[keep], top.values[keep]
        w = heat.shape[-1]
        row, col = idx // w, idx % w
        off = output.offset[n, :, row, col]
        size = torch.exp(output.log_size[n, :, row, col]) * DETECTOR_STRIDE
        cx = (col + off[0] + 0.5) * DETECTOR_STRIDE - 0.5
        cy = (row + off[1] + 0.5) * DETECTOR_STRIDE - 0.5
        bw, bh = size[0], size[1]
        boxes = scale_boxes(torch.stack([cx - 0.5 * bw, cy - 0.5 * bh, bw, bh], dim=-1), sx, sy)
        keep = nms_xywh(boxes.float(), score.float(), NMS_IOU)  # two centres on one person: keep the better
        result.append(Detections(boxes[keep], score[keep]))
    return result
