"""The model cut into the stages the budget reports, each a callable on its real inputs.

Top-down models (config ``crop``) add the ``person_detector`` stage on the whole frame, and the
image stages then run on one crop per person (N = people) and the temporal stages on one window
per person (B = people).

Streaming model of one camera frame: the image model runs on the new frame only (N = 1: stages
``rgb_stream``, ``depth_stream``, ``cmag_s4``, ``cmag_s8``, ``cmag_s16``, ``occlusion_head``,
``heatmap_head``, ``peaks``) and the temporal model on the window of the last T frames' joint
observations (B = 1: ``oatt``, ``tcn``); the image-model outputs of the older frames are kept,
not recomputed (what :class:`agorp.runtime.Perceiver` does).

The stages follow :meth:`agorp.model.AgorpModel.forward_frames` and
:class:`agorp.model.TemporalModel` operation for operation (``tests/test_budget.py`` checks that
the staged outputs and FLOPs equal the model's): ``occlusion_head`` includes the sigmoid, ``peaks``
the local soft-argmax, the occlusion and depth read at each peak and the conversion to normalised
coordinates, ``tcn`` the softmax. With ``flip_test`` the detector and the image stages run on each
input and its mirror image (2N) and ``peaks`` first averages the mirrored maps back in. With
ablations a stage may be absent (``rgb_only``: no depth stream; ``no_oatt``: no OATT).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn

from agorp.data.crops import FLIP_PERMUTATION
from agorp.model.agorp_model import AgorpModel, mirror_average, read_peaks, with_mirror_images
from agorp.model.camera_window import CameraWindow
from agorp.model.coordinates import px_to_norm
from agorp.model.oatt import JointObservations

__all__ = [
    "DETECTOR_STAGE",
    "IMAGE_STAGES",
    "TEMPORAL_STAGES",
    "Stage",
    "build_stages",
    "detector_inputs",
    "detector_looks",
    "example_camera",
    "example_inputs",
]

DETECTOR_STAGE = "person_detector"  # top-down models only, before the image stages
IMAGE_STAGES = (
    "rgb_stream",
    "depth_stream",
    "cmag_s4",
    "cmag_s8",
    "cmag_s16",
    "occlusion_head",
    "heatmap_head",
    "peaks",
)
TEMPORAL_STAGES = ("oatt", "tcn")


@dataclass(frozen=True)
class Stage:
    """One stage: its name, which engine it belongs to, its modules and a call on fixed inputs.

    Attributes:
        name: :data:`DETECTOR_STAGE`, one of :data:`IMAGE_STAGES` or :data:`TEMPORAL_STAGES`.
        part: ``"image"`` (per frame) or ``"temporal"`` (per window).
        modules: the modules whose parameters and buffers the stage reads.
        run: calls the stage on the inputs it was built with and returns its outputs.
        description: what the stage computes.
    """

    name: str
    part: str
    modules: tuple[nn.Module, ...]
    run: Callable[[], Any]
    description: str


def example_inputs(
    model: AgorpModel, seed: int = 0, people: int = 1
) -> tuple[torch.Tensor, torch.Tensor | None, JointObservations]:
    """``people`` model inputs (N, 3, H, W) RGB in [0, 1] and (N, 1, H, W) depth in [0.5, 4] m
    (None for rgb_only): one frame, or one crop per person for a top-down model; and N windows
    (N, T, 17) of joint observations (uniform coordinates, confidences, occlusion; depth in
    [0.5, 4] m): the cost does not depend on the values."""
    g = torch.Generator().manual_seed(seed)
    c = model.config
    h, w, t, n = c.image_height, c.image_width, c.sequence_length, people
    rgb = torch.rand(n, 3, h, w, generator=g)
    depth = None if c.rgb_only else 0.5 + 3.5 * torch.rand(n, 1, h, w, generator=g)
    obs = JointObservations(
        torch.rand(n, t, 17, 2, generator=g),
        torch.rand(n, t, 17, generator=g),
        torch.rand(n, t, 17, generator=g),
        0.5 + 3.5 * torch.rand(n, t, 17, generator=g),
    )
    return rgb, depth, obs


def detector_inputs(model: AgorpModel, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor] | None:
    """The person detector's input for one frame (1, 3, h, w) RGB and (1, 1, h, w) depth [m] at
    its input size, or None for a model without a detector."""
    d = model.config.detector
    if d is None:
        return None
    g = torch.Generator().manual_seed(seed + 1)
    return (
        torch.rand(1, 3, d.input_height, d.input_width, generator=g),
        0.5 + 3.5 * torch.rand(1, 1, d.input_height, d.input_width, generator=g),
    )


def detector_looks(
    model: AgorpModel, frame: tuple[torch.Tensor, torch.Tensor]
) -> tuple[torch.Tensor, torch.Tensor]:
    """The detector's input as :func:`agorp.model.topdown.detect_people` runs it: the frame, and
    with ``flip_test`` its mirror image after it."""
    if not model.config.flip_test:
        return frame
    rgb, depth = frame
    return with_mirror_images(rgb), with_mirror_images(depth)


def example_camera(obs: JointObservations) -> CameraWindow:
    """The export's example calibration (``agorp.export.graphs.example_camera_inputs``) for the
    (B, T) windows ``obs``: what a robot-base-frame TCN needs to run."""
    from agorp.export.graphs import example_camera_inputs

    b, t = obs.confidence.shape[:2]
    return CameraWindow(**example_camera_inputs(b, t))


def build_stages(
    model: AgorpModel,
    rgb: torch.Tensor,
    depth_m: torch.Tensor | None,
    obs: JointObservations,
    frame: tuple[torch.Tensor, torch.Tensor] | None = None,
) -> list[Stage]:
    """The stages of ``model`` (eval mode) on ``rgb`` (N, 3, H, W), ``depth_m`` (N, 1, H, W) [m]
    (one frame, or N person crops) and windows ``obs`` (B, T, 17); ``frame``: the detector's input
    (:func:`detector_inputs`) for a top-down model. Runs the model once (no grad) to get every
    stage's inputs; each returned stage re-runs only itself."""
    heads = model.config.heads
    size = model.image_size
    n = rgb.shape[0]
    depth_in = depth_m
    if model.config.flip_test:  # the image stages run on the inputs and their mirror images
        rgb, depth_in = with_mirror_images(rgb), with_mirror_images(depth_m)
    with torch.no_grad():
        f_rgb = model.rgb_stream(rgb)
        f_depth = model.depth_stream(depth_in) if model.depth_stream is not None else [None, None, None]
        fused = [gate(a, b).fused for gate, a, b in zip(model.gates, f_rgb, f_depth, strict=True)]
        occlusion_logits = model.occlusion_head(fused[2])
        occlusion = torch.sigmoid(occlusion_logits)
        heatmaps = model.heatmap_head(fused, occlusion)
        temporal = model.temporal
        if temporal.oatt is not None:
            uv, depth, _ = temporal.oatt(obs)
        else:
            depth = obs.depth_m if not model.config.rgb_only else torch.zeros_like(obs.depth_m)
            uv = obs.uv_norm

    def peaks() -> tuple[torch.Tensor, ...]:
        maps, occ = heatmaps, occlusion
        if model.config.flip_test:
            maps = mirror_average(heatmaps, n, FLIP_PERMUTATION)
            occ = torch.sigmoid(mirror_average(occlusion_logits, n))
        uv_px, confidence, peak_occlusion, peak_depth = read_peaks(
            maps, occ, depth_m if model.depth_stream is not None else None, heads
        )
        return px_to_norm(uv_px, size), confidence, peak_occlusion, peak_depth

    camera = example_camera(obs) if temporal.tcn.frame != "camera" else None

    def tcn() -> torch.Tensor:
        return temporal.intention_probs(uv, depth, camera)

    stages = []
    if frame is not None and model.person_detector is not None:
        frame = detector_looks(model, frame)
        stages.append(
            Stage(
                DETECTOR_STAGE,
                "image",
                (model.person_detector,),
                lambda: model.person_detector(*frame),
                "CenterNet-style person detector on the resized whole frame"
                + (" and its mirror image" if model.config.flip_test else ""),
            )
        )
    stages += [
        Stage(
            "rgb_stream",
            "image",
            (model.rgb_stream,),
            lambda: model.rgb_stream(rgb),
            "MobileViT, strides 4/8/16",
        )
    ]
    if model.depth_stream is not None:
        stages.append(
            Stage(
                "depth_stream",
                "image",
                (model.depth_stream,),
                lambda: model.depth_stream(depth_in),
                "depthwise-separable CNN, strides 4/8/16",
            )
        )
    for i, (name, gate) in enumerate(zip(("cmag_s4", "cmag_s8", "cmag_s16"), model.gates, strict=True)):
        stages.append(
            Stage(
                name,
                "image",
                (gate,),
                lambda gate=gate, i=i: gate(f_rgb[i], f_depth[i]),
                f"cross-modal attention gate at stride {4 * 2**i}",
            )
        )
    stages += [
        Stage(
            "occlusion_head",
            "image",
            (model.occlusion_head,),
            lambda: torch.sigmoid(model.occlusion_head(fused[2])),
            "two transposed convolutions + sigmoid, stride 16 -> 4",
        ),
        Stage(
            "heatmap_head",
            "image",
            (model.heatmap_head,),
            lambda: model.heatmap_head(fused, occlusion),
            "FPN-style decoder to 17 heatmaps at stride 4, times (1 - O)",
        ),
        Stage(
            "peaks",
            "image",
            (),
            peaks,
            "local soft-argmax, occlusion and depth at each peak"
            + (" (after averaging with the mirrored input's maps)" if model.config.flip_test else ""),
        ),
    ]
    if temporal.oatt is not None:
        stages.append(
            Stage("oatt", "temporal", (temporal.oatt,), lambda: temporal.oatt(obs), "OATT over T x 17 tokens")
        )
    stages.append(Stage("tcn", "temporal", (temporal.tcn,), tcn, "intention TCN + softmax"))
    return stages
