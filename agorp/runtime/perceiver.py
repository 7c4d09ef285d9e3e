"""The runtime perception: camera frames (or 2-D detections) in, :class:`HumanEstimate` out.

:class:`Perceiver` runs the whole AGORP model on an RGB-D stream; :class:`DetectionPerceiver`
runs only the temporal half (OATT + TCN) on 2-D detections that come from elsewhere (another
detector, or the emulated source). Both keep the joint observations of the last T frames
(T = the model's ``sequence_length``) and, on every ``push``:

1. (``Perceiver`` only) preprocess the new frame as :func:`agorp.model.inference.preprocess`
   does and run the image model on it alone: its peaks, confidences, occlusion and depth at each
   peak join the window. The older frames' observations are kept, not recomputed: the image
   model is per frame, so this equals running :func:`~agorp.model.inference.predict_window` on
   the window (``tests/test_perceiver.py`` checks it).
2. Run the temporal model on the window. Before T frames have arrived the window is shorter, as
   :func:`~agorp.model.inference.predict_window` and ``recover_sequence`` accept: no padding;
   the OATT gives a window of T' < T frames the last T' time encodings, so the newest frame always
   has the same encoding. An estimate is therefore returned from the first frame on.
3. Build the estimate of the newest frame, in the world frame:

   - ``keypoints_world_m``: the recovered joint ``(u, v)`` (original image pixels) and its
     depth z back-projected with ``K`` (``X = (u - cx) z / fx``, ``Y = (v - cy) z /
     fy``, ``Z = z``, OpenCV camera frame), then mapped by ``T_world_camera``. z is the OATT's
     depth fused with the measured one (``fusion``, :mod:`agorp.model.depth_fusion`): the
     sensor's where it sees the person, the person's measured depth elsewhere;
   - ``occluded``: the joints the OATT masked (confidence below its learned threshold), joints
     the fusion distrusted for an implausible bone, and joints without a depth (only with
     ``no_oatt``, where depth is the measurement: 0 = invalid; their position is NaN);
   - ``confidence``: the single-frame confidence of each joint (heatmap peak, or the
     detector's), in [0, 1]; 0 for a distrusted joint and a joint without depth;
   - ``velocity_world_mps``: backward finite difference of the recovered world positions of the
     newest two frames of the window, ``(p[-1] - p[-2]) / (t[-1] - t[-2])``, for joints kept in
     both frames and frames at most ``max_velocity_gap_s`` apart; NaN otherwise (and NaN on the
     first frame);
   - ``intention_probs``: the TCN's softmax at the newest frame (causal: it sees the window only),
     renormalised in float64 to sum to 1;
   - ``stamp_s``: the frame's sense time as pushed, never the time it was computed.

``push`` returns None when fewer than ``min_kept_joints`` joints of the newest frame were kept
(the model does not see a person there; the frame still joins the window). A gap of more than
``max_gap_s`` between two pushed frames empties the window first: a stale history is not a motion
history. Frames must come in increasing ``stamp_s``; the model assumes they are consecutive at
the rate it was trained at.

Bad calibration (non-finite ``K``, a ``T_world_camera`` that is not a rigid transform) raises
:class:`~agorp.errors.AgorpInputError` at construction (:meth:`CameraCalibration.checked`); so do
bad window options (:class:`WindowOptions`), a checkpoint that is missing or of the wrong stage,
and a frame of the wrong shape or type.
"""

from __future__ import annotations

import math
from collections import deque
from pathlib import Path
from typing import Annotated, NamedTuple

import numpy as np
import torch
from pydantic import BeforeValidator, Field

from agorp.errors import AgorpInputError, invalid_input
from agorp.estimate import NUM_KEYPOINTS, HumanEstimate
from agorp.model.agorp_model import AgorpModel, temporal_half
from agorp.model.camera_window import camera_window
from agorp.model.coordinates import norm_to_px, px_to_norm
from agorp.model.depth_fusion import DEFAULT_FUSION, DepthFusion, fuse_window
from agorp.model.inference import LoadedModel, load_model, preprocess
from agorp.model.oatt import JointObservations
from agorp.model.temporal_model import TemporalModel
from agorp.runtime.calibration import CameraCalibration
from robots.config_model import NonNegativeInt, PositiveFloat, PositiveInt, as_tuple, config_model

__all__ = [
    "DetectionPerceiver",
    "FrameObservation",
    "Perceiver",
    "TrackWindow",
    "WindowOptions",
    "WindowResult",
    "estimate_from_window",
]


