"""Inference API: load a checkpoint, run it on a window of frames, get results in original pixels.

    loaded = load_model("runs/cpu/best.pt")              # model in eval mode + its config
    pred = predict_window(loaded, rgb, depth_m, K)       # rgb (T, H0, W0, 3), depth_m (T, H0, W0)
    pred.keypoints_uv_px[-1], pred.depth_m[-1], pred.intention_probs[-1]   # the newest frame

``predict_window`` (full-stage checkpoints) resizes the frames to the config's input size (RGB:
bilinear with antialiasing; depth: nearest-exact, so invalid zeros are never mixed into valid
depth), runs :class:`~agorp.model.AgorpModel`, and maps every pixel output back to the original
image: ``u0 = (u + 0.5) W0 / W - 0.5`` (pixel centres at integers, ``agorp.model.coordinates``).
``recover_sequence`` runs the temporal half alone (either stage) on single-frame detections
that come from elsewhere (e.g. another detector or the emulator). With the camera matrix ``K`` of
the original image the recovered joints are also back-projected to the camera frame:
``X = (u0 - cx) z / fx``, ``Y = (v0 - cy) z / fy``, ``Z = z`` (OpenCV: x right, y down, z forward [m]).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from agorp.model.agorp_model import AgorpModel, temporal_half
from agorp.model.camera_window import camera_window
from agorp.model.config import AgorpConfig, with_oatt
from agorp.model.coordinates import norm_to_px, px_to_norm, rescale_px
from agorp.model.depth_fusion import DEFAULT_FUSION, DepthFusion, fuse_window
from agorp.model.oatt import JointObservations
from agorp.model.temporal_model import TemporalModel

__all__ = [
    "LoadedModel",
    "WindowPrediction",
    "load_model",
    "predict_window",
    "preprocess",
    "recover_sequence",
]


@dataclass(frozen=True)
class LoadedModel:
    """A checkpoint's model in eval mode.

    Attributes:
        model: :class:`AgorpModel` (stage ``full``) or :class:`TemporalModel` (stage ``temporal``).
        config: its configuration.
        stage: ``"full"`` or ``"temporal"``.
        image_size: (H, W) the model's pixel coordinates refer to in training.
        path: the checkpoint file.
        epoch: epochs it had been trained for.
        device: where the model lives.
    """

    model: nn.Module
    config: AgorpConfig
    stage: str
    image_size: tuple[int, int]
    path: Path
    epoch: int
    device: torch.device


@dataclass(frozen=True)
class WindowPrediction:
    """Per-frame results for a window of T frames, pixels in the ORIGINAL image.

    Attributes:
        image_size: (H0, W0) of the original frames [px].
        peaks_uv_px: (T, 17, 2) single-frame heatmap peaks [px].
        peak_confidence: (T, 17) peak confidence in [0, 1].
        peak_occlusion: (T, 17) occlusion probability at the peak.
        peak_depth_m: (T, 17) depth measured at the peak [m], 0 = invalid.
        masked: (T, 17) True where the OATT replaced the peak by the [MASK] token.
        keypoints_uv_px: (T, 17, 2) OATT-recovered joints [px].
        depth_m: (T, 17) recovered camera z of each joint [m].
        intention_probs: (T, 12) per-frame intention probabilities (frame t sees frames <= t).
        keypoints_camera_m: (T, 17, 3) recovered joints in the camera frame [m], None without K.
        occlusion_map: (T, H/4, W/4) occlusion probability at the model's stride 4 (None when the
            image model did not run).
        distrusted: (T, 17) True where a joint was distrusted for an implausible bone and placed
            at the person's measured depth (``agorp.model.depth_fusion``); None without fusion.
    """

    image_size: tuple[int, int]
    peaks_uv_px: np.ndarray
    peak_confidence: np.ndarray
    peak_occlusion: np.ndarray
    peak_depth_m: np.ndarray
    masked: np.ndarray
    keypoints_uv_px: np.ndarray
    depth_m: np.ndarray
    intention_probs: np.ndarray
    keypoints_camera_m: np.ndarray | None
    occlusion_map: np.ndarray | None
    distrusted: np.ndarray | None = None


def load_model(
    path: Path | str, device: str | torch.device = "cpu", kept_joints: str | None = None
) -> LoadedModel:
    """Load a checkpoint written by ``agorp train`` (``best.pt`` or ``last.pt``).

    ``kept_joints`` ("refine" or "pass") overrides the checkpoint's ``OattConfig.kept_joints``, an
    inference choice that leaves the weights as they are.

    Raises:
        AgorpInputError: missing, corrupt or invalid checkpoint, naming the file and the reason.
    """
    # imported here: agorp.training depends on agorp.model, and agorp.model does not import this module
    from agorp.model.checkpoint import build_stage_model, load_checkpoint, load_state

    ckpt = load_checkpoint(path)
    if kept_joints is not None and kept_joints != ckpt.config.oatt.kept_joints:
        ckpt = dataclasses.replace(ckpt, config=with_oatt(ckpt.config, kept_joints=kept_joints))
    model = build_stage_model(ckpt.config, ckpt.stage)
    load_state(model, ckpt.payload["model"], ckpt.path)
    device = torch.device(device)
    model.to(device).eval()
    return LoadedModel(model, ckpt.config, ckpt.stage, ckpt.image_size, ckpt.path, ckpt.epoch, device)


def preprocess(
    rgb: np.ndarray | torch.Tensor, depth_m: np.ndarray | torch.Tensor | None, image_size: tuple[int, int]
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Frames -> model inputs (1, T, 3, H, W) in [0, 1] and (1, T, 1, H, W) [m] at ``image_size``.

    ``rgb`` is (T, H0, W0, 3), uint8 or float in [0, 1]; ``depth_m`` (T, H0, W0) [m], 0 = invalid.
    """
    rgb = torch.as_tensor(rgb)
    if rgb.ndim != 4 or rgb.shape[-1] != 3:
        raise ValueError(f"rgb must be (T, H0, W0, 3), got {tuple(rgb.shape)}")
    x = rgb.permute(0, 3, 1, 2).float()
    if rgb.dtype == torch.uint8:
        x = x / 255.0
    if tuple(x.shape[-2:]) != tuple(image_size):
        x = F.interpolate(x, size=image_size, mode="bilinear", align_corners=False, antialias=True).clamp(
            0.0, 1.0
        )
    d = None
    if depth_m is not None:
        d = torch.as_tensor(depth_m).float()
        if d.shape != (rgb.shape[0], rgb.shape[1], rgb.shape[2]):
            raise ValueError(f"depth_m must be (T, H0, W0) = {tuple(rgb.shape[:3])}, got {tuple(d.shape)}")
        d = d[:, None]
        if tuple(d.shape[-2:]) != tuple(image_size):
            d = F.interpolate(d, size=image_size, mode="nearest-exact")
        d = d[None]
    return x[None], d


