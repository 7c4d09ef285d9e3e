"""The perception budget: per stage parameters, FLOPs, bytes, CPU latency and Orin estimate, and
the one number the control loop reads, ``perception_latency_s``.

Streaming model (what one camera frame costs, :mod:`agorp.budget.stages`): the image model on the
new frame (N = 1) and the temporal model on the window of the last T frames (B = 1).

End to end (every Orin figure is an estimate from :class:`~agorp.budget.roofline.OrinRoofline`):

    compute_s            = sum of the image-model stages + sum of the temporal-model stages
                           + prepost_allowance_s                         (Orin estimates)
    perception_latency_s = ceil(compute_s / granularity_s) * granularity_s + camera_allowance_s

- ``prepost_allowance_s`` = 0.010 s: decoding the camera frames, the uint16 -> metres conversion
  and the resize to the model's input (:func:`agorp.model.inference.preprocess`), the host-device
  copies and engine launches, and building the world-frame estimate. The budget measures this
  host work on this machine's CPU (``host``); the Orin's Arm Cortex-A78AE cores are slower than
  a desktop x86 core, and Python pre- and post-processing, not the engine, usually dominates
  end-to-end latency on Jetson boards (``shared/DESIGN.md``), so the allowance is a multiple of
  what is measured here rather than the engine-side few hundred microseconds.
- ``camera_allowance_s`` = 0.070 s: from the moment a frame is sensed (its ``stamp_s``) until it
  is on the host. RealSense D435 / D455 colour frames at 30 FPS arrive on average about 66 ms
  after their timestamp (depth about 9 ms; realsense-ros issue #2686, the driver's latency tool);
  an RGB-D pair needs both, so the colour stream sets it: 66 ms, rounded up to 70 ms. A reported
  figure for one camera family, not measured here.
- ``granularity_s`` = 0.005 s.

The paper's figure is reported beside the estimate: 31 FPS on a Jetson AGX Orin 32 GB with
TensorRT FP16 (Table II, Sec. IV), i.e. 32.3 ms per frame, a throughput that includes whatever
the authors' pipeline spent outside the network.
"""

from __future__ import annotations

import math
import os
import platform
from dataclasses import field
from typing import Annotated, Any

import numpy as np
import torch
from pydantic import BeforeValidator, Field
from tqdm import tqdm

from agorp.budget.budget_file import BUDGET_FORMAT, BUDGET_VERSION, PAPER_FPS
from agorp.budget.counting import count_bytes, count_flops, parameter_count, weight_numel
from agorp.budget.roofline import OrinRoofline
from agorp.budget.stages import (
    Stage,
    build_stages,
    detector_inputs,
    detector_looks,
    example_camera,
    example_inputs,
)
from agorp.budget.timing import LatencyStats, measure_latency
from agorp.errors import AgorpInputError, invalid_input
from agorp.model.agorp_model import AgorpModel
from robots.config_model import NonNegativeInt, PositiveInt, as_tuple, config_model

__all__ = [
    "BUDGET_FORMAT",
    "BUDGET_VERSION",
    "PAPER_FPS",
    "SENSITIVITY_EFFICIENCIES",
    "BudgetOptions",
    "compute_budget",
    "round_up",
]

SENSITIVITY_EFFICIENCIES = (0.10, 0.35)  # the published 10-35 % range of TensorRT FP16 on Orin

