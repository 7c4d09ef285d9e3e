"""The 17 COCO keypoints in COCO order (pycocotools ``person`` category).

Keypoint arrays everywhere in the stack are ``(..., 17, 3)`` in this order, in metres, in the
world frame (z up, origin at the robot base) unless a name says otherwise.
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["COCO_KEYPOINTS", "NUM_KEYPOINTS", "Keypoint", "LEFT_RIGHT_PAIRS"]

COCO_KEYPOINTS: tuple[str, ...] = (
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
)
NUM_KEYPOINTS = len(COCO_KEYPOINTS)


class Keypoint(IntEnum):
    """Index of each COCO keypoint in a ``(..., 17, 3)`` array."""

    NOSE = 0
    LEFT_EYE = 1
    RIGHT_EYE = 2
    LEFT_EAR = 3
    RIGHT_EAR = 4
    LEFT_SHOULDER = 5
    RIGHT_SHOULDER = 6
    LEFT_ELBOW = 7
    RIGHT_ELBOW = 8
    LEFT_WRIST = 9
    RIGHT_WRIST = 10
    LEFT_HIP = 11
    RIGHT_HIP = 12
    LEFT_KNEE = 13
    RIGHT_KNEE = 14
    LEFT_ANKLE = 15
    RIGHT_ANKLE = 16


# (left, right) index pairs, e.g. for horizontal-flip augmentation.
LEFT_RIGHT_PAIRS: tuple[tuple[int, int], ...] = tuple(
    (Keypoint[f"LEFT_{n}"].value, Keypoint[f"RIGHT_{n}"].value)
    for n in ("EYE", "EAR", "SHOULDER", "ELBOW", "WRIST", "HIP", "KNEE", "ANKLE")
)