def _back_project(uv_px: np.ndarray, depth_m: np.ndarray, K: np.ndarray | None) -> np.ndarray | None:
    if K is None:
        return None
    K = np.broadcast_to(np.asarray(K, dtype=np.float64), (uv_px.shape[0], 3, 3))
    fx, fy, cx, cy = K[:, 0, 0, None], K[:, 1, 1, None], K[:, 0, 2, None], K[:, 1, 2, None]
    x = (uv_px[..., 0] - cx) / fx * depth_m
    y = (uv_px[..., 1] - cy) / fy * depth_m
    return np.stack([x, y, depth_m], axis=-1)


def predict_window(
    loaded: LoadedModel,
    rgb: np.ndarray | torch.Tensor,
    depth_m: np.ndarray | torch.Tensor | None = None,
    K: np.ndarray | None = None,
    fusion: DepthFusion | None = DEFAULT_FUSION,
    T_world_camera: np.ndarray | None = None,
) -> WindowPrediction:
    """Run a full-stage model on T <= sequence_length consecutive frames (oldest first).

    Args:
        loaded: from :func:`load_model` (stage ``full``).
        rgb: (T, H0, W0, 3) frames, uint8 or float in [0, 1].
        depth_m: (T, H0, W0) registered depth [m], 0 = invalid; may be None for ``rgb_only``.
        K: (3, 3) or (T, 3, 3) camera matrix of the original image [px], for camera-frame joints.
        fusion: as for :func:`recover_sequence`.
        T_world_camera: (4, 4) or (T, 4, 4) camera poses, for the depth fusion's floor and
            upright priors of hidden knees and ankles (None: no prior).
    """
    if loaded.stage != "full" or not isinstance(loaded.model, AgorpModel):
        raise ValueError(
            f"{loaded.path}: a {loaded.stage!r}-stage checkpoint has no image model; use recover_sequence"
        )
    config = loaded.config
    size = (config.image_height, config.image_width)
    original = (int(np.shape(rgb)[1]), int(np.shape(rgb)[2]))
    x, d = preprocess(rgb, None if config.rgb_only else depth_m, size)
    if x.shape[1] > config.sequence_length:
        raise ValueError(f"window of {x.shape[1]} frames exceeds sequence_length {config.sequence_length}")
    with torch.no_grad():
        out = loaded.model(x.to(loaded.device), None if d is None else d.to(loaded.device))

    def px(t: torch.Tensor) -> np.ndarray:
        return rescale_px(t[0].double().cpu(), size, original).numpy()

    def arr(t: torch.Tensor) -> np.ndarray:
        return t[0].double().cpu().numpy()

    keypoints = px(out.keypoints_uv_px)
    depth = arr(out.depth_m)
    masked = arr(out.keep) < 0.5
    distrusted = None
    if fusion is not None and K is not None:
        depth, distrusted, _ = fuse_window(
            keypoints,
            depth,
            ~masked,
            arr(out.peak_depth_m),
            arr(out.peak_occlusion),
            K,
            fusion,
            T_world_camera=T_world_camera,
        )
    return WindowPrediction(
        image_size=original,
        peaks_uv_px=px(out.peaks_uv_px),
        peak_confidence=arr(out.peak_confidence),
        peak_occlusion=arr(out.peak_occlusion),
        peak_depth_m=arr(out.peak_depth_m),
        masked=masked,
        keypoints_uv_px=keypoints,
        depth_m=depth,
        intention_probs=arr(out.intention_probs),
        keypoints_camera_m=_back_project(keypoints, depth, K),
        occlusion_map=arr(out.occlusion[:, :, 0]),
        distrusted=distrusted,
    )


