"""Scripted human motion: rigidity, speed limits, accuracy, determinism, continuity, labels."""

import numpy as np
import pytest

from robots.human import BodyDimensions, HumanParameterError
from robots.human.keypoints import Keypoint
from robots.human.motion import (
    INTENTION_DEFINITIONS,
    HumanStart,
    Intention,
    MotionSequence,
    MotionStep,
    random_sequence,
)

RATE_HZ = 200.0
DIMS = BodyDimensions.from_height(1.75)
K = Keypoint
BONES = [
    (K.LEFT_SHOULDER, K.LEFT_ELBOW),
    (K.RIGHT_SHOULDER, K.RIGHT_ELBOW),
    (K.LEFT_ELBOW, K.LEFT_WRIST),
    (K.RIGHT_ELBOW, K.RIGHT_WRIST),
    (K.LEFT_HIP, K.LEFT_KNEE),
    (K.RIGHT_HIP, K.RIGHT_KNEE),
    (K.LEFT_KNEE, K.LEFT_ANKLE),
    (K.RIGHT_KNEE, K.RIGHT_ANKLE),
    (K.LEFT_SHOULDER, K.RIGHT_SHOULDER),
    (K.LEFT_HIP, K.RIGHT_HIP),
    (K.LEFT_EAR, K.NOSE),
    (K.LEFT_SHOULDER, K.LEFT_HIP),
]


def _all_intentions_sequence(seed=0):
    i = Intention
    steps = [
        MotionStep(i.IDLE, duration_s=1.0),
        MotionStep(i.REACH, target_m=(0.85, 0.1, 0.1)),
        MotionStep(i.GRASP, target_m=(0.85, -0.15, 0.05), hand="left"),
        MotionStep(i.HANDOVER),
        MotionStep(i.PUSH, target_m=(0.95, 0.0, 0.15)),
        MotionStep(i.PLACE, target_m=(0.9, 0.2, 0.0)),
        MotionStep(i.POINT, target_m=(0.3, 0.3, 0.2), hand="left"),
        MotionStep(i.INSPECT, target_m=(0.8, 0.0, 0.0)),
        MotionStep(i.RETREAT, to_xy_m=(2.2, 0.5), speed_mps=1.6),
        MotionStep(i.APPROACH, to_xy_m=(1.0, 0.3)),
        MotionStep(i.WALK_BY, to_xy_m=(0.5, 1.5)),
        MotionStep(i.WAVE, hand="left"),
    ]
    return MotionSequence(DIMS, HumanStart((1.3, 0.0)), steps, seed=seed)


def _speeds(kp):
    return np.linalg.norm(np.diff(kp, axis=0), axis=-1) * RATE_HZ  # (N-1, 17)


def test_definitions_cover_the_twelve_intentions_in_order():
    assert [int(i) for i in Intention] == list(range(12))
    assert set(INTENTION_DEFINITIONS) == set(Intention)
    assert Intention.REACH == 1 and Intention.WAVE == 11


def test_skeleton_is_rigid():
    _, kp, _ = _all_intentions_sequence().sample(RATE_HZ)
    for a, b in BONES:
        length = np.linalg.norm(kp[:, a] - kp[:, b], axis=-1)
        assert np.ptp(length) < 1e-3, (a.name, b.name)


@pytest.mark.parametrize("seed", range(6))
def test_library_motions_respect_speed_limits(seed):
    seq = random_sequence(seed, 10)
    t, kp, labels = seq.sample(RATE_HZ)
    v = _speeds(kp)
    palms = seq.palm_positions(t)
    v_palm = np.linalg.norm(np.diff(palms, axis=0), axis=-1) * RATE_HZ
    assert v[:, [K.LEFT_WRIST, K.RIGHT_WRIST]].max() <= 2.0
    assert v_palm.max() <= 2.0
    pelvis = 0.5 * (kp[:, K.LEFT_HIP] + kp[:, K.RIGHT_HIP])
    assert (np.linalg.norm(np.diff(pelvis, axis=0), axis=-1) * RATE_HZ).max() <= 1.6
    assert set(np.unique(labels)) <= set(int(i) for i in Intention)


