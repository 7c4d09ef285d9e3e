"""Emulated perception: what a single-camera keypoint estimator would report, without running one.

A :class:`~agorp.perception.source.PerceptionSource`. At each camera frame time the loop calls
``sense(t, scene)``, which captures every person: ``capture(stamp_s, track_id, keypoints, velocity,
intention, visible)`` with the person's true state and which joints the camera sees on the scene
*at that time* (``robots.cell.visibility.KeypointVisibility``). Delivery is the shared
:class:`~agorp.perception.source.DelayedDelivery`: ``observe(now_s)`` returns, per track, the
newest frame that has arrived (``stamp_s + latency_s <= now_s``); a frame that was dropped or was
no detection is never replaced by fresh-looking data: the previous delivered frame comes back
with its old ``stamp_s``; a person never delivered is left out.

What one frame reports (all defaults are constructor arguments):

- **Detection.** A frame is lost with probability ``dropout_rate``; a frame in which fewer than
  ``min_visible_joints`` (3) joints are visible is not a detection (the person is not found). Both
  are treated alike: nothing is delivered for that frame.
- **Visible joints**: truth + isotropic Gaussian noise, ``keypoint_noise_m`` (0.02 m) standard
  deviation per axis, i.e. a 3-D RMS error of sqrt(3) x 0.02 = 3.5 cm. Basis: RGB-D body trackers
  (2-D keypoints lifted with depth, e.g. Azure Kinect body tracking) evaluated against marker-based
  motion capture at 1-3 m report joint errors of a few centimetres, growing with distance and
  occlusion; 2 cm per axis is the middle of that range. It is an assumption of this emulator, not a
  measurement of ours. Confidence uniform in ``visible_confidence`` (0.7-1.0).
- **Occluded joints** (``occluded`` True): confidence uniform in ``occluded_confidence``
  (0.05-0.3), and the position a detector with a body prior would guess, never the truth: the
  track's reference pose (each joint's last delivered position; a neutral standing template on the
  first detection) carried rigidly (yaw about world z + translation, least squares on the joints
  visible now) onto the current visible joints, plus Gaussian noise ``occluded_noise_m`` (0.15 m)
  per axis. A hidden arm that moved is therefore reported where it was last seen relative to the
  body, with a large error and a low confidence.
- **Velocity**: finite difference of the delivered positions of this and the previous delivered
  frame of the track, for joints visible in both and frames at most 0.2 s apart; NaN otherwise. It
  is not the true velocity and it is noisy: its standard deviation per axis is
  sqrt(2) x keypoint_noise_m x rate_hz (0.85 m/s at 0.02 m and 30 Hz). The true velocity passed to
  ``capture`` is not used.
- **Intention**: no classifier runs, so a soft distribution stands in until the AGORP TCN runs in
  the loop: ``intention_confidence`` (0.6) on the true class, the rest spread uniformly.

Randomness: every frame draws from a generator seeded by (seed, track_id, frame index), always
in the same order and amount, so a frame's noise, dropout and confidences do not depend on when
or how often ``observe`` is called. The occluded-joint prior depends on the track's earlier
deliveries, so a replay must capture the same frames in the same order (the loop does): frames of
a track are captured in increasing time. Memory per track is bounded (the last delivered frames
that latency can still make the newest, at least 64).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated

import numpy as np
from pydantic import AfterValidator, BeforeValidator, Field

from agorp.estimate import NUM_INTENTIONS, NUM_KEYPOINTS, HumanEstimate
from agorp.perception.emulated_calibration import BucketErrors, EmulatedCalibration, bucket_of
from agorp.perception.source import DelayedDelivery, SceneView
from robots.config_model import NonNegativeInt, Probability, as_tuple, config_model

__all__ = ["NEUTRAL_POSE_M", "EmulatedSettings", "EmulatedSource"]

# Neutral standing pose of a 1.75 m person facing +x, origin at the mid-hip, z up [m], COCO order:
# robots.human's skeleton for IDLE at t = 0 (tests check it against the skeleton). Only used to
# place joints that were hidden since the track's first detection.
NEUTRAL_POSE_M = np.array(
    [
        [0.0998, 0.0, 0.6790],  # nose
        [0.0788, 0.0315, 0.7105],  # left eye
        [0.0788, -0.0315, 0.7105],  # right eye
        [-0.0105, 0.0779, 0.7018],  # left ear
        [-0.0105, -0.0779, 0.7018],  # right ear
        [0.0, 0.2266, 0.5040],  # left shoulder
        [0.0, -0.2266, 0.5040],  # right shoulder
        [-0.0109, 0.2756, 0.1824],  # left elbow
        [-0.0109, -0.2756, 0.1824],  # right elbow
        [0.0717, 0.2691, -0.0593],  # left wrist
        [0.0717, -0.2691, -0.0593],  # right wrist
        [0.0, 0.0919, 0.0],  # left hip
        [0.0, -0.0919, 0.0],  # right hip
        [0.0713, 0.0919, -0.4228],  # left knee
        [0.0713, -0.0919, -0.4228],  # right knee
        [0.0, 0.0919, -0.8473],  # left ankle
        [0.0, -0.0919, -0.8473],  # right ankle
    ]
)
NEUTRAL_POSE_M.setflags(write=False)

_MAX_VELOCITY_GAP_S = 0.2  # an older previous frame gives an average, not a velocity: NaN
_GRID_TOLERANCE_S = 1e-6  # frame-time tolerance [s]


def _fit_yaw_translation(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation about z (3, 3) and translation (3,) that best map ``source`` (n, 3) onto
    ``target`` (n, 3) in the least-squares sense (2-D Procrustes in xy; z by the mean)."""
    cs, ct = source.mean(axis=0), target.mean(axis=0)
    a, b = source - cs, target - ct
    s = float(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]))
    c = float(np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]))
    yaw = math.atan2(s, c) if abs(s) + abs(c) > 1e-12 else 0.0
    cy, sy = math.cos(yaw), math.sin(yaw)
    R = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return R, ct - R @ cs