class FrameObservation(NamedTuple):
    """One frame's single-frame detections, as the temporal model reads them.

    Attributes:
        stamp_s: sense time [s].
        uv_norm: (17, 2) joint coordinates, normalised (``agorp.model.coordinates``).
        confidence: (17,) detection confidence in [0, 1].
        occlusion: (17,) occlusion probability at each detection (0 if unknown).
        depth_m: (17,) depth measured at each detection [m], 0 = invalid.
    """

    stamp_s: float
    uv_norm: np.ndarray
    confidence: np.ndarray
    occlusion: np.ndarray
    depth_m: np.ndarray


class WindowResult(NamedTuple):
    """The temporal model's output for the current window of T' frames (oldest first).

    Attributes:
        stamps_s: (T',) sense times [s].
        keypoints_uv_px: (T', 17, 2) recovered joints [original image px].
        depth_m: (T', 17) recovered camera z [m] (no_oatt: measured, 0 = unknown).
        kept: (T', 17) True where the OATT kept the detection (False: replaced by [MASK]).
        confidence: (T', 17) detection confidence in [0, 1].
        intention_probs: (T', 12) per-frame intention probabilities.
        distrusted: (T', 17) True where depth fusion distrusted a joint for an implausible bone
            (``agorp.model.depth_fusion``; all False without fusion).
        measured: (T', 17) True where a joint's depth is the sensor's own measurement of the
            person (all False without fusion).
    """

    stamps_s: np.ndarray
    keypoints_uv_px: np.ndarray
    depth_m: np.ndarray
    kept: np.ndarray
    confidence: np.ndarray
    intention_probs: np.ndarray
    distrusted: np.ndarray
    measured: np.ndarray


@config_model(invalid_input)
class WindowOptions:
    """The window options every perceiver takes (see :class:`Perceiver` for each).

    Attributes:
        track_id: identifier put on every estimate (>= 0).
        image_size: (H, W) [px] of the frames ``camera_K`` refers to; None: the first frame's.
        max_gap_s: a larger gap between frames empties the window [s]; None: never.
        max_velocity_gap_s: frames further apart give no velocity (NaN) [s]; None: any gap.
        min_kept_joints: fewer kept joints in the newest frame -> no estimate, in [0, 17].
    """

    track_id: NonNegativeInt = 0
    image_size: Annotated[tuple[PositiveInt, PositiveInt] | None, BeforeValidator(as_tuple)] = None
    max_gap_s: PositiveFloat | None = 0.5
    max_velocity_gap_s: PositiveFloat | None = 0.2
    min_kept_joints: Annotated[int, Field(ge=0, le=NUM_KEYPOINTS)] = 3


