"""Scripted human motion: 12 intentions composed into continuous COCO-keypoint trajectories.

Public API:

* :class:`Intention`, ``INTENTION_DEFINITIONS`` -- the 12 classes in classifier order.
* :class:`MotionStep`, :class:`HumanStart` -- validated step and start descriptions
  (``STEP_FIELDS`` says which fields each intention uses, ``STEP_DEFAULTS`` their defaults).
* :class:`MotionSequence` -- ``.keypoints(t)``, ``.intention(t)``, ``.sample(rate_hz)``.
* :func:`random_step`, :func:`random_sequence` -- seeded plausible steps for data generation.
* :func:`min_jerk`, :func:`min_jerk_derivatives`, :func:`min_jerk_duration` -- Flash & Hogan.
* :func:`skeleton_keypoints`, :func:`palm_points` -- the rigid skeleton's forward kinematics.
"""

from robots.human.motion.gait import MAX_WALK_SPEED_MPS, WalkProfile, cadence_steps_per_s, step_length_m
from robots.human.motion.intentions import INTENTION_DEFINITIONS, NUM_INTENTIONS, Intention
from robots.human.motion.library import SamplingContext, random_sequence, random_start, random_step
from robots.human.motion.minimum_jerk import (
    MIN_JERK_PEAK_SPEED_FACTOR,
    min_jerk,
    min_jerk_derivatives,
    min_jerk_duration,
)
from robots.human.motion.sequence import MotionSequence, StepSpan
from robots.human.motion.skeleton import palm_points, skeleton_keypoints
from robots.human.motion.step import (
    MAX_HAND_SPEED_MPS,
    STEP_DEFAULTS,
    STEP_FIELDS,
    HumanStart,
    MotionStep,
)

__all__ = [
    "INTENTION_DEFINITIONS",
    "MAX_HAND_SPEED_MPS",
    "MAX_WALK_SPEED_MPS",
    "MIN_JERK_PEAK_SPEED_FACTOR",
    "NUM_INTENTIONS",
    "STEP_DEFAULTS",
    "STEP_FIELDS",
    "HumanStart",
    "Intention",
    "MotionSequence",
    "MotionStep",
    "SamplingContext",
    "StepSpan",
    "WalkProfile",
    "cadence_steps_per_s",
    "min_jerk",
    "min_jerk_derivatives",
    "min_jerk_duration",
    "palm_points",
    "random_sequence",
    "random_start",
    "random_step",
    "skeleton_keypoints",
    "step_length_m",
]