_FLOPS_MODEL = (
    "torch.utils.flop_counter.FlopCounterMode: 2 per multiply-accumulate of convolutions, matrix and "
    "attention products (MHA fast path off, SDPA math backend); elementwise work not counted"
)
_BYTES_MODEL = (
    "weights (parameters + buffers) once per stage + every ATen operator's tensor inputs read and outputs "
    "written once (unfused upper bound; views free); fused_lower_bound: only the convolution, matrix and "
    "attention operators' traffic"
)
_BASES = {
    "compute_efficiency": (
        0.15,
        "published TensorRT FP16 figures on Orin-class boards reach 10-35 % of peak; batch-1 "
        "depthwise-separable convolutions and small-token attention sit at the low end, and a safety "
        "latency must not be optimistic",
    ),
    "bandwidth_efficiency": (
        0.6,
        "GPUs sustain about 60-80 % of their theoretical DRAM bandwidth; the conservative end "
        "(an assumption, not an Orin measurement)",
    ),
    "prepost_allowance_s": (
        0.010,
        "frame decode, preprocess, host-device copies, engine launches and the world-frame estimate on "
        "the Orin's Arm cores: a multiple of the host CPU time measured here (host)",
    ),
    "camera_allowance_s": (
        0.070,
        "RealSense D435/D455 colour frames at 30 FPS arrive ~66 ms after their timestamp (depth ~9 ms; "
        "realsense-ros issue #2686), rounded up to 70 ms; a reported figure, not measured here",
    ),
}


def _basis(name: str, value: float) -> str:
    default, text = _BASES[name]
    return text if math.isclose(value, default) else f"{value} given by the user (default {default}: {text})"


def round_up(value_s: float, granularity_s: float) -> float:
    """``value_s`` rounded up to a multiple of ``granularity_s`` (1e-9 relative slack for float
    noise, so an exact multiple stays itself), rounded to the microsecond."""
    steps = math.ceil(value_s / granularity_s - 1e-9)
    return round(steps * granularity_s, 6)


_Allowance = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]  # [0, 1] s


@config_model(invalid_input)
class BudgetOptions:
    """How the budget is computed.

    Attributes:
        roofline: the Orin model (efficiencies, bytes per element).
        prepost_allowance_s: Orin pre/post-processing allowance [s] (module docstring), in [0, 1].
        camera_allowance_s: camera exposure-to-host allowance [s] (module docstring), in [0, 1].
        granularity_s: the compute estimate is rounded up to a multiple of this [s], in (0, 0.1].
        timing: measure CPU latencies (False: only counts and estimates).
        repeats, warmup: timed (>= 1) and untimed (>= 0) calls per CPU measurement.
        threads: torch threads during the CPU measurements (>= 1).
        camera_size: (H, W) of the camera frames for the host pre-processing measurement [px].
        people: people per frame a top-down model crops, >= 1 (its image and temporal stages run
            once per person; ignored for whole-frame models).
        seed: seed of the example inputs.
    """

    roofline: OrinRoofline = field(default_factory=OrinRoofline)
    prepost_allowance_s: _Allowance = 0.010
    camera_allowance_s: _Allowance = 0.070
    granularity_s: Annotated[float, Field(gt=0.0, le=0.1, allow_inf_nan=False)] = 0.005
    timing: bool = True
    repeats: PositiveInt = 20
    warmup: NonNegativeInt = 3
    threads: PositiveInt = 1
    camera_size: Annotated[tuple[PositiveInt, PositiveInt], BeforeValidator(as_tuple)] = (480, 640)
    people: PositiveInt = 1
    seed: int = 0


def _stage_row(stage: Stage, model: AgorpModel, options: BudgetOptions) -> dict[str, Any]:
    roofline = options.roofline
    bpe = roofline.bytes_per_element
    flops = count_flops(stage.run)
    traffic = count_bytes(stage.run, model)
    weights = weight_numel(stage.modules) * bpe
    read, written = traffic.read_numel * bpe, traffic.written_numel * bpe
    total = weights + read + written
    fused = weights + (traffic.compute_read_numel + traffic.compute_written_numel) * bpe
    latency = measure_latency(stage.run, options.repeats, options.warmup) if options.timing else None
    return {
        "name": stage.name,
        "part": stage.part,
        "description": stage.description,
        "params": parameter_count(stage.modules),
        "flops": flops,
        "bytes": {
            "weights": weights,
            "activations_read": read,
            "activations_written": written,
            "total": total,
            "fused_lower_bound": fused,
        },
        "operators": traffic.operators,
        "cpu_latency_s": None if latency is None else latency.to_dict(),
        "orin_estimate_s": roofline.time_s(flops, total),
        "orin_bound": roofline.bound(flops, total),
        "orin_estimate_s_fused_bytes": roofline.time_s(flops, fused),
        "orin_estimate_s_at_compute_efficiency": {
            f"{e:.2f}": roofline.with_compute_efficiency(e).time_s(flops, total)
            for e in SENSITIVITY_EFFICIENCIES
        },
    }


