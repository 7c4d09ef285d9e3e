"""Emulated single-frame detector: OATT inputs from keypoint labels, to train OATT + TCN alone.

``agorp train --stage temporal`` trains the temporal half (``agorp.model.TemporalModel``) without
the image model. This module turns one :class:`KeypointSequenceDataset` batch (labels only) into
the :class:`~agorp.model.JointObservations` a single-frame heatmap detector would plausibly report:
peak coordinates, confidence, the occlusion map at the peak, and the depth measured at the peak.
Every frame is emulated independently (a single-frame detector has no memory). The numbers are
assumptions of this emulator (typical of heatmap detectors on RGB-D; not measured here), all
constructor fields of :class:`EmulatedDetectorConfig`:

- **Visible joints (v = 2).** Position: the label + isotropic Gaussian noise of
  ``visible_noise_frac`` x image width per axis (0.006: about 4 px at 640 px, the error of a
  stride-4 heatmap). Confidence uniform in ``visible_confidence`` (0.55-1.0), except with
  probability ``visible_low_confidence_prob`` (0.05; blur, unusual pose) uniform in
  ``low_confidence`` (0.1-0.5). Occlusion map value uniform in ``visible_occlusion`` (0-0.2).
  Depth: the sensor sees the body surface, in front of the joint centre by ``surface_offset_m``
  (0.03-0.10 m), + Gaussian noise ``depth_noise_m`` (0.01 m); invalid (0) with probability
  ``depth_invalid_prob`` (0.03).
- **Occluded joints (v = 1).** Confidence uniform in ``occluded_confidence`` (0-0.35), except with
  probability ``occluded_confident_prob`` (0.1) uniform in ``confident_error`` (0.35-0.8): a
  confident false detection. Position, one of three errors a heatmap detector makes on a hidden
  joint: with probability ``swap_prob`` (0.2) the left/right counterpart's label (+ visible-joint
  noise; joints without a counterpart are displaced instead), with probability ``clutter_prob``
  (0.2) a uniformly random pixel (a peak on clutter), otherwise the label displaced by Gaussian
  noise of ``displacement_m`` (0.15 m) at the joint's depth, i.e. ``fy * 0.15 / z`` pixels per axis.
  Occlusion map value uniform in ``occluded_occlusion`` (0.4-1.0). Depth: the occluder's surface,
  ``occluder_gap_m`` (0.1-1.2 m) in front of the joint (at least ``min_depth_m``, 0.25 m), or invalid
  with probability ``occluded_depth_invalid_prob`` (0.15; glass, out of range).
- **Joints outside the image (v = 0).** Confidence uniform in ``outside_confidence`` (0-0.05), a
  uniformly random pixel, occlusion value uniform in ``outside_occlusion`` (0-0.1), depth of the
  background at that pixel uniform in ``outside_depth_m`` (0.5-6 m) with probability
  ``outside_depth_valid_prob`` (0.5), else invalid.

Positions are clipped to the image. Randomness: one ``numpy.random.Generator`` per batch; every
random array is drawn for every joint in a fixed order, so the result depends only on the labels
and the generator's seed.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Self

import numpy as np
import torch
from pydantic import AfterValidator, BeforeValidator, model_validator

from agorp.data.crops import FLIP_PERMUTATION
from agorp.errors import invalid_input
from agorp.model.oatt import JointObservations
from robots.config_model import FieldError, NonNegativeFloat, Probability, as_tuple, config_model

__all__ = ["EmulatedDetector", "EmulatedDetectorConfig"]


def _ordered(bounds: tuple[float, float]) -> tuple[float, float]:
    if bounds[0] > bounds[1]:
        raise ValueError("must be (low, high), 0 <= low <= high")
    return bounds


# (low, high) uniform ranges, 0 <= low <= high: of any size (depths, offsets [m]) or within [0, 1]
_Range = Annotated[
    tuple[NonNegativeFloat, NonNegativeFloat], BeforeValidator(as_tuple), AfterValidator(_ordered)
]
_UnitRange = Annotated[tuple[Probability, Probability], BeforeValidator(as_tuple), AfterValidator(_ordered)]


@config_model(invalid_input)
class EmulatedDetectorConfig:
    """Error model of the emulated detector (see the module docstring for each field).

    Ranges are (low, high) with 0 <= low <= high (confidences and occlusion values within [0, 1]),
    probabilities lie in [0, 1] (``swap_prob + clutter_prob`` at most 1), the other figures >= 0.
    """

    visible_noise_frac: NonNegativeFloat = 0.006
    visible_confidence: _UnitRange = (0.55, 1.0)
    visible_low_confidence_prob: Probability = 0.05
    low_confidence: _UnitRange = (0.1, 0.5)
    visible_occlusion: _UnitRange = (0.0, 0.2)
    surface_offset_m: _Range = (0.03, 0.10)
    depth_noise_m: NonNegativeFloat = 0.01
    depth_invalid_prob: Probability = 0.03
    occluded_confidence: _UnitRange = (0.0, 0.35)
    occluded_confident_prob: Probability = 0.1
    confident_error: _UnitRange = (0.35, 0.8)
    swap_prob: Probability = 0.2
    clutter_prob: Probability = 0.2
    displacement_m: NonNegativeFloat = 0.15
    occluded_occlusion: _UnitRange = (0.4, 1.0)
    occluder_gap_m: _Range = (0.1, 1.2)
    occluded_depth_invalid_prob: Probability = 0.15
    min_depth_m: NonNegativeFloat = 0.25
    outside_confidence: _UnitRange = (0.0, 0.05)
    outside_occlusion: _UnitRange = (0.0, 0.1)
    outside_depth_m: _Range = (0.5, 6.0)
    outside_depth_valid_prob: Probability = 0.5

    @model_validator(mode="after")
    def _position_errors(self) -> Self:
        if self.swap_prob + self.clutter_prob > 1.0:
            raise FieldError("clutter_prob", "swap_prob + clutter_prob must not exceed 1")
        return self


def _uniform(rng: np.random.Generator, bounds: tuple[float, float], shape: tuple[int, ...]) -> np.ndarray:
    return rng.uniform(bounds[0], bounds[1], size=shape)


class EmulatedDetector:
    """Labels -> plausible single-frame detections (see the module docstring)."""

    def __init__(self, config: EmulatedDetectorConfig | None = None) -> None:
        self.config = config or EmulatedDetectorConfig()

    def __call__(
        self, batch: Mapping[str, torch.Tensor], image_size: tuple[int, int], rng: np.random.Generator
    ) -> JointObservations:
        """Emulate detections for a batch.

        Args:
            batch: ``keypoints_2d`` (..., 17, 2) [px], ``visibility`` (..., 17) COCO v,
                ``keypoints_camera_m`` (..., 17, 3) [m, camera frame], ``K`` (..., 3, 3) [px].
            image_size: (H, W) of the image the pixel labels refer to.
            rng: the batch's generator.

        Returns:
            float32 :class:`JointObservations` with the batch's leading shape.
        """
        c = self.config
        h, w = image_size
        kp = batch["keypoints_2d"].detach().cpu().numpy().astype(np.float64)
        vis = batch["visibility"].detach().cpu().numpy()
        z = batch["keypoints_camera_m"][..., 2].detach().cpu().numpy().astype(np.float64)
        fy = batch["K"][..., 1, 1].detach().cpu().numpy().astype(np.float64)[..., None]  # (..., 1)
        shape = vis.shape
        size = np.array([w, h], dtype=np.float64)

        # draws, all joints, fixed order
        noise = rng.normal(size=(*shape, 2)) * c.visible_noise_frac * w
        conf_visible = _uniform(rng, c.visible_confidence, shape)
        conf_low = _uniform(rng, c.low_confidence, shape)
        is_low = rng.uniform(size=shape) < c.visible_low_confidence_prob
        conf_occluded = _uniform(rng, c.occluded_confidence, shape)
        conf_error = _uniform(rng, c.confident_error, shape)
        is_confident_error = rng.uniform(size=shape) < c.occluded_confident_prob
        conf_outside = _uniform(rng, c.outside_confidence, shape)
        mode = rng.uniform(size=shape)
        displacement = rng.normal(size=(*shape, 2))
        clutter = rng.uniform(size=(*shape, 2)) * size - 0.5
        occ_visible = _uniform(rng, c.visible_occlusion, shape)
        occ_occluded = _uniform(rng, c.occluded_occlusion, shape)
        occ_outside = _uniform(rng, c.outside_occlusion, shape)
        surface = _uniform(rng, c.surface_offset_m, shape)
        depth_noise = rng.normal(size=shape) * c.depth_noise_m
        depth_invalid = rng.uniform(size=shape) < c.depth_invalid_prob
        gap = _uniform(rng, c.occluder_gap_m, shape)
        occluded_invalid = rng.uniform(size=shape) < c.occluded_depth_invalid_prob
        background = _uniform(rng, c.outside_depth_m, shape)
        background_valid = rng.uniform(size=shape) < c.outside_depth_valid_prob

        visible, occluded = vis == 2, vis == 1
        v2, o2 = visible[..., None], occluded[..., None]
        z_safe = np.maximum(z, c.min_depth_m)
        flip = np.array(FLIP_PERMUTATION)
        has_partner = (flip != np.arange(len(flip)))[None]
        swapped = kp[..., flip, :] + noise
        displaced = kp + displacement * (fy * c.displacement_m / z_safe)[..., None]
        swap = (mode < c.swap_prob) & np.broadcast_to(has_partner, shape)
        is_clutter = (mode >= c.swap_prob) & (mode < c.swap_prob + c.clutter_prob)
        occluded_uv = np.where(swap[..., None], swapped, np.where(is_clutter[..., None], clutter, displaced))
        uv = np.where(v2, kp + noise, np.where(o2, occluded_uv, clutter))
        uv = np.clip(uv, -0.5, size - 0.5)

        confidence = np.where(
            visible,
            np.where(is_low, conf_low, conf_visible),
            np.where(occluded, np.where(is_confident_error, conf_error, conf_occluded), conf_outside),
        )
        occlusion = np.where(visible, occ_visible, np.where(occluded, occ_occluded, occ_outside))
        depth_visible = np.where(depth_invalid, 0.0, np.maximum(z - surface + depth_noise, c.min_depth_m))
        depth_occluded = np.where(occluded_invalid, 0.0, np.maximum(z - gap, c.min_depth_m))
        depth_outside = np.where(background_valid, background, 0.0)
        depth = np.where(visible, depth_visible, np.where(occluded, depth_occluded, depth_outside))

        def tensor(x: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32))

        return JointObservations(
            tensor((uv + 0.5) / size), tensor(confidence), tensor(occlusion), tensor(depth)
        )
