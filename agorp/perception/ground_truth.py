"""Ground-truth perception: the mannequin's true keypoints, delivered as a camera would.

Frames are sensed on a fixed grid (`rate_hz`) and arrive `latency_s` later. A frame may be
dropped (probability `dropout_rate`) and visible keypoints may carry isotropic Gaussian noise
(`keypoint_noise_m`, standard deviation per axis). Both are drawn from a generator seeded by
(seed, person, frame index), so a frame's content does not depend on when or how often it is
queried: a run replays bit for bit. A dropped frame is never replaced by fresh-looking data:
the source keeps returning the last delivered frame with its original `stamp_s`. Frames are
computed from the motion models when first due (it needs nothing from the scene) and go through
the shared `agorp.perception.source.DelayedDelivery`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from agorp.estimate import NUM_INTENTIONS, NUM_KEYPOINTS, HumanEstimate
from agorp.perception.source import DelayedDelivery

__all__ = ["GroundTruthSource", "TrueHuman"]

_VELOCITY_STEP_S = 1e-3  # central-difference step for the true joint velocities
_BLOCK_FRAMES = 64  # frames of truth evaluated per call of the motion model


class TrueHuman(Protocol):
    """A simulated person's true motion (satisfied by `robots.human.motion.MotionSequence`)."""

    def keypoints(self, t_s: np.ndarray) -> np.ndarray:  # (N,) -> (N, 17, 3) world [m]
        ...

    def intention(self, t_s: np.ndarray) -> np.ndarray:  # (N,) -> (N,) int class index
        ...


class GroundTruthSource:
    """Delivers `HumanEstimate`s of `humans` (track ids = their order) as of a query time."""

    name = "ground_truth"
    position_uncertainty_m = 0.05  # the stack's Z_d (control.ssm.SsmParameters)
    confirmation_frames = 1  # every person from their first frame

    def __init__(
        self,
        humans: list[TrueHuman],
        *,
        rate_hz: float,
        latency_s: float,
        keypoint_noise_m: float = 0.0,
        dropout_rate: float = 0.0,
        seed: int = 0,
    ) -> None:
        if rate_hz <= 0.0 or latency_s < 0.0 or keypoint_noise_m < 0.0 or not 0.0 <= dropout_rate < 1.0:
            raise ValueError(
                "GroundTruthSource: need rate_hz > 0, latency_s >= 0, keypoint_noise_m >= 0, "
                f"0 <= dropout_rate < 1 (got {rate_hz}, {latency_s}, {keypoint_noise_m}, {dropout_rate})"
            )
        self._humans = list(humans)
        self._period_s = 1.0 / rate_hz
        self.rate_hz = float(rate_hz)
        self.latency_s = latency_s
        self._delivery = DelayedDelivery(rate_hz, latency_s)
        self._sensed_until = -1  # frames 0.._sensed_until are in the delivery buffer
        self._noise_m = keypoint_noise_m
        self._dropout_rate = dropout_rate
        self._seed = seed
        self._truth: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def is_frame_time(self, t_s: float) -> bool:
        """Whether a frame is sensed at ``t_s`` [s]."""
        return self._delivery.frame_index(t_s) is not None

    def sense(self, t_s: float, scene: object) -> None:
        """Nothing to read from the scene: the truth comes from the motion models (see observe)."""

    def _true_frame(self, track_id: int, index: int) -> tuple[np.ndarray, np.ndarray, int]:
        """True keypoints (17, 3) [m], velocities (17, 3) [m/s] and intention of frame `index`,
        evaluated a block of frames at a time (one call of the motion model per block)."""
        block = index // _BLOCK_FRAMES
        key = (track_id, block)
        if key not in self._truth:
            human = self._humans[track_id]
            t = (block * _BLOCK_FRAMES + np.arange(_BLOCK_FRAMES)) * self._period_s
            times = np.concatenate([t, t - _VELOCITY_STEP_S, t + _VELOCITY_STEP_S])
            kp = human.keypoints(times).reshape(3, _BLOCK_FRAMES, NUM_KEYPOINTS, 3)
            velocity = (kp[2] - kp[1]) / (2 * _VELOCITY_STEP_S)
            self._truth[key] = (kp[0], velocity, np.asarray(human.intention(t)))
            self._truth.pop((track_id, block - 2), None)  # bounded memory over long runs
        position, velocity, intention = self._truth[key]
        i = index - block * _BLOCK_FRAMES
        return position[i], velocity[i], int(intention[i])

    def _sense(self, track_id: int, index: int) -> HumanEstimate | None:
        rng = np.random.default_rng([self._seed, track_id, index])
        dropped = rng.random() < self._dropout_rate
        if dropped:
            return None
        t = index * self._period_s
        true_position, velocity, intention = self._true_frame(track_id, index)
        noise = rng.normal(0.0, self._noise_m, size=(NUM_KEYPOINTS, 3)) if self._noise_m else 0.0
        position = true_position + noise
        probs = np.zeros(NUM_INTENTIONS)
        probs[intention] = 1.0
        return HumanEstimate.checked(
            stamp_s=t,
            keypoints_world_m=position,
            confidence=np.ones(NUM_KEYPOINTS),
            occluded=np.zeros(NUM_KEYPOINTS, dtype=bool),
            velocity_world_mps=velocity,
            intention_probs=probs,
            track_id=track_id,
            source=self.name,
        )

    def observe(self, now_s: float) -> tuple[HumanEstimate, ...]:
        """The newest delivered estimate of each person as of `now_s` [s] (non-decreasing from
        call to call, as the loop asks); a person with no delivered frame yet is left out."""
        newest = int(np.floor((now_s - self.latency_s) / self._period_s + 1e-9))
        for index in range(max(self._sensed_until + 1, newest - 63, 0), newest + 1):
            sensed = (self._sense(track_id, index) for track_id in range(len(self._humans)))
            self._delivery.push(index, [e for e in sensed if e is not None])
        self._sensed_until = max(self._sensed_until, newest)
        return self._delivery.observe(now_s)