def _part_summary(rows: list[dict], part: str, measured: LatencyStats | None) -> dict[str, Any]:
    mine = [r for r in rows if r["part"] == part]
    cpu_sum = None
    if all(r["cpu_latency_s"] is not None for r in mine):
        cpu_sum = sum(r["cpu_latency_s"]["median_s"] for r in mine)
    return {
        "stages": [r["name"] for r in mine],
        "params": sum(r["params"] for r in mine),
        "flops": sum(r["flops"] for r in mine),
        "bytes": sum(r["bytes"]["total"] for r in mine),
        "bytes_fused_lower_bound": sum(r["bytes"]["fused_lower_bound"] for r in mine),
        "orin_estimate_s": sum(r["orin_estimate_s"] for r in mine),
        "orin_estimate_s_fused_bytes": sum(r["orin_estimate_s_fused_bytes"] for r in mine),
        "orin_estimate_s_at_compute_efficiency": {
            k: sum(r["orin_estimate_s_at_compute_efficiency"][k] for r in mine)
            for k in (f"{e:.2f}" for e in SENSITIVITY_EFFICIENCIES)
        },
        "cpu_latency_s": None if measured is None else measured.to_dict(),
        "cpu_latency_sum_of_stage_medians_s": cpu_sum,
    }


def _host_latency(model: AgorpModel, options: BudgetOptions, obs) -> dict[str, Any]:
    """CPU time of the Perceiver's pre-processing of one camera frame and its post-processing of
    one person's window (the first of ``obs``)."""
    from agorp.model.coordinates import norm_to_px
    from agorp.model.depth_fusion import fuse_window
    from agorp.model.inference import preprocess
    from agorp.model.oatt import JointObservations
    from agorp.runtime.calibration import CameraCalibration
    from agorp.runtime.perceiver import WindowResult, estimate_from_window

    h0, w0 = options.camera_size
    g = np.random.default_rng(options.seed)
    rgb = g.integers(0, 256, size=(h0, w0, 3), dtype=np.uint8)
    depth_mm = g.integers(500, 4000, size=(h0, w0), dtype=np.uint16)
    size = model.image_size
    rgb_only = model.config.rgb_only

    def pre() -> None:
        depth_m = depth_mm.astype(np.float32) / 1000.0
        preprocess(rgb[None], None if rgb_only else depth_m[None], size)

    obs = JointObservations(*(x[:1] for x in obs))  # post-processing runs per person: one window
    camera = example_camera(obs) if model.temporal.needs_camera else None
    with torch.no_grad():
        out = model.temporal(obs, camera)
    K = np.array([[500.0, 0.0, (w0 - 1) / 2], [0.0, 500.0, (h0 - 1) / 2], [0.0, 0.0, 1.0]])
    calibration = CameraCalibration(K, np.eye(4), owner="budget")
    t = obs.confidence.shape[1]
    stamps = np.arange(t) / 15.0

    def post() -> None:
        uv = norm_to_px(out.uv_norm[0].double(), (h0, w0)).numpy()
        kept = out.keep[0].numpy() >= 0.5
        depth, distrusted, measured = fuse_window(
            uv,
            out.depth_m[0].double().numpy(),
            kept,
            obs.depth_m[0].double().numpy(),
            obs.occlusion[0].double().numpy(),
            K,
            T_world_camera=calibration.T_world_camera,  # the legs' floor and upright priors, timed as run
        )
        probs = model.temporal.delivered_intention_probs(out, depth, camera)  # the TCN again if it reads them
        result = WindowResult(
            stamps_s=stamps,
            keypoints_uv_px=uv,
            depth_m=depth,
            kept=kept,
            confidence=obs.confidence[0].double().numpy(),
            intention_probs=probs[0].double().numpy(),
            distrusted=distrusted,
            measured=measured,
        )
        estimate_from_window(result, calibration, min_kept_joints=0)

    return {
        "camera_size": [h0, w0],
        "preprocess": "uint16 mm -> float m, uint8 HWC -> float CHW in [0, 1], resize to the model input "
        "(agorp.model.inference.preprocess)",
        "postprocess": "normalised -> camera pixels, depth fusion (agorp.model.depth_fusion), "
        "back-projection with K, camera -> world, velocities, "
        "HumanEstimate (agorp.runtime.perceiver.estimate_from_window); per person (one window)",
        "preprocess_cpu_s": measure_latency(pre, options.repeats, options.warmup).to_dict(),
        "postprocess_cpu_s": measure_latency(post, options.repeats, options.warmup).to_dict(),
    }