class _TemporalWindow:
    """Shared part: the window of observations, the temporal model and the estimate."""

    owner = "DetectionPerceiver"
    source = "agorp"

    def __init__(
        self,
        loaded: LoadedModel,
        camera_K: np.ndarray,
        T_world_camera: np.ndarray,
        image_size: tuple[int, int] | None,
        track_id: int,
        max_gap_s: float | None,
        max_velocity_gap_s: float | None,
        min_kept_joints: int,
        fusion: DepthFusion | None = DEFAULT_FUSION,
    ) -> None:
        self.calibration = CameraCalibration.checked(camera_K, T_world_camera, owner=self.owner)
        options = WindowOptions(
            track_id=track_id,
            image_size=image_size,
            max_gap_s=max_gap_s,
            max_velocity_gap_s=max_velocity_gap_s,
            min_kept_joints=min_kept_joints,
        )
        self.loaded = loaded
        model = loaded.model
        self.temporal: TemporalModel = temporal_half(model)
        if not isinstance(self.temporal, TemporalModel):
            raise AgorpInputError(f"{loaded.path}: no temporal model in this checkpoint")
        self.track_id = options.track_id
        self.image_size = options.image_size
        self.max_gap_s = options.max_gap_s
        self.max_velocity_gap_s = options.max_velocity_gap_s
        self.min_kept_joints = options.min_kept_joints
        self.fusion = fusion
        self.sequence_length = loaded.config.sequence_length
        self._window: deque[FrameObservation] = deque(maxlen=self.sequence_length)
        self._calibrations: deque[CameraCalibration] = deque(maxlen=self.sequence_length)  # per frame
        self.last_window: WindowResult | None = None

    @property
    def config(self):
        """The model's :class:`~agorp.model.AgorpConfig`."""
        return self.loaded.config

    @property
    def frames(self) -> int:
        """Frames in the window now (at most T)."""
        return len(self._window)

    def reset(self) -> None:
        """Forget the window (e.g. after the person was lost)."""
        self._window.clear()
        self._calibrations.clear()
        self.last_window = None

    def _check_stamp(self, stamp_s) -> float:
        """A finite sense time after the previous frame's [s] (checked before anything changes)."""
        if not np.isscalar(stamp_s) or not math.isfinite(float(stamp_s)):
            raise AgorpInputError(f"{self.owner}.push: stamp_s = {stamp_s!r}: must be a finite time [s]")
        stamp = float(stamp_s)
        if self._window and stamp <= self._window[-1].stamp_s:
            raise AgorpInputError(
                f"{self.owner}.push: stamp_s = {stamp!r} is not after the previous frame's "
                f"{self._window[-1].stamp_s!r}"
            )
        return stamp

    def _check_size(self, size: tuple[int, int]) -> tuple[int, int]:
        if self.image_size is None:
            self.image_size = size  # the first frame fixes the size K refers to
        elif size != self.image_size:
            raise AgorpInputError(
                f"{self.owner}.push: frame of {size[1]}x{size[0]} px, expected "
                f"{self.image_size[1]}x{self.image_size[0]} (the size camera_K refers to)"
            )
        return size

    def _run_window(self) -> WindowResult:
        w = list(self._window)
        device = self.loaded.device
        obs = JointObservations(
            *(
                torch.from_numpy(np.stack([getattr(f, name) for f in w]).astype(np.float32))[None].to(device)
                for name in ("uv_norm", "confidence", "occlusion", "depth_m")
            )
        )
        camera = None
        if self.temporal.needs_camera:  # robot-base TCN or canonical zoom: each frame's own calibration
            camera = camera_window(
                np.stack([c.K for c in self._calibrations])[None],
                np.stack([c.T_world_camera for c in self._calibrations])[None],
                self.image_size,
            ).to(device)
        with torch.inference_mode():
            out = self.temporal(obs, camera)
        uv_px = norm_to_px(out.uv_norm[0].double().cpu(), self.image_size).numpy()
        kept = out.keep[0].cpu().numpy() >= 0.5
        depth = out.depth_m[0].double().cpu().numpy()
        distrusted, measured = np.zeros_like(kept), np.zeros_like(kept)
        if self.fusion is not None:
            depth, distrusted, measured = fuse_window(
                uv_px,
                depth,
                kept,
                np.stack([f.depth_m for f in w]),
                np.stack([f.occlusion for f in w]),
                np.stack([c.K for c in self._calibrations]),
                self.fusion,
                T_world_camera=np.stack([c.T_world_camera for c in self._calibrations]),
            )
        probs = self.temporal.delivered_intention_probs(
            out, depth if self.fusion is not None else None, camera
        )
        return WindowResult(
            stamps_s=np.array([f.stamp_s for f in w]),
            keypoints_uv_px=uv_px,
            depth_m=depth,
            kept=kept,
            confidence=np.stack([f.confidence for f in w]).astype(np.float64),
            intention_probs=probs[0].double().cpu().numpy(),
            distrusted=distrusted,
            measured=measured,
        )

    def _push_observation(self, frame: FrameObservation, frame_index: int) -> HumanEstimate | None:
        if (
            self._window
            and self.max_gap_s is not None
            and frame.stamp_s - self._window[-1].stamp_s > self.max_gap_s
        ):
            self._window.clear()
            self._calibrations.clear()
        self._window.append(frame)
        self._calibrations.append(self.calibration)
        result = self._run_window()
        self.last_window = result
        return estimate_from_window(
            result,
            self.calibration,
            track_id=self.track_id,
            max_velocity_gap_s=self.max_velocity_gap_s,
            min_kept_joints=self.min_kept_joints,
            source=self.source,
            frame_index=frame_index,
        )


