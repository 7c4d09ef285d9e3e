"""The perception-source protocol of the closed loop, and its one delayed-delivery buffer.

Every source (``ground_truth``, ``emulated``, ``agorp``; registered in
``agorp.perception.registry``) senses on a fixed frame grid ``t_k = k / rate_hz`` and delivers
what it sensed at ``t_k + latency_s`` in *simulation* time, whatever the CPU took. The loop calls
``sense(t_k, scene)`` at each frame time (``is_frame_time``) with a :class:`SceneView` of the
simulator at that instant; the source reads from it what a real sensor of its kind could (the
emulator: true joints and their visibility; ``agorp``: a rendered RGB-D frame and the camera
calibration; ``ground_truth``: the true joints) and pushes its estimates into its
:class:`DelayedDelivery`. ``observe(now_s)`` returns, per track, the newest estimate delivered by
``now_s``. A frame without an estimate of a person (dropped, not detected) is never replaced by
fresh-looking data: the previous delivered one comes back with its old ``stamp_s``. Every
delivered estimate carries its frame's index (``HumanEstimate.frame_index``).
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Iterable
from typing import Protocol, runtime_checkable

import numpy as np

from agorp.estimate import HumanEstimate

__all__ = ["DelayedDelivery", "PerceptionSource", "RgbdFrame", "SceneView"]

_GRID_TOLERANCE_S = 1e-6  # a stamp within this of the frame grid is on it
_MIN_HISTORY_FRAMES = 64


class RgbdFrame(Protocol):
    """A rendered camera frame: ``rgb`` (H, W, 3) uint8, ``depth_m`` (H, W) [m] (0 invalid),
    ``K`` (3, 3) [px], ``T_world_camera`` (4, 4) (camera -> world, OpenCV camera axes)."""

    rgb: np.ndarray
    depth_m: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray


class SceneView(Protocol):
    """The simulator at a frame time, as a source may read it (implemented by the loop)."""

    names: tuple[str, ...]  # the people, in track-id order of the oracle sources

    def true_keypoints(self, name: str) -> np.ndarray:  # (17, 3) world [m]
        ...

    def true_intention(self, name: str) -> int: ...

    def visible_joints(self, name: str) -> np.ndarray:  # (17,) bool, seen by the perceiving camera
        ...

    def render(self, width_px: int, height_px: int) -> RgbdFrame:  # the perceiving camera
        ...

    def robot_pixels(self, frame: RgbdFrame) -> np.ndarray:  # (H, W) bool: the robot's own pixels
        ...

    # (H, W) [m]: the empty cell's depth from a static camera; None from one that moves
    def background_depth(self, frame: RgbdFrame) -> np.ndarray | None: ...


@runtime_checkable
class PerceptionSource(Protocol):
    """What the loop asks of a perception source."""

    name: str
    rate_hz: float
    latency_s: float
    position_uncertainty_m: float  # Z_d: bound on its joints' position error [m] (the loop's occupancy)
    # frames in a row in which a person must be seen before they are first delivered (1: from the
    # first); until the source has sensed that many, "no one delivered" does not mean "no one there"
    confirmation_frames: int

    def is_frame_time(self, t_s: float) -> bool: ...

    def sense(self, t_s: float, scene: SceneView) -> None: ...

    def observe(self, now_s: float) -> tuple[HumanEstimate, ...]: ...


class DelayedDelivery:
    """Per-track history of sensed estimates, delivered ``latency_s`` after their frame time.

    Args:
        rate_hz: frame rate [Hz]; frame k is sensed at ``k / rate_hz``.
        latency_s: sense-to-delivery delay [s].
    """

    def __init__(self, rate_hz: float, latency_s: float) -> None:
        self.rate_hz = float(rate_hz)
        self.latency_s = float(latency_s)
        self._period_s = 1.0 / self.rate_hz
        self._history = max(_MIN_HISTORY_FRAMES, math.ceil(self.latency_s * self.rate_hz) + 8)
        self._tracks: dict[int, deque[tuple[int, HumanEstimate]]] = {}

    def frame_index(self, t_s: float) -> int | None:
        """Index k of the frame sensed at ``t_s = k / rate_hz`` [s], or None if off the grid."""
        k = round(float(t_s) * self.rate_hz)
        return k if k >= 0 and abs(k * self._period_s - float(t_s)) <= _GRID_TOLERANCE_S else None

    def frame_time(self, index: int) -> float:
        """Sense time [s] of frame ``index``."""
        return index * self._period_s

    def push(self, index: int, estimates: Iterable[HumanEstimate]) -> None:
        """Store frame ``index``'s estimates (one per track seen in it); frames come in order.
        Each is numbered with ``index`` (its ``frame_index``, the sensor's frame counter)."""
        for estimate in estimates:
            if estimate.frame_index != index:
                estimate = dataclasses.replace(estimate, frame_index=index)
            track = self._tracks.get(estimate.track_id)
            if track is None:
                track = self._tracks[estimate.track_id] = deque(maxlen=self._history)
            if track and track[-1][0] >= index:
                raise ValueError(
                    f"DelayedDelivery.push: frame {index} of track {estimate.track_id} is not after "
                    f"frame {track[-1][0]}"
                )
            track.append((index, estimate))

    def held(self, track_id: int) -> int:
        """Frames of ``track_id`` held now (bounded: what latency can still make the newest)."""
        return len(self._tracks.get(track_id, ()))

    def observe(self, now_s: float) -> tuple[HumanEstimate, ...]:
        """The newest delivered estimate of each track as of ``now_s`` [s], in track-id order; a
        track with nothing delivered yet is left out."""
        newest = math.floor((float(now_s) - self.latency_s) * self.rate_hz + 1e-9)
        estimates = []
        for track_id in sorted(self._tracks):
            for index, estimate in reversed(self._tracks[track_id]):
                if index <= newest:
                    estimates.append(estimate)
                    break
        return tuple(estimates)