def compute_budget(
    model: AgorpModel, options: BudgetOptions, *, checkpoint: str | None = None, command: str | None = None
) -> dict[str, Any]:
    """The budget document of ``model`` (eval mode), as written by ``agorp budget``.

    Args:
        model: the full model (its config names the budget; weights do not change the counts).
        options: see :class:`BudgetOptions`.
        checkpoint: the checkpoint the weights came from, for the record (None: random weights).
        command: the command line that produced it, for the record.
    """
    if not isinstance(model, AgorpModel):
        raise AgorpInputError(
            "agorp budget: needs a full-stage model (image + temporal), not the temporal half"
        )
    model.eval()
    threads_before = torch.get_num_threads()
    torch.set_num_threads(options.threads)
    try:
        people = options.people if model.person_detector is not None else 1
        rgb, depth, obs = example_inputs(model, options.seed, people)
        frame_in = detector_inputs(model, options.seed)
        stages = build_stages(model, rgb, depth, obs, frame_in)
        progress = tqdm(stages, desc="budget: stages", unit="stage", disable=None, leave=False)
        rows = [_stage_row(s, model, options) for s in progress]
        image_measured = temporal_measured = frame_measured = None
        host = None
        if options.timing:

            def image() -> None:
                if frame_in is not None:
                    model.person_detector(*detector_looks(model, frame_in))
                model.forward_frames(rgb, depth)

            image_measured = measure_latency(image, options.repeats, options.warmup)
            camera = example_camera(obs) if model.temporal.needs_camera else None
            temporal_measured = measure_latency(
                lambda: model.temporal(obs, camera), options.repeats, options.warmup
            )

            def frame() -> None:
                image()
                model.temporal(obs, camera)

            frame_measured = measure_latency(frame, options.repeats, options.warmup)
            host = _host_latency(model, options, obs)
    finally:
        torch.set_num_threads(threads_before)
    parts = {
        "image_model": _part_summary(rows, "image", image_measured),
        "temporal_model": _part_summary(rows, "temporal", temporal_measured),
        "frame_cpu_latency_s": None if frame_measured is None else frame_measured.to_dict(),
    }
    config = model.config
    roofline = options.roofline
    host_s = None
    if host is not None:
        host_s = host["preprocess_cpu_s"]["median_s"] + host["postprocess_cpu_s"]["median_s"]

    def end_to_end(image_s: float, temporal_s: float) -> dict[str, float]:
        compute = image_s + temporal_s + options.prepost_allowance_s
        rounded = round_up(compute, options.granularity_s)
        return {
            "compute_s": compute,
            "compute_fps": 1.0 / compute,
            "compute_rounded_s": rounded,
            "perception_latency_s": round(rounded + options.camera_allowance_s, 6),
        }

    selected = end_to_end(parts["image_model"]["orin_estimate_s"], parts["temporal_model"]["orin_estimate_s"])
    sensitivity = {
        k: end_to_end(
            parts["image_model"]["orin_estimate_s_at_compute_efficiency"][k],
            parts["temporal_model"]["orin_estimate_s_at_compute_efficiency"][k],
        )
        for k in (f"{e:.2f}" for e in SENSITIVITY_EFFICIENCIES)
    }
    return {
        "format": BUDGET_FORMAT,
        "version": BUDGET_VERSION,
        "estimate": True,
        "perception_latency_s": selected["perception_latency_s"],
        "model": {
            "config": config.name,
            "checkpoint": checkpoint,
            "weights": "checkpoint" if checkpoint else f"random initialisation (seed {options.seed})",
            "image_size": [config.image_height, config.image_width],
            "sequence_length": config.sequence_length,
            "rgb_backbone": config.rgb_backbone,
            "ablations": list(config.ablations),
            "params": parameter_count([model]),
            "model_config": config.to_dict(),
        },
        "streaming_model": (
            "one camera frame: the image model on the new frame (N = 1) and the temporal model on the window "
            f"of the last {config.sequence_length} frames (B = 1); older frames' image outputs are kept"
            if model.person_detector is None
            else f"one camera frame: the person detector on the whole frame, the image model on {people} "
            f"person crop(s) (N = {people}) and the temporal model on one window of the last "
            f"{config.sequence_length} frames per person (B = {people}); older frames' outputs are kept"
        ),
        "people": people,
        "counting": {
            "flops": _FLOPS_MODEL,
            "bytes": _BYTES_MODEL,
            "bytes_per_element": roofline.bytes_per_element,
        },
        "roofline": {
            **roofline.to_dict(),
            "formula": "time_s = max(flops / (peak_flops_per_s * compute_efficiency), "
            "bytes / (bandwidth_bytes_per_s * bandwidth_efficiency))",
            "platform": "NVIDIA Jetson AGX Orin 32 GB (FP16 TensorRT engine), estimate",
            "compute_efficiency_basis": _basis("compute_efficiency", roofline.compute_efficiency),
            "bandwidth_efficiency_basis": _basis("bandwidth_efficiency", roofline.bandwidth_efficiency),
        },
        "cpu": {
            "threads": options.threads,
            "repeats": options.repeats,
            "warmup": options.warmup,
            "measured": options.timing,
            "machine": f"{platform.machine()} {platform.processor() or platform.platform()}, "
            f"{os.cpu_count()} logical cores shared with other work",
            "torch": torch.__version__,
        },
        "stages": rows,
        "parts": parts,
        "host": host,
        "latency": {
            "image_model_orin_s": parts["image_model"]["orin_estimate_s"],
            "temporal_model_orin_s": parts["temporal_model"]["orin_estimate_s"],
            "prepost_allowance_s": options.prepost_allowance_s,
            "granularity_s": options.granularity_s,
            "camera_allowance_s": options.camera_allowance_s,
            **selected,
            "at_compute_efficiency": sensitivity,
            "with_fused_bytes": end_to_end(
                parts["image_model"]["orin_estimate_s_fused_bytes"],
                parts["temporal_model"]["orin_estimate_s_fused_bytes"],
            ),
            "host_prepost_cpu_median_s": host_s,
            "formula": "perception_latency_s = ceil((image + temporal + prepost_allowance) / granularity) * "
            "granularity + camera_allowance",
            "prepost_allowance_basis": _basis("prepost_allowance_s", options.prepost_allowance_s),
            "camera_allowance_basis": _basis("camera_allowance_s", options.camera_allowance_s),
        },
        "paper": {
            "fps": PAPER_FPS,
            "frame_time_s": 1.0 / PAPER_FPS,
            "platform": "Jetson AGX Orin 32 GB, TensorRT FP16",
            "source": "AGORP paper, Table II and Sec. IV (shared/paper/agorp-paper.txt)",
        },
        "command": command,
    }
