"""The ``detector`` training stage: the top-down model's full-frame person detector.

Each item is one native-size frame (a :class:`SequenceDataset` window of T = 1) with the amodal
boxes of the target and of the second person where there is one (``bbox``, ``other_bbox``). The
frame is resized to the detector's input (RGB bilinear with antialiasing, depth nearest, as
:func:`detector_input` does at run time) and mirrored with probability 0.5 in training (drawn
from the batch's generator). Loss: ``agorp.model.person_detector.detector_loss``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import torch

from agorp.model.agorp_model import AgorpModel
from agorp.model.losses import LossTerms
from agorp.model.person_detector import detector_input, detector_loss, scale_boxes

__all__ = ["detector_stage_loss"]


def detector_stage_loss(
    model: AgorpModel, batch: Mapping[str, torch.Tensor], rng: np.random.Generator | None
) -> LossTerms:
    """The detector's loss on a batch of (B, 1, ...) native frames (mirrored at random when ``rng``)."""
    config = model.config.detector
    rgb, depth = batch["rgb"][:, 0], batch["depth"][:, 0]
    H, W = rgb.shape[-2:]
    size = (config.input_height, config.input_width)
    rgb, depth = detector_input(rgb, depth, size)
    sx, sy = config.input_width / W, config.input_height / H
    flip = rng.random(rgb.shape[0]) < 0.5 if rng is not None else np.zeros(rgb.shape[0], dtype=bool)
    boxes = []
    for n in range(rgb.shape[0]):
        frame = [batch["bbox"][n, 0]]
        if "other_bbox" in batch and torch.isfinite(batch["other_bbox"][n, 0]).all():
            frame.append(batch["other_bbox"][n, 0])
        b = scale_boxes(torch.stack(frame).double(), sx, sy)
        b = b[(b[:, 2] > 0) & (b[:, 3] > 0)]
        if flip[n]:
            b[:, 0] = size[1] - b[:, 0] - b[:, 2] - 1.0
        boxes.append(b)
    mirror = torch.from_numpy(flip)[:, None, None, None]
    rgb = torch.where(mirror, rgb.flip(-1), rgb)
    depth = torch.where(mirror, depth.flip(-1), depth)
    loss = detector_loss(model.person_detector(rgb, depth), boxes)
    zero = loss.new_zeros(())
    return LossTerms(loss, zero, zero, zero, zero)
