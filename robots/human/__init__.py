"""The simulated human: COCO keypoints, anthropometry, body-part capsules, MuJoCo mannequin.

Scripted motion lives in :mod:`robots.human.motion`. World frame: z up, origin at the robot
base; the floor the human stands on is at ``FLOOR_Z_M`` = -0.80 m.
"""

from robots.human.anthropometry import DRILLIS_CONTINI_FRACTIONS, BodyDimensions
from robots.human.body_parts import (
    BODY_PART_NAMES,
    BODY_PARTS,
    NUM_BODY_PARTS,
    BodyPart,
    body_part_lengths,
    body_part_segments,
)
from robots.human.errors import HumanParameterError
from robots.human.floor import FLOOR_Z_M
from robots.human.keypoints import COCO_KEYPOINTS, NUM_KEYPOINTS, Keypoint
from robots.human.mannequin import MannequinBinding, MannequinLayout, add_mannequin, segment_poses

__all__ = [
    "BODY_PARTS",
    "BODY_PART_NAMES",
    "COCO_KEYPOINTS",
    "DRILLIS_CONTINI_FRACTIONS",
    "FLOOR_Z_M",
    "NUM_BODY_PARTS",
    "NUM_KEYPOINTS",
    "BodyDimensions",
    "BodyPart",
    "HumanParameterError",
    "Keypoint",
    "MannequinBinding",
    "MannequinLayout",
    "add_mannequin",
    "body_part_lengths",
    "body_part_segments",
    "segment_poses",
]
