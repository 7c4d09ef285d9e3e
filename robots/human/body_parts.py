"""Body-part capsules between COCO keypoints (or points derived from them).

Each :class:`BodyPart` is a capsule: a segment between a proximal and a distal point plus a
radius. Two radii are kept apart on purpose:

* ``radius_m`` -- the *safety* radius used for reachable occupancy and separation monitoring:
  half the DIN 33402-2 95th-percentile diameter as used by the SaRA shield (Thumm & Althoff;
  JakobThumm/sara-shield, config ``mujoco_mocap.yaml``): upper arm 0.20 m, lower arm 0.132 m,
  hand 0.206 m, torso and head 0.434 m. SaRA's config notes that its 0.20 m "upper arm" value is
  DIN 33402-2's 95th-percentile *upper leg* diameter (the standard has no upper-arm value), so the
  thigh uses 0.20 m too. Our choices where SaRA gives no value: shank 0.20 m (the thigh value,
  conservative for the calf) and foot 0.206 m (the hand value, covers a 95th-percentile foot
  breadth and height). The torso capsule runs mid-shoulder to mid-hip with radius 0.217 m, so it
  covers the shoulder girdle (half shoulder width 0.23 m at 1.75 m is within radius + the upper
  arm capsule) and the body depth; the head capsule is a near-sphere of the same radius. These
  are deliberately conservative: they bound a 95th-percentile body.
* ``body_radius_fraction`` -- the *physical* radius of the simulated mannequin as a fraction of
  body height (typical adult girths: 0.05 m upper arm, 0.04 m forearm, 0.08 m thigh at 1.75 m;
  this module's assumption). The mannequin's capsules are what the robot touches in the
  simulator and what the cameras see, so they are body-sized, not safety-sized; the safety
  capsules contain them.

Frames: all points in the frame of the input keypoints (the world frame in this stack), metres.
"""

from __future__ import annotations

from typing import Annotated, Literal, Self

import numpy as np
from pydantic import Field, model_validator

from robots.config_model import FieldError, config_model, named_field
from robots.human.anthropometry import BodyDimensions
from robots.human.errors import HumanParameterError
from robots.human.keypoints import COCO_KEYPOINTS, NUM_KEYPOINTS, Keypoint

__all__ = [
    "DERIVED_POINTS",
    "BodyPart",
    "BODY_PARTS",
    "BODY_PART_NAMES",
    "NUM_BODY_PARTS",
    "HEAD_FORWARD_OFFSET_FRACTION",
    "HEAD_HALF_LENGTH_FRACTION",
    "derived_points",
    "body_part_segments",
    "body_part_lengths",
]

# Derived points (besides the 17 keypoints) that a body part may name as an endpoint.
DERIVED_POINTS: tuple[str, ...] = (
    "mid_shoulder",
    "mid_hip",
    "head_bottom",
    "head_top",
    "left_fingertip",
    "right_fingertip",
    "left_toe",
    "right_toe",
)
# The head capsule's axis passes through the ear midpoint shifted forward (towards the nose) by
# this fraction of body height, and extends this fraction of height up and down from there.
HEAD_FORWARD_OFFSET_FRACTION = 0.012
HEAD_HALF_LENGTH_FRACTION = 0.0325
# Toe point relative to the ankle: forward along the heading, and down, as fractions of the foot
# length and ankle height.
TOE_FORWARD_FRACTION_OF_FOOT = 0.70
TOE_DROP_FRACTION_OF_ANKLE = 0.50
_config = config_model(named_field(HumanParameterError, owner=False))
PointName = Literal[COCO_KEYPOINTS + DERIVED_POINTS]  # BodyPart.proximal, BodyPart.distal


