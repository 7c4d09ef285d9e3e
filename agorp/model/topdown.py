"""Top-down AGORP on whole frames: detect people, crop each one, run the single-frame half per crop.

Used alike by evaluation (``agorp.evaluation.model_predictor``) and the closed loop
(``agorp.perception.agorp_source``), so both run the same pipeline:

1. :func:`detect_people`: the frame resized to the detector's input, its boxes mapped back to
   frame pixels (``agorp.model.person_detector``).
2. :func:`observe_crops`: each box cropped to the model's input size (``agorp.data.crops``), the
   dual-stream encoder, CMAGs, occlusion and heatmap heads on the crop, and each joint's peak,
   confidence, occlusion probability and measured depth mapped back to frame pixels. These are the
   single-frame observations the OATT reads (in normalised *frame* coordinates, as it was trained).

With the config's ``flip_test`` both steps also look at the mirror image and average (the
detector's centre heatmap and box sizes, the crops' heatmaps and occlusion map).

Frames: (N, 3, H, W) RGB in [0, 1] and (N, 1, H, W) depth [m], 0 = invalid, as tensors.
"""

from __future__ import annotations

from typing import NamedTuple

import torch

from agorp.data.crops import crop_frames, crop_windows, from_crop_px
from agorp.model.agorp_model import AgorpModel, mirror_average, with_mirror_images
from agorp.model.person_detector import Detections, DetectorOutput, decode_detections, detector_input

__all__ = ["CropObservations", "detect_people", "observe_crops"]


class CropObservations(NamedTuple):
    """Single-frame observations of M person crops, in frame pixels.

    Attributes:
        uv_px: (M, 17, 2) joint peaks [frame px]; confidence: (M, 17) in [0, 1];
        occlusion: (M, 17) occlusion probability at each peak; depth_m: (M, 17) measured depth
        at each peak [m], 0 = invalid; windows: (M, 4) crop windows ``(cx, cy, ch, cw)`` [frame px].
    """

    uv_px: torch.Tensor
    confidence: torch.Tensor
    occlusion: torch.Tensor
    depth_m: torch.Tensor
    windows: torch.Tensor


def detect_people(
    model: AgorpModel,
    rgb: torch.Tensor,
    depth_m: torch.Tensor,
    threshold: float | None = None,
    flip: bool | None = None,
) -> list[Detections]:
    """Person boxes per frame [frame px], best first (``threshold`` default: the config's).

    With ``flip`` (default: the config's ``flip_test``) the centre heatmap and box sizes are the
    mean of the frame's and its mirror image's (mirrored back), the centre offsets the frame's."""
    config = model.config.detector
    if config is None or model.person_detector is None:
        raise ValueError(f"model config {model.config.name!r} has no person detector (use the 'crop' config)")
    size = (config.input_height, config.input_width)
    small_rgb, small_depth = detector_input(rgb, depth_m, size)
    flip = model.config.flip_test if flip is None else flip
    with torch.no_grad():
        if flip:
            n = small_rgb.shape[0]
            both = model.person_detector(with_mirror_images(small_rgb), with_mirror_images(small_depth))
            out = DetectorOutput(
                mirror_average(both.center_logits, n), mirror_average(both.log_size, n), both.offset[:n]
            )
        else:
            out = model.person_detector(small_rgb, small_depth)
    scale = (rgb.shape[-1] / size[1], rgb.shape[-2] / size[0])
    return decode_detections(
        out, config.threshold if threshold is None else threshold, config.max_people, scale
    )


def observe_crops(
    model: AgorpModel,
    rgb: torch.Tensor,
    depth_m: torch.Tensor,
    frame_index: torch.Tensor,
    boxes_xywh: torch.Tensor,
) -> CropObservations:
    """Run the single-frame half on each box (M, 4) ``[x, y, w, h]`` of frame ``frame_index`` (M,)."""
    crop_hw = (model.config.image_height, model.config.image_width)
    windows = crop_windows(boxes_xywh.double(), crop_hw).float()
    rgb_c, (depth_c,) = crop_frames(windows, crop_hw, rgb[frame_index], (depth_m[frame_index],))
    with torch.no_grad():
        frames = model.forward_frames(rgb_c, None if model.config.rgb_only else depth_c)
    uv = from_crop_px(frames.peaks_uv_px.double(), windows.double(), crop_hw)
    return CropObservations(
        uv.float(),
        frames.peak_confidence.clamp(0.0, 1.0),
        frames.peak_occlusion,
        frames.peak_depth_m,
        windows,
    )