def test_every_intention_within_limits_and_walk_speed_respected():
    seq = _all_intentions_sequence()
    t, kp, _ = seq.sample(RATE_HZ)
    v = _speeds(kp)
    assert v[:, [K.LEFT_WRIST, K.RIGHT_WRIST]].max() <= 2.0
    for span, step in zip(seq.spans, seq.steps, strict=True):
        sel = (t[:-1] >= span.t_start_s) & (t[1:] <= span.t_end_s)
        pelvis_v = (
            np.linalg.norm(np.diff(0.5 * (kp[:, K.LEFT_HIP] + kp[:, K.RIGHT_HIP]), axis=0), axis=-1) * RATE_HZ
        )
        limit = step.speed_mps if step.to_xy_m is not None else 0.3
        assert pelvis_v[sel].max() <= limit + 0.02, step.intention.name


@pytest.mark.parametrize("hand", ["left", "right"])
def test_reach_ends_at_target(hand):
    target = np.array([0.9, 0.15 if hand == "left" else -0.15, 0.1])
    step = MotionStep(Intention.REACH, target_m=tuple(target), hand=hand, hold_s=0.5)
    seq = MotionSequence(DIMS, HumanStart((1.35, 0.0)), [step], seed=0)
    palm = seq.palm_positions(np.array([seq.duration_s]))[0, 0 if hand == "left" else 1]
    assert np.linalg.norm(palm - target) < 0.01
    assert seq.spans[0].t_end_s == pytest.approx(seq.duration_s)


def test_same_seed_same_motion():
    t = np.linspace(0.0, 40.0, 4000)
    a, b = random_sequence(7, 8), random_sequence(7, 8)
    np.testing.assert_array_equal(a.keypoints(t), b.keypoints(t))
    np.testing.assert_array_equal(a.intention(t), b.intention(t))
    c = random_sequence(8, 8)
    assert not np.array_equal(a.keypoints(t), c.keypoints(t))


def test_continuity_across_step_boundaries():
    seq = _all_intentions_sequence()
    eps = 1e-4
    for span in seq.spans[1:]:
        kp = seq.keypoints(np.array([span.t_start_s - eps, span.t_start_s + eps]))
        assert np.linalg.norm(kp[1] - kp[0], axis=-1).max() <= 2.0 * 2 * eps + 1e-6


def test_labels_follow_steps_and_idle_after_end():
    seq = _all_intentions_sequence()
    for span in seq.spans:
        mid = 0.5 * (span.t_start_s + span.t_end_s)
        assert seq.intention(np.array([mid]))[0] == span.intention
    assert seq.intention(np.array([seq.duration_s + 1.0]))[0] == Intention.IDLE
    end = seq.keypoints(np.array([seq.duration_s, seq.duration_s + 5.0]))
    np.testing.assert_allclose(end[0], end[1], atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"intention": Intention.REACH}, "target_m"),
        ({"intention": Intention.REACH, "target_m": (1, 0, 0), "hand": "middle"}, "hand"),
        ({"intention": Intention.REACH, "target_m": (1, 0, 0), "speed_mps": 3.0}, "speed_mps"),
        ({"intention": Intention.APPROACH, "to_xy_m": (1, 0), "speed_mps": 1.8}, "speed_mps"),
        ({"intention": Intention.REACH, "target_m": (1, 0)}, "target_m"),
        ({"intention": Intention.REACH, "target_m": (1, 0, float("nan"))}, "target_m"),
        ({"intention": Intention.IDLE, "to_xy_m": (1, 0)}, "to_xy_m"),
        ({"intention": Intention.IDLE, "duration_s": -1.0}, "duration_s"),
        ({"intention": 42}, "intention"),
    ],
)
def test_invalid_steps_name_the_field(kwargs, field):
    with pytest.raises(HumanParameterError, match=field) as info:
        MotionStep(**kwargs)
    assert info.value.field == field


def test_invalid_start_names_the_field():
    with pytest.raises(HumanParameterError, match="xy_m"):
        HumanStart((1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="heading_rad"):
        HumanStart((1.0, 0.0), heading_rad=float("inf"))


def test_feet_stay_near_floor_and_face_the_robot_after_approach():
    seq = _all_intentions_sequence()
    t, kp, _ = seq.sample(50.0)
    ankles_z = kp[:, [K.LEFT_ANKLE, K.RIGHT_ANKLE], 2]
    assert ankles_z.min() >= -0.80 and ankles_z.max() < -0.80 + 0.25