@_config
class BodyPart:
    """One capsule of the human body.

    Attributes:
        name: part name, e.g. ``"left_forearm"`` (used in MuJoCo body names).
        proximal: name of the start point: a COCO keypoint or one of ``DERIVED_POINTS``.
        distal: name of the end point (same vocabulary).
        radius_m: safety radius [m] (DIN 33402-2 95th percentile diameter / 2, see module doc).
        body_radius_fraction: physical radius of the mannequin capsule as a fraction of height.
    """

    name: Annotated[str, Field(min_length=1)]
    proximal: PointName
    distal: PointName
    radius_m: Annotated[float, Field(gt=0.0, lt=0.5)]
    body_radius_fraction: Annotated[float, Field(gt=0.0, lt=0.2)]

    @model_validator(mode="after")
    def _two_ends(self) -> Self:
        if self.proximal == self.distal:
            raise FieldError("distal", "must differ from proximal")
        return self

    def body_radius_m(self, dims: BodyDimensions) -> float:
        """Physical (mannequin) radius [m] for a person of these dimensions."""
        return self.body_radius_fraction * dims.height_m


BODY_PARTS: tuple[BodyPart, ...] = (
    BodyPart("head", "head_bottom", "head_top", 0.434 / 2, 0.0457),
    BodyPart("torso", "mid_hip", "mid_shoulder", 0.434 / 2, 0.0800),
    BodyPart("left_upper_arm", "left_shoulder", "left_elbow", 0.200 / 2, 0.0286),
    BodyPart("right_upper_arm", "right_shoulder", "right_elbow", 0.200 / 2, 0.0286),
    BodyPart("left_forearm", "left_elbow", "left_wrist", 0.132 / 2, 0.0229),
    BodyPart("right_forearm", "right_elbow", "right_wrist", 0.132 / 2, 0.0229),
    BodyPart("left_hand", "left_wrist", "left_fingertip", 0.206 / 2, 0.0200),
    BodyPart("right_hand", "right_wrist", "right_fingertip", 0.206 / 2, 0.0200),
    BodyPart("left_thigh", "left_hip", "left_knee", 0.200 / 2, 0.0457),
    BodyPart("right_thigh", "right_hip", "right_knee", 0.200 / 2, 0.0457),
    BodyPart("left_shank", "left_knee", "left_ankle", 0.200 / 2, 0.0314),
    BodyPart("right_shank", "right_knee", "right_ankle", 0.200 / 2, 0.0314),
    BodyPart("left_foot", "left_ankle", "left_toe", 0.206 / 2, 0.0257),
    BodyPart("right_foot", "right_ankle", "right_toe", 0.206 / 2, 0.0257),
)
BODY_PART_NAMES: tuple[str, ...] = tuple(p.name for p in BODY_PARTS)
NUM_BODY_PARTS = len(BODY_PARTS)


def _unit(v: np.ndarray) -> np.ndarray:
    """Normalise along the last axis; zero vectors stay zero."""
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-12)