def estimate_from_window(
    result: WindowResult,
    calibration: CameraCalibration,
    *,
    track_id: int = 0,
    max_velocity_gap_s: float | None = 0.2,
    min_kept_joints: int = 3,
    source: str = "agorp",
    frame_index: int = -1,
) -> HumanEstimate | None:
    """The newest frame of ``result`` as a world-frame :class:`HumanEstimate` (module docstring),
    numbered ``frame_index``, or None when fewer than ``min_kept_joints`` of its joints were kept."""
    kept = result.kept[-1]
    if int(kept.sum()) < min_kept_joints:
        return None
    depth = result.depth_m
    has_depth = np.isfinite(depth) & (depth > 0.0)  # (T', 17)
    world = calibration.pixel_to_world(
        result.keypoints_uv_px, np.where(has_depth, depth, np.nan)
    )  # (T', 17, 3)
    trusted = ~result.distrusted  # (T', 17)
    occluded = ~kept | ~has_depth[-1] | ~trusted[-1]
    confidence = np.where(has_depth[-1] & trusted[-1], np.clip(result.confidence[-1], 0.0, 1.0), 0.0)
    velocity = np.full((NUM_KEYPOINTS, 3), np.nan)
    if len(result.stamps_s) >= 2:
        dt = float(result.stamps_s[-1] - result.stamps_s[-2])
        if max_velocity_gap_s is None or dt <= max_velocity_gap_s:
            both = kept & result.kept[-2] & has_depth[-1] & has_depth[-2] & trusted[-1] & trusted[-2]
            velocity[both] = (world[-1, both] - world[-2, both]) / dt
    probs = result.intention_probs[-1]
    return HumanEstimate.checked(
        stamp_s=float(result.stamps_s[-1]),
        keypoints_world_m=world[-1],
        confidence=confidence,
        occluded=occluded,
        velocity_world_mps=velocity,
        intention_probs=probs / probs.sum(),
        track_id=track_id,
        source=source,
        frame_index=frame_index,
    )


class Perceiver(_TemporalWindow):
    """AGORP on an RGB-D stream: frames in, world-frame :class:`HumanEstimate` out.

    Args:
        checkpoint_path: a full-stage checkpoint (``agorp train``, ``best.pt`` / ``last.pt``).
        camera_K: (3, 3) camera matrix of the pushed frames [px].
        T_world_camera: (4, 4) camera pose (camera-frame points -> world frame) [m].
        track_id: identifier put on every estimate.
        device: torch device the model runs on.
        image_size: (H, W) [px] of the frames ``camera_K`` refers to; None: the first frame's.
        max_gap_s: a larger gap between frames empties the window [s]; None: never.
        max_velocity_gap_s: frames further apart give no velocity (NaN) [s]; None: any gap.
        min_kept_joints: fewer kept joints in the newest frame -> ``push`` returns None.
        fusion: how the recovered depths are fused with the measured ones
            (``agorp.model.depth_fusion``); None: the OATT's depths as regressed.

    Raises:
        AgorpInputError: bad calibration or arguments, a missing or temporal-stage checkpoint.
    """

    owner = "Perceiver"
    source = "agorp"

    def __init__(
        self,
        checkpoint_path: Path | str,
        camera_K: np.ndarray,
        T_world_camera: np.ndarray,
        *,
        track_id: int = 0,
        device: str | torch.device = "cpu",
        image_size: tuple[int, int] | None = None,
        max_gap_s: float | None = 0.5,
        max_velocity_gap_s: float | None = 0.2,
        min_kept_joints: int = 3,
        fusion: DepthFusion | None = DEFAULT_FUSION,
    ) -> None:
        calibration = CameraCalibration.checked(camera_K, T_world_camera, owner=self.owner)  # before loading
        loaded = load_model(checkpoint_path, device)
        if loaded.stage != "full" or not isinstance(loaded.model, AgorpModel):
            raise AgorpInputError(
                f"{loaded.path}: a {loaded.stage!r}-stage checkpoint has no image model; "
                "use DetectionPerceiver for 2-D detections"
            )
        super().__init__(
            loaded,
            calibration.K,
            calibration.T_world_camera,
            image_size,
            track_id,
            max_gap_s,
            max_velocity_gap_s,
            min_kept_joints,
            fusion,
        )
        self.model: AgorpModel = loaded.model

    def observe_frame(self, stamp_s: float, rgb: np.ndarray, depth: np.ndarray | None) -> FrameObservation:
        """Run the image model on one frame; returns its observation without pushing it.

        Args:
            stamp_s: sense time [s].
            rgb: (H, W, 3) uint8 colour image.
            depth: (H, W) registered depth, float [m] or uint16 [mm]; 0 (and non-finite or
                negative values) = invalid. May be None only for an ``rgb_only`` model.
        """
        owner = f"{self.owner}.push"
        rgb = np.asarray(rgb)
        if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
            raise AgorpInputError(f"{owner}: rgb must be (H, W, 3) uint8, got {rgb.shape} {rgb.dtype}")
        size = (int(rgb.shape[0]), int(rgb.shape[1]))
        depth_m = None
        if depth is None:
            if not self.config.rgb_only:
                raise AgorpInputError(f"{owner}: depth is required (the model is not rgb_only)")
        else:
            depth = np.asarray(depth)
            if depth.shape != size:
                raise AgorpInputError(f"{owner}: depth must be (H, W) = {size} like rgb, got {depth.shape}")
            if depth.dtype == np.uint16:
                depth_m = depth.astype(np.float32) / 1000.0
            elif np.issubdtype(depth.dtype, np.floating):
                depth_m = np.where(np.isfinite(depth) & (depth > 0.0), depth, 0.0).astype(np.float32)
            else:
                raise AgorpInputError(f"{owner}: depth must be float [m] or uint16 [mm], got {depth.dtype}")
        model_size = self.model.image_size
        x, d = preprocess(rgb[None], None if self.config.rgb_only else depth_m[None], model_size)
        device = self.loaded.device
        with torch.inference_mode():
            f = self.model.forward_frames(x[0].to(device), None if d is None else d[0].to(device))
        return FrameObservation(
            stamp_s=float(stamp_s),
            uv_norm=px_to_norm(f.peaks_uv_px[0].cpu(), model_size).numpy(),
            confidence=f.peak_confidence[0].cpu().numpy(),
            occlusion=f.peak_occlusion[0].cpu().numpy(),
            depth_m=f.peak_depth_m[0].cpu().numpy(),
        )

    def push(
        self, stamp_s: float, rgb: np.ndarray, depth: np.ndarray | None, *, frame_index: int = -1
    ) -> HumanEstimate | None:
        """Add the frame sensed at ``stamp_s`` [s] (see :meth:`observe_frame` for the arrays) and
        return the estimate for it, or None when the model does not see a person. ``frame_index``:
        the camera driver's frame counter, carried into the estimate (a stalled driver repeats it,
        and the safety loop then discards the repetition); -1 if the driver has none."""
        stamp = self._check_stamp(stamp_s)
        rgb = np.asarray(rgb)
        if rgb.ndim == 3:  # other shapes: observe_frame says what is wrong
            self._check_size((int(rgb.shape[0]), int(rgb.shape[1])))
        return self._push_observation(self.observe_frame(stamp, rgb, depth), int(frame_index))