@dataclass
class _Track:
    last_index: int = -1  # last captured frame index
    reference_m: np.ndarray | None = None  # (17, 3) each joint's last delivered (prior) position
    previous: tuple[int, np.ndarray, np.ndarray] | None = field(default=None)  # index, pos, occluded


def _ordered(bounds: tuple[float, float]) -> tuple[float, float]:
    if bounds[0] > bounds[1]:
        raise ValueError("must be (lo, hi) with 0 <= lo <= hi <= 1")
    return bounds


def _interval(lo: float, hi: float, hi_open: bool = False) -> object:
    """The type of a finite float in [lo, hi] ([lo, hi) with ``hi_open``)."""
    upper = {"lt": hi} if hi_open else {"le": hi}
    return Annotated[float, Field(ge=lo, allow_inf_nan=False, **upper)]


_RateHz = Annotated[float, Field(gt=0.0, le=1000.0, allow_inf_nan=False)]  # (0, 1000] Hz
_LatencyS = _interval(0.0, 10.0)  # [0, 10] s
_KeypointNoiseM = _interval(0.0, 1.0)  # [0, 1] m
_DropoutRate = _interval(0.0, 1.0, hi_open=True)  # [0, 1)
_OccludedNoiseM = _interval(0.0, 2.0)  # [0, 2] m
_IntentionConfidence = _interval(1.0 / NUM_INTENTIONS, 1.0)  # [1/12, 1]
_ConfidenceRange = Annotated[
    tuple[Probability, Probability], BeforeValidator(as_tuple), AfterValidator(_ordered)
]  # (lo, hi), 0 <= lo <= hi <= 1


@config_model()
class EmulatedSettings:
    """The scalar arguments of :class:`EmulatedSource` (see it for each and its bounds): a bad one
    raises ``ValueError`` (``robots.config_model.FieldError``) naming it."""

    rate_hz: _RateHz = 30.0
    latency_s: _LatencyS = 0.1
    keypoint_noise_m: _KeypointNoiseM = 0.02
    dropout_rate: _DropoutRate = 0.0
    seed: NonNegativeInt = 0
    occluded_noise_m: _OccludedNoiseM = 0.15
    min_visible_joints: Annotated[int, Field(ge=1, le=NUM_KEYPOINTS)] = 3
    visible_confidence: _ConfidenceRange = (0.7, 1.0)
    occluded_confidence: _ConfidenceRange = (0.05, 0.3)
    intention_confidence: _IntentionConfidence = 0.6