def derived_points(keypoints_m: np.ndarray, dims: BodyDimensions) -> dict[str, np.ndarray]:
    """The ``DERIVED_POINTS`` of a skeleton, each ``(..., 3)`` in the keypoints' frame [m].

    * ``mid_shoulder`` / ``mid_hip``: midpoints of the shoulder / hip keypoints.
    * ``head_bottom`` / ``head_top``: the head axis. Its centre is the ear midpoint moved
      ``HEAD_FORWARD_OFFSET_FRACTION * H`` towards the nose; its direction is the head's up
      axis ``forward x left`` (forward = ear midpoint -> nose, left = right ear -> left ear,
      orthogonalised); it extends ``HEAD_HALF_LENGTH_FRACTION * H`` each way.
    * ``left/right_fingertip``: the wrist extended along the forearm (elbow -> wrist) by the
      hand length ``dims.hand_m``.
    * ``left/right_toe``: the ankle plus ``0.70 * foot length`` along the horizontal heading
      (``(left hip - right hip) x z``) and down by half the ankle height.
    """
    kp = np.asarray(keypoints_m, dtype=float)
    if kp.shape[-2:] != (NUM_KEYPOINTS, 3):
        raise HumanParameterError("keypoints_m", f"must have shape (..., 17, 3), got {kp.shape}")
    k = Keypoint
    ear_mid = 0.5 * (kp[..., k.LEFT_EAR, :] + kp[..., k.RIGHT_EAR, :])
    left = _unit(kp[..., k.LEFT_EAR, :] - kp[..., k.RIGHT_EAR, :])
    fwd = kp[..., k.NOSE, :] - ear_mid
    fwd = _unit(fwd - np.sum(fwd * left, axis=-1, keepdims=True) * left)
    up = np.cross(fwd, left)
    h = dims.height_m
    head_c = ear_mid + HEAD_FORWARD_OFFSET_FRACTION * h * fwd
    half = HEAD_HALF_LENGTH_FRACTION * h
    hip_l, hip_r = kp[..., k.LEFT_HIP, :], kp[..., k.RIGHT_HIP, :]
    heading = np.cross(hip_l - hip_r, np.array([0.0, 0.0, 1.0]))
    heading[..., 2] = 0.0
    heading = _unit(heading)
    toe_offset = TOE_FORWARD_FRACTION_OF_FOOT * dims.foot_length_m * heading
    toe_offset[..., 2] -= TOE_DROP_FRACTION_OF_ANKLE * dims.ankle_height_m
    out = {
        "mid_shoulder": 0.5 * (kp[..., k.LEFT_SHOULDER, :] + kp[..., k.RIGHT_SHOULDER, :]),
        "mid_hip": 0.5 * (hip_l + hip_r),
        "head_bottom": head_c - half * up,
        "head_top": head_c + half * up,
        "left_toe": kp[..., k.LEFT_ANKLE, :] + toe_offset,
        "right_toe": kp[..., k.RIGHT_ANKLE, :] + toe_offset,
    }
    for side, elbow, wrist in (("left", k.LEFT_ELBOW, k.LEFT_WRIST), ("right", k.RIGHT_ELBOW, k.RIGHT_WRIST)):
        w = kp[..., wrist, :]
        out[f"{side}_fingertip"] = w + dims.hand_m * _unit(w - kp[..., elbow, :])
    return out


def body_part_segments(
    keypoints_world_m: np.ndarray,
    dims: BodyDimensions,
    parts: tuple[BodyPart, ...] = BODY_PARTS,
) -> np.ndarray:
    """Capsule segments of ``parts``, ``(..., P, 2, 3)`` [m]: index 0 proximal, 1 distal.

    Args:
        keypoints_world_m: ``(..., 17, 3)`` COCO keypoints [m] (any frame; the output is in it).
        dims: the person's dimensions (hand length, head size, foot length).
        parts: the body parts, default ``BODY_PARTS``.
    """
    kp = np.asarray(keypoints_world_m, dtype=float)
    points = derived_points(kp, dims)
    index = {name: i for i, name in enumerate(COCO_KEYPOINTS)}

    def point(name: str) -> np.ndarray:
        return points[name] if name in points else kp[..., index[name], :]

    prox = np.stack([point(p.proximal) for p in parts], axis=-2)  # (..., P, 3)
    dist = np.stack([point(p.distal) for p in parts], axis=-2)  # (..., P, 3)
    return np.stack([prox, dist], axis=-2)


def body_part_lengths(dims: BodyDimensions, parts: tuple[BodyPart, ...] = BODY_PARTS) -> np.ndarray:
    """Rigid segment length [m] of every part, ``(P,)``, for a skeleton driven by ``robots.human.motion``.

    These are the lengths the motion model keeps constant (its skeleton is rigid), so the
    mannequin's capsules can be sized once.
    """
    toe = np.hypot(
        TOE_FORWARD_FRACTION_OF_FOOT * dims.foot_length_m, TOE_DROP_FRACTION_OF_ANKLE * dims.ankle_height_m
    )
    by_name = {
        "head": 2.0 * HEAD_HALF_LENGTH_FRACTION * dims.height_m,
        "torso": dims.trunk_m,
        "upper_arm": dims.upper_arm_m,
        "forearm": dims.forearm_m,
        "hand": dims.hand_m,
        "thigh": dims.thigh_m,
        "shank": dims.shank_m,
        "foot": toe,
    }
    lengths = []
    for p in parts:
        key = p.name.removeprefix("left_").removeprefix("right_")
        if key not in by_name:
            raise HumanParameterError("parts", f"no rigid length known for body part {p.name!r}")
        lengths.append(by_name[key])
    return np.asarray(lengths)