class DetectionPerceiver(_TemporalWindow):
    """The temporal half (OATT + TCN) on 2-D detections: for the emulated source, or any detector.

    Args:
        checkpoint_path: a full- or temporal-stage checkpoint.
        camera_K: (3, 3) camera matrix of the image the detections are in [px].
        T_world_camera: (4, 4) camera pose [m].
        image_size: (H, W) [px] of that image (normalises the coordinates).
        track_id, device, max_gap_s, max_velocity_gap_s, min_kept_joints, fusion: as for
            :class:`Perceiver`.

    Raises:
        AgorpInputError: bad calibration or arguments, a missing checkpoint.
    """

    owner = "DetectionPerceiver"
    source = "agorp-detections"

    def __init__(
        self,
        checkpoint_path: Path | str,
        camera_K: np.ndarray,
        T_world_camera: np.ndarray,
        image_size: tuple[int, int],
        *,
        track_id: int = 0,
        device: str | torch.device = "cpu",
        max_gap_s: float | None = 0.5,
        max_velocity_gap_s: float | None = 0.2,
        min_kept_joints: int = 3,
        fusion: DepthFusion | None = DEFAULT_FUSION,
    ) -> None:
        calibration = CameraCalibration.checked(camera_K, T_world_camera, owner=self.owner)
        if image_size is None:
            raise AgorpInputError(f"{self.owner}: image_size is required (height, width) [px]")
        super().__init__(
            load_model(checkpoint_path, device),
            calibration.K,
            calibration.T_world_camera,
            image_size,
            track_id,
            max_gap_s,
            max_velocity_gap_s,
            min_kept_joints,
            fusion,
        )

    def push(
        self,
        stamp_s: float,
        keypoints_uv_px: np.ndarray,
        confidence: np.ndarray,
        depth_m: np.ndarray | None = None,
        occlusion: np.ndarray | None = None,
        *,
        frame_index: int = -1,
    ) -> HumanEstimate | None:
        """Add one frame's detections and return the estimate for it (or None, see the module).

        Args:
            stamp_s: sense time [s].
            keypoints_uv_px: (17, 2) detected joints [px of the ``image_size`` image]; a
                non-finite row is a missed joint (confidence 0, image centre, no depth).
            confidence: (17,) detection confidence, clipped to [0, 1].
            depth_m: (17,) depth measured at each joint [m], 0 / NaN = invalid; None: no depth.
            occlusion: (17,) occlusion probability at each joint; None: 0 (unknown).
            frame_index: the camera's frame counter, as for :meth:`Perceiver.push`.
        """
        owner = f"{self.owner}.push"
        stamp = self._check_stamp(stamp_s)
        uv = np.asarray(keypoints_uv_px, dtype=np.float64)
        arrays = {"confidence": confidence, "depth_m": depth_m, "occlusion": occlusion}
        if uv.shape != (NUM_KEYPOINTS, 2):
            raise AgorpInputError(f"{owner}: keypoints_uv_px must be (17, 2), got {uv.shape}")
        values = {}
        for name, value in arrays.items():
            a = np.zeros(NUM_KEYPOINTS) if value is None else np.asarray(value, dtype=np.float64)
            if a.shape != (NUM_KEYPOINTS,):
                raise AgorpInputError(f"{owner}: {name} must be (17,), got {a.shape}")
            values[name] = np.where(np.isfinite(a), a, 0.0)
        missed = ~np.isfinite(uv).all(axis=1)
        uv_norm = px_to_norm(torch.from_numpy(np.where(missed[:, None], 0.0, uv)), self.image_size).numpy()
        uv_norm[missed] = 0.5
        frame = FrameObservation(
            stamp_s=stamp,
            uv_norm=uv_norm,
            confidence=np.where(missed, 0.0, np.clip(values["confidence"], 0.0, 1.0)),
            occlusion=np.clip(values["occlusion"], 0.0, 1.0),
            depth_m=np.where(missed | (values["depth_m"] < 0.0), 0.0, values["depth_m"]),
        )
        return self._push_observation(frame, int(frame_index))


