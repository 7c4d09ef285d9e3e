"""`HumanEstimate`: the one type perception hands to the rest of the stack.

Every perception source (ground truth, the camera emulator, the AGORP model) produces this and
nothing else, so `control/` and `planner/` depend on `agorp` only through this module.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "BONE_LENGTH_RANGE_M",
    "NUM_INTENTIONS",
    "NUM_KEYPOINTS",
    "SKELETON_BONES",
    "TORSO_JOINTS",
    "HumanEstimate",
    "torso_centre",
]

NUM_KEYPOINTS = 17  # COCO order, see robots.human.keypoints
NUM_INTENTIONS = 12  # order of robots.human.motion.Intention
# COCO bones (keypoint index pairs) whose length a plausible skeleton keeps in BONE_LENGTH_RANGE_M:
# limb and girdle segments of adults 1.4-2.1 m tall (Drillis & Contini fractions 0.10-0.25 H)
# with room for a few centimetres of keypoint error on each end [m].
SKELETON_BONES = ((5, 7), (7, 9), (6, 8), (8, 10), (11, 13), (13, 15), (12, 14), (14, 16), (5, 6), (11, 12))
BONE_LENGTH_RANGE_M = (0.05, 0.75)
TORSO_JOINTS = (5, 6, 11, 12)  # COCO shoulders and hips


def torso_centre(keypoints_m: np.ndarray) -> np.ndarray:
    """(3,) mean of the shoulders and hips of (17, 3) COCO keypoints [m, their frame]."""
    return np.asarray(keypoints_m)[list(TORSO_JOINTS)].mean(axis=0)


def _frozen_array(value, shape: tuple[int, ...], name: str, dtype=np.float64) -> np.ndarray:
    array = np.array(value, dtype=dtype, copy=True)
    if array.shape != shape:
        raise ValueError(f"HumanEstimate.{name}: expected shape {shape}, got {array.shape}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class HumanEstimate:
    """One person as perception saw them at `stamp_s`.

    Attributes:
        stamp_s: simulation time [s] at which the data was *sensed* (not when it was computed).
        keypoints_world_m: (17, 3) COCO keypoints in the world frame [m].
        confidence: (17,) per-joint confidence in [0, 1].
        occluded: (17,) True where the joint was not seen (its position is inferred).
        velocity_world_mps: (17, 3) joint velocities in the world frame [m/s], NaN where unknown.
        intention_probs: (12,) probabilities over `Intention` classes, summing to 1.
        track_id: stable identifier of the person across frames.
        frame_index: the sensor's counter of the frame it was computed from (frame k is sensed at
            ``k / rate_hz``; -1 where the source numbers no frames). It travels with the content:
            a stalled pipeline that republishes an old result under a new stamp repeats it, and
            the loop discards the repetition, as IEC 61784-3's sequence number does.

    Values may be non-finite when a faulty source produces them: the safety monitor, not this
    type, decides what to do with such an estimate. A perception source builds it with
    :meth:`checked` (shapes checked, arrays stored as read-only copies); the plain constructor
    checks nothing, for the stack's own per-tick copies (``dataclasses.replace`` of a checked one).
    """

    stamp_s: float
    keypoints_world_m: np.ndarray  # (17, 3)
    confidence: np.ndarray  # (17,)
    occluded: np.ndarray  # (17,) bool
    velocity_world_mps: np.ndarray  # (17, 3)
    intention_probs: np.ndarray  # (12,)
    track_id: int = 0
    source: str = field(default="unknown")
    frame_index: int = -1

    @classmethod
    def checked(
        cls,
        stamp_s: float,
        keypoints_world_m,
        confidence,
        occluded,
        velocity_world_mps,
        intention_probs,
        track_id: int = 0,
        source: str = "unknown",
        frame_index: int = -1,
    ) -> HumanEstimate:
        """The estimate of these values (any array-likes), each array a read-only copy of the shape
        the attributes say (float64; ``occluded`` bool), ``stamp_s`` a float, ``track_id`` and
        ``frame_index`` ints.

        Raises:
            ValueError: naming the array whose shape is wrong.
        """
        k = NUM_KEYPOINTS
        return cls(
            float(stamp_s),
            _frozen_array(keypoints_world_m, (k, 3), "keypoints_world_m"),
            _frozen_array(confidence, (k,), "confidence"),
            _frozen_array(occluded, (k,), "occluded", dtype=bool),
            _frozen_array(velocity_world_mps, (k, 3), "velocity_world_mps"),
            _frozen_array(intention_probs, (NUM_INTENTIONS,), "intention_probs"),
            int(track_id),
            source,
            int(frame_index),
        )

    def is_finite(self) -> bool:
        """True when positions, confidences and intention probabilities are all finite."""
        return bool(
            np.isfinite(self.keypoints_world_m).all()
            and np.isfinite(self.confidence).all()
            and np.isfinite(self.intention_probs).all()
        )

    def _velocity_json(self) -> list:
        """Velocities as nested lists, unknown (NaN) entries as None (JSON has no NaN)."""
        rows = self.velocity_world_mps.tolist()
        if np.isfinite(self.velocity_world_mps).all():
            return rows
        return [[v if np.isfinite(v) else None for v in row] for row in rows]

    def to_dict(self) -> dict:
        """JSON-ready dictionary (floats round-trip exactly through Python's json)."""
        return {
            "stamp_s": self.stamp_s,
            "track_id": self.track_id,
            "source": self.source,
            "frame_index": self.frame_index,
            "keypoints_world_m": self.keypoints_world_m.tolist(),
            "confidence": self.confidence.tolist(),
            "occluded": self.occluded.tolist(),
            "velocity_world_mps": self._velocity_json(),
            "intention_probs": self.intention_probs.tolist(),
        }