class EmulatedSource:
    """Single-camera keypoint estimator emulator (see the module docstring for the model).

    Args:
        rate_hz: camera frame rate [Hz]; frames are sensed at ``k / rate_hz``.
        latency_s: sense-to-delivery delay [s].
        keypoint_noise_m: std per axis of visible joints [m] (0.02: RGB-D trackers at 1-3 m).
        dropout_rate: probability that a frame is lost, in [0, 1).
        seed: non-negative integer seed.
        occluded_noise_m: std per axis added to the prior position of occluded joints [m].
        min_visible_joints: fewest visible joints that make a detection, 1..17.
        visible_confidence, occluded_confidence: (lo, hi) uniform confidence ranges in [0, 1].
        intention_confidence: probability given to the true intention, in [1/12, 1].
        calibration: the AGORP model's measured errors (``agorp.perception.emulated_calibration``);
            when given, each frame takes the noise, confidence ranges and miss rate of its
            severity bucket (from the joints visible in it), and the intention is the confusion
            matrix's draw given the true class, at the model's confidence; the arguments above
            for those quantities are then unused (``dropout_rate`` still adds frame losses).

    Raises:
        ValueError: naming the first invalid argument.
    """

    name = "emulated"
    position_uncertainty_m = 0.05  # the stack's Z_d (control.ssm.SsmParameters), above its 2 cm noise
    confirmation_frames = 1  # a seen person from their first frame

    def __init__(
        self,
        *,
        rate_hz: float = 30.0,
        latency_s: float = 0.1,
        keypoint_noise_m: float = 0.02,
        dropout_rate: float = 0.0,
        seed: int = 0,
        occluded_noise_m: float = 0.15,
        min_visible_joints: int = 3,
        visible_confidence: tuple[float, float] = (0.7, 1.0),
        occluded_confidence: tuple[float, float] = (0.05, 0.3),
        intention_confidence: float = 0.6,
        calibration: EmulatedCalibration | None = None,
    ) -> None:
        settings = EmulatedSettings(
            rate_hz=rate_hz,
            latency_s=latency_s,
            keypoint_noise_m=keypoint_noise_m,
            dropout_rate=dropout_rate,
            seed=seed,
            occluded_noise_m=occluded_noise_m,
            min_visible_joints=min_visible_joints,
            visible_confidence=visible_confidence,
            occluded_confidence=occluded_confidence,
            intention_confidence=intention_confidence,
        )
        self.rate_hz = settings.rate_hz
        self.latency_s = settings.latency_s
        self.keypoint_noise_m = settings.keypoint_noise_m
        self.dropout_rate = settings.dropout_rate
        self.seed = settings.seed
        self.occluded_noise_m = settings.occluded_noise_m
        self.min_visible_joints = settings.min_visible_joints
        self.visible_confidence = settings.visible_confidence
        self.occluded_confidence = settings.occluded_confidence
        self.intention_confidence = settings.intention_confidence
        self.calibration = calibration
        self._period_s = 1.0 / self.rate_hz
        self._delivery = DelayedDelivery(self.rate_hz, self.latency_s)
        self._tracks: dict[int, _Track] = {}

    def frame_index(self, t_s: float) -> int | None:
        """Index k of the frame sensed at ``t_s = k / rate_hz`` [s], or None if ``t_s`` is off the grid."""
        return self._delivery.frame_index(t_s)

    def is_frame_time(self, t_s: float) -> bool:
        """Whether a camera frame is sensed at ``t_s`` [s] (the loop senses then)."""
        return self.frame_index(t_s) is not None

    def sense(self, t_s: float, scene: SceneView) -> None:
        """Capture every person of ``scene`` (track ids in ``scene.names`` order) at ``t_s``."""
        for track_id, name in enumerate(scene.names):
            self.capture(
                t_s,
                track_id,
                scene.true_keypoints(name),
                np.full((NUM_KEYPOINTS, 3), np.nan),
                scene.true_intention(name),
                scene.visible_joints(name),
            )

    def capture(
        self,
        stamp_s: float,
        track_id: int,
        keypoints_world_m: np.ndarray,
        velocity_world_mps: np.ndarray,
        intention: int,
        visible: np.ndarray,
    ) -> None:
        """Sense one frame of one person: true keypoints (17, 3) [m, world] and velocities
        (17, 3) [m/s] at ``stamp_s`` [s] (on the frame grid), the true intention class, and
        which joints the camera sees (17,) bool. Frames of a track come in increasing time.

        Raises ``ValueError`` on wiring errors: a stamp off the frame grid or not after the
        track's last capture, a negative track id, wrong shapes, an unknown intention.
        """
        index = self.frame_index(stamp_s)
        if index is None:
            raise ValueError(
                f"EmulatedSource.capture: stamp_s {stamp_s!r} is not on the {self.rate_hz} Hz grid"
            )
        if isinstance(track_id, bool) or not isinstance(track_id, (int, np.integer)) or track_id < 0:
            raise ValueError(
                f"EmulatedSource.capture: track_id must be a non-negative integer, got {track_id!r}"
            )
        truth = np.asarray(keypoints_world_m, dtype=float)
        seen = np.asarray(visible, dtype=bool)
        shapes = (
            ("keypoints_world_m", truth.shape, (NUM_KEYPOINTS, 3)),
            ("velocity_world_mps", np.shape(velocity_world_mps), (NUM_KEYPOINTS, 3)),
            ("visible", seen.shape, (NUM_KEYPOINTS,)),
        )
        for arg, shape, expected in shapes:
            if shape != expected:
                raise ValueError(f"EmulatedSource.capture: {arg} must have shape {expected}, got {shape}")
        if not 0 <= int(intention) < NUM_INTENTIONS:
            raise ValueError(
                f"EmulatedSource.capture: intention must be in [0, {NUM_INTENTIONS}), got {intention!r}"
            )
        track_id = int(track_id)
        track = self._tracks.get(track_id)
        if track is None:
            track = self._tracks[track_id] = _Track()
        if index <= track.last_index:
            raise ValueError(
                f"EmulatedSource.capture: frame {index} of track {track_id} is not after "
                f"frame {track.last_index}"
            )
        track.last_index = index

        # fixed draws per frame, in a fixed order: results do not depend on what was visible
        rng = np.random.default_rng([self.seed, track_id, index])
        errors = self._errors(seen)
        loss_u = rng.random()
        dropped = loss_u < self.dropout_rate or (errors is not None and loss_u >= 1.0 - errors.miss_rate)
        visible_noise = rng.normal(0.0, 1.0, (NUM_KEYPOINTS, 3))
        occluded_noise = rng.normal(0.0, 1.0, (NUM_KEYPOINTS, 3))
        confidence_u = rng.random(NUM_KEYPOINTS)
        intention_u = (
            rng.random() if errors is not None else 0.0
        )  # drawn last: uncalibrated streams unchanged
        if errors is None:
            visible_noise *= self.keypoint_noise_m
            occluded_noise *= self.occluded_noise_m
            (lo_v, hi_v), (lo_o, hi_o) = self.visible_confidence, self.occluded_confidence
        else:
            visible_noise *= errors.visible_noise_m
            occluded_noise *= errors.occluded_noise_m
            (lo_v, hi_v), (lo_o, hi_o) = errors.visible_confidence, errors.occluded_confidence
        if dropped or int(seen.sum()) < self.min_visible_joints:
            return  # nothing delivered for this frame

        measured = truth[seen] + visible_noise[seen]  # (n, 3)
        reference = track.reference_m
        if reference is None:  # first detection: the neutral template is the prior
            reference = NEUTRAL_POSE_M
        R, p = _fit_yaw_translation(reference[seen], measured)
        prior = reference @ R.T + p  # (17, 3) the reference carried onto the visible joints
        position = prior + occluded_noise
        position[seen] = measured
        track.reference_m = prior.copy()
        track.reference_m[seen] = measured

        occluded = ~seen
        confidence = np.where(seen, lo_v + (hi_v - lo_v) * confidence_u, lo_o + (hi_o - lo_o) * confidence_u)

        velocity = np.full((NUM_KEYPOINTS, 3), np.nan)
        if track.previous is not None:
            prev_index, prev_position, prev_occluded = track.previous
            dt = (index - prev_index) * self._period_s
            if dt <= _MAX_VELOCITY_GAP_S + _GRID_TOLERANCE_S:
                both = seen & ~prev_occluded
                velocity[both] = (position[both] - prev_position[both]) / dt
        track.previous = (index, position, occluded)

        reported, confidence_on = int(intention), self.intention_confidence
        if errors is not None:
            row = self.calibration.intention_confusion[int(intention)]
            reported = min(
                int(np.searchsorted(np.cumsum(row), intention_u, side="right")), NUM_INTENTIONS - 1
            )
            confidence_on = max(self.calibration.intention_confidence, 1.0 / NUM_INTENTIONS)
        probs = np.full(NUM_INTENTIONS, (1.0 - confidence_on) / (NUM_INTENTIONS - 1))
        probs[reported] = confidence_on
        estimate = HumanEstimate.checked(
            stamp_s=index * self._period_s,
            keypoints_world_m=position,
            confidence=confidence,
            occluded=occluded,
            velocity_world_mps=velocity,
            intention_probs=probs,
            track_id=track_id,
            source=self.name,
        )
        self._delivery.push(index, (estimate,))

    def _errors(self, seen: np.ndarray) -> BucketErrors | None:
        """The calibrated errors of the severity bucket of a frame with joints ``seen`` (or None)."""
        if self.calibration is None:
            return None
        return self.calibration.buckets[bucket_of(NUM_KEYPOINTS - int(seen.sum()))]

    @property
    def delivery(self) -> DelayedDelivery:
        """The delayed-delivery buffer (per-track history of delivered frames)."""
        return self._delivery

    def observe(self, now_s: float) -> tuple[HumanEstimate, ...]:
        """The newest delivered estimate of each track as of ``now_s`` [s], in track-id order; a
        track with no delivered frame yet is left out (the source cannot see that person)."""
        return self._delivery.observe(now_s)