class TrackWindow(_TemporalWindow):
    """One tracked person's window in a multi-person pipeline (``agorp.perception.agorp_source``).

    The model is loaded once and shared by every track; each push carries the calibration of
    its own frame (a robot-mounted camera moves), which places that frame's estimate in the world.

    Args:
        loaded: a checkpoint from :func:`~agorp.model.inference.load_model` with a temporal half.
        image_size: (H, W) [px] of the frames the observations are in.
        track_id, max_gap_s, max_velocity_gap_s, min_kept_joints, fusion: as for :class:`Perceiver`.
    """

    owner = "TrackWindow"
    source = "agorp"

    def __init__(
        self,
        loaded: LoadedModel,
        image_size: tuple[int, int],
        *,
        track_id: int = 0,
        max_gap_s: float | None = 0.5,
        max_velocity_gap_s: float | None = 0.2,
        min_kept_joints: int = 3,
        fusion: DepthFusion | None = DEFAULT_FUSION,
    ) -> None:
        super().__init__(
            loaded,
            np.eye(3),
            np.eye(4),
            image_size,
            track_id,
            max_gap_s,
            max_velocity_gap_s,
            min_kept_joints,
            fusion,
        )

    def push(
        self,
        stamp_s: float,
        keypoints_uv_px: np.ndarray,
        confidence: np.ndarray,
        occlusion: np.ndarray,
        depth_m: np.ndarray,
        calibration: CameraCalibration,
        *,
        frame_index: int = -1,
    ) -> HumanEstimate | None:
        """Add one frame's crop observations (17 joints each, frame pixels, depth [m], 0 invalid)
        and return the estimate for it in the world frame of ``calibration`` (or None), numbered
        ``frame_index`` (the camera's frame counter, as for :meth:`Perceiver.push`)."""
        stamp = self._check_stamp(stamp_s)
        uv_norm = px_to_norm(torch.from_numpy(np.asarray(keypoints_uv_px, dtype=np.float64)), self.image_size)
        frame = FrameObservation(
            stamp_s=stamp,
            uv_norm=uv_norm.numpy(),
            confidence=np.clip(np.asarray(confidence, dtype=np.float64), 0.0, 1.0),
            occlusion=np.clip(np.asarray(occlusion, dtype=np.float64), 0.0, 1.0),
            depth_m=np.maximum(np.nan_to_num(np.asarray(depth_m, dtype=np.float64)), 0.0),
        )
        self.calibration = calibration
        return self._push_observation(frame, int(frame_index))