def recover_sequence(
    loaded: LoadedModel,
    peaks_uv_px: np.ndarray,
    confidence: np.ndarray,
    occlusion: np.ndarray,
    depth_m: np.ndarray,
    image_size: tuple[int, int],
    K: np.ndarray | None = None,
    T_world_camera: np.ndarray | None = None,
    fusion: DepthFusion | None = DEFAULT_FUSION,
) -> WindowPrediction:
    """Run the temporal half (OATT + TCN) on T single-frame detections of an ``image_size`` image.

    Args:
        loaded: any checkpoint from :func:`load_model`.
        peaks_uv_px: (T, 17, 2) detected joints [px of an (H0, W0) = ``image_size`` image].
        confidence: (T, 17) detection confidence in [0, 1].
        occlusion: (T, 17) occlusion probability at each detection (0 if unknown).
        depth_m: (T, 17) depth measured at each detection [m], 0 = invalid.
        image_size: (H0, W0) [px].
        K: (3, 3) or (T, 3, 3) camera matrix of that image [px], for camera-frame joints; required
            when the temporal half needs the calibration (``TemporalModel.needs_camera``).
        T_world_camera: (4, 4) or (T, 4, 4) camera pose in the robot base frame [m]; with ``K``
            required by a robot-base-frame TCN (``IntentionConfig.frame``).
        fusion: with ``K``, the recovered depths are fused with the measured ones and implausible
            bones resolved (``agorp.model.depth_fusion``, ``distrusted`` in the result); None:
            the OATT's depths as regressed.
    """
    temporal = temporal_half(loaded.model)
    if not isinstance(temporal, TemporalModel):
        raise ValueError(f"{loaded.path}: no temporal model in this checkpoint")
    uv = torch.as_tensor(np.asarray(peaks_uv_px, dtype=np.float64))
    obs = JointObservations(
        px_to_norm(uv, image_size).float()[None],
        torch.as_tensor(np.asarray(confidence, dtype=np.float32))[None],
        torch.as_tensor(np.asarray(occlusion, dtype=np.float32))[None],
        torch.as_tensor(np.asarray(depth_m, dtype=np.float32))[None],
    )
    if obs.confidence.shape[1] > loaded.config.sequence_length:
        raise ValueError(
            f"window of {obs.confidence.shape[1]} frames exceeds "
            f"sequence_length {loaded.config.sequence_length}"
        )
    camera = None
    if temporal.needs_camera:
        if K is None:
            raise ValueError(f"{loaded.path}: its temporal half needs each frame's camera matrix K")
        t = obs.confidence.shape[1]
        Ks = np.broadcast_to(np.asarray(K, dtype=np.float64), (t, 3, 3))
        Ts = None
        if T_world_camera is not None:
            Ts = np.broadcast_to(np.asarray(T_world_camera, dtype=np.float64), (t, 4, 4))[None]
        camera = camera_window(Ks[None], Ts, image_size).to(loaded.device)
    with torch.no_grad():
        out = temporal(JointObservations(*(x.to(loaded.device) for x in obs)), camera)
    keypoints = norm_to_px(out.uv_norm[0].double().cpu(), image_size).numpy()
    depth = out.depth_m[0].double().cpu().numpy()
    masked = out.keep[0].cpu().numpy() < 0.5
    distrusted = fused = None
    if fusion is not None and K is not None:
        depth, distrusted, _ = fuse_window(
            keypoints, depth, ~masked, depth_m, occlusion, K, fusion, T_world_camera=T_world_camera
        )
        fused = depth
    probs = temporal.delivered_intention_probs(out, fused, camera)
    return WindowPrediction(
        image_size=(int(image_size[0]), int(image_size[1])),
        peaks_uv_px=np.asarray(peaks_uv_px, dtype=np.float64),
        peak_confidence=np.asarray(confidence, dtype=np.float64),
        peak_occlusion=np.asarray(occlusion, dtype=np.float64),
        peak_depth_m=np.asarray(depth_m, dtype=np.float64),
        masked=masked,
        keypoints_uv_px=keypoints,
        depth_m=depth,
        intention_probs=probs[0].double().cpu().numpy(),
        keypoints_camera_m=_back_project(keypoints, depth, K),
        occlusion_map=None,
        distrusted=distrusted,
    )
