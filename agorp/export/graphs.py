"""The two graphs that are exported, as modules with plain tensor inputs and outputs.

Image model (per frame), :class:`ImageModelGraph`, file ``agorp_image.onnx``:

=====================  ====================  =====================================================
name                   shape                 meaning
=====================  ====================  =====================================================
in  ``rgb``            (N, 3, H, W) float32  RGB in [0, 1] at the model's input size (after
                                             :func:`agorp.model.inference.preprocess`)
in  ``depth_m``        (N, 1, H, W) float32  registered depth [m], 0 = invalid (absent: rgb_only)
out ``heatmaps``       (N, 17, H/4, W/4)     heatmaps after the occlusion down-weighting
out ``occlusion``      (N, 1, H/4, W/4)      occlusion probability map O
out ``peaks_uv_px``    (N, 17, 2)            single-frame peaks (u right, v down) [input px]
out ``peak_confidence``  (N, 17)             peak confidence in [0, 1]
out ``peak_occlusion``   (N, 17)             O at each peak
out ``peak_depth_m``     (N, 17)             depth at each peak [m], 0 = invalid
=====================  ====================  =====================================================

With the config's ``flip_test`` the graph holds both looks (each frame and its mirror image,
averaged), as :meth:`agorp.model.AgorpModel.forward_frames` runs them.

Temporal model (per window), :class:`TemporalModelGraph`, file ``agorp_temporal.onnx``; the
inputs are the image model's peak outputs of the last T frames, oldest first, with the peaks in
normalised coordinates ``((u + 0.5) / W, (v + 0.5) / H)`` (``agorp.model.coordinates``):

=========================  ====================  ==============================================
name                       shape                 meaning
=========================  ====================  ==============================================
in  ``uv_norm``            (B, T, 17, 2) float32  peak coordinates, normalised
in  ``confidence``         (B, T, 17)             peak confidence in [0, 1]
in  ``occlusion``          (B, T, 17)             occlusion probability at the peak
in  ``depth_m``            (B, T, 17)             depth at the peak [m], 0 = invalid
in  ``K_norm``             (B, T, 3, 3)           intrinsics in normalised coordinates (see below)
in  ``T_base_camera``      (B, T, 4, 4)           camera pose in the robot base frame [m] (see below)
out ``keypoints_uv_norm``  (B, T, 17, 2)          recovered joints, normalised
out ``keypoints_depth_m``  (B, T, 17)             recovered camera z [m]
out ``keep``               (B, T, 17)             1 kept, 0 replaced by the [MASK] token
out ``intention_probs``    (B, T, 12)             per-frame intention probabilities (causal)
=========================  ====================  ==============================================

Ablated models keep these names; the tracing exporter drops the inputs such a model does not read
(``no_oatt``: ``confidence`` and ``occlusion``; with ``rgb_only`` also ``depth_m``; ``rgb_only``
image model: no ``depth_m``). ``K_norm`` and ``T_base_camera`` (``agorp.model.camera_window``) are
inputs only of a model that needs each frame's calibration (``TemporalModel.needs_camera``: a TCN in
the robot base frame, ``IntentionConfig.frame``, or the canonical zoom,
``OattConfig.canonical_focal``). ``export.json`` lists the inputs each file has.
"""

from __future__ import annotations

import torch
from torch import nn

from agorp.model.agorp_model import AgorpModel
from agorp.model.camera_window import CameraWindow
from agorp.model.oatt import JointObservations
from agorp.model.temporal_model import TemporalModel

__all__ = [
    "CAMERA_INPUTS",
    "IMAGE_INPUTS",
    "IMAGE_OUTPUTS",
    "TEMPORAL_INPUTS",
    "TEMPORAL_OUTPUTS",
    "ImageModelGraph",
    "TemporalModelGraph",
    "example_camera_inputs",
]

IMAGE_INPUTS = ("rgb", "depth_m")
IMAGE_OUTPUTS = ("heatmaps", "occlusion", "peaks_uv_px", "peak_confidence", "peak_occlusion", "peak_depth_m")
TEMPORAL_INPUTS = ("uv_norm", "confidence", "occlusion", "depth_m")
CAMERA_INPUTS = ("K_norm", "T_base_camera")  # temporal graph inputs when needs_camera
TEMPORAL_OUTPUTS = ("keypoints_uv_norm", "keypoints_depth_m", "keep", "intention_probs")


def example_camera_inputs(b: int, t: int) -> dict[str, torch.Tensor]:
    """``K_norm`` (b, t, 3, 3) and ``T_base_camera`` (b, t, 4, 4) of one plausible camera (2 m behind
    the robot base at 1.2 m, looking along the base's +x, z up), for tracing and checks."""
    K = torch.tensor([[1.2, 0.0, 0.5], [0.0, 1.6, 0.5], [0.0, 0.0, 1.0]])
    pose = torch.tensor(
        [[0.0, 0.0, 1.0, -2.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 1.2], [0.0, 0.0, 0.0, 1.0]]
    )
    return {
        "K_norm": K.expand(b, t, 3, 3).contiguous(),
        "T_base_camera": pose.expand(b, t, 4, 4).contiguous(),
    }


class ImageModelGraph(nn.Module):
    """:meth:`AgorpModel.forward_frames` with the outputs of the table above (eval mode)."""

    def __init__(self, model: AgorpModel) -> None:
        super().__init__()
        self.model = model
        self.rgb_only = model.config.rgb_only
        self.eval()

    @property
    def input_names(self) -> tuple[str, ...]:
        return IMAGE_INPUTS[:1] if self.rgb_only else IMAGE_INPUTS

    def forward(self, rgb: torch.Tensor, depth_m: torch.Tensor | None = None) -> tuple[torch.Tensor, ...]:
        f = self.model.forward_frames(rgb, None if self.rgb_only else depth_m)
        return f.heatmaps, f.occlusion, f.peaks_uv_px, f.peak_confidence, f.peak_occlusion, f.peak_depth_m


class TemporalModelGraph(nn.Module):
    """:class:`TemporalModel` (OATT + TCN) with the inputs and outputs of the table above."""

    def __init__(self, temporal: TemporalModel) -> None:
        super().__init__()
        self.temporal = temporal
        self.eval()

    @property
    def input_names(self) -> tuple[str, ...]:
        return (*TEMPORAL_INPUTS, *CAMERA_INPUTS) if self.temporal.needs_camera else TEMPORAL_INPUTS

    def forward(
        self,
        uv_norm: torch.Tensor,
        confidence: torch.Tensor,
        occlusion: torch.Tensor,
        depth_m: torch.Tensor,
        K_norm: torch.Tensor | None = None,
        T_base_camera: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, ...]:
        camera = None if K_norm is None else CameraWindow(K_norm, T_base_camera)
        out = self.temporal(JointObservations(uv_norm, confidence, occlusion, depth_m), camera)
        return out.uv_norm, out.depth_m, out.keep, out.intention_probs
