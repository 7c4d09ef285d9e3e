"""EmulatedSource: frame grid and latency, seeded order-independent dropouts, noise statistics,
occluded joints inferred (flagged, low confidence, not the truth), no detection when too little is
seen, finite-difference velocity, soft intention, determinism, argument checks."""

from __future__ import annotations

import numpy as np
import pytest

from agorp.perception.emulated import NEUTRAL_POSE_M, EmulatedSource
from robots.human import BodyDimensions
from robots.human.keypoints import Keypoint
from robots.human.motion import HumanStart, MotionSequence

RATE_HZ = 30.0
ALL = np.ones(17, dtype=bool)
ZERO_V = np.zeros((17, 3))


def walker(t: float) -> np.ndarray:
    """(17, 3) keypoints [m] of a neutral person walking at 1 m/s along x."""
    return NEUTRAL_POSE_M + (1.0 + t, 0.5, 0.1)


def feed(source, n, visible=ALL, track_id=0, intention=8, truth=walker):
    for k in range(n):
        t = k / RATE_HZ
        source.capture(t, track_id, truth(t), ZERO_V, intention, visible)


def test_latency_and_stamps_on_the_frame_grid():
    source = EmulatedSource(rate_hz=RATE_HZ, latency_s=0.1, seed=1)
    feed(source, 31)  # frames 0 .. 30 (t = 0 .. 1 s)
    assert source.observe(0.05) == ()  # frame 0 arrives at 0.1 s
    (first,) = source.observe(0.1)
    assert first.stamp_s == 0.0 and first.source == "emulated" and first.track_id == 0
    (estimate,) = source.observe(1.0)
    assert estimate.stamp_s == pytest.approx(np.floor(0.9 * RATE_HZ + 1e-9) / RATE_HZ)
    assert estimate.stamp_s + source.latency_s <= 1.0 + 1e-12
    assert source.is_frame_time(2 / RATE_HZ) and not source.is_frame_time(0.5 / RATE_HZ)
    with pytest.raises(ValueError, match="grid"):
        source.capture(1.01 / RATE_HZ + 1.0, 0, walker(1.0), ZERO_V, 8, ALL)
    with pytest.raises(ValueError, match="not after"):
        source.capture(0.5, 0, walker(0.5), ZERO_V, 8, ALL)  # frame 15 again, out of order


def test_visible_noise_matches_keypoint_noise_m():
    source = EmulatedSource(rate_hz=RATE_HZ, latency_s=0.0, keypoint_noise_m=0.02, seed=3)
    errors = []
    for k in range(400):
        t = k / RATE_HZ
        source.capture(t, 0, walker(t), ZERO_V, 8, ALL)
        (estimate,) = source.observe(t)
        errors.append(estimate.keypoints_world_m - walker(t))
        assert not estimate.occluded.any() and (estimate.confidence >= 0.7).all()
    errors = np.array(errors)  # (400, 17, 3)
    assert np.std(errors) == pytest.approx(0.02, rel=0.1)
    assert np.abs(errors.mean(axis=(0, 1))).max() < 0.003  # unbiased


def test_occluded_joints_flagged_low_confidence_not_truth():
    visible = ALL.copy()
    visible[[Keypoint.RIGHT_WRIST, Keypoint.RIGHT_ELBOW, Keypoint.RIGHT_KNEE]] = False
    source = EmulatedSource(rate_hz=RATE_HZ, latency_s=0.0, seed=4)
    errors = []
    for k in range(200):
        t = k / RATE_HZ
        source.capture(t, 0, walker(t), ZERO_V, 8, visible)
        (estimate,) = source.observe(t)
        np.testing.assert_array_equal(estimate.occluded, ~visible)
        conf = estimate.confidence
        assert (
            (conf[~visible] >= 0.05).all() and (conf[~visible] <= 0.3).all() and (conf[visible] >= 0.7).all()
        )
        error = estimate.keypoints_world_m[~visible] - walker(t)[~visible]
        assert (np.linalg.norm(error, axis=1) > 1e-6).all()  # never the exact truth
        errors.append(error)
        assert np.isnan(estimate.velocity_world_mps[~visible]).all()
    errors = np.array(errors)
    # the prior (template carried with the body) is right for this rigid walker: the error is the
    # occluded noise, 0.15 m per axis, not a joint thrown somewhere else
    assert np.std(errors) == pytest.approx(0.15, rel=0.15)


def test_hidden_joint_is_placed_where_last_seen_relative_to_the_body():
    source = EmulatedSource(
        rate_hz=RATE_HZ, latency_s=0.0, keypoint_noise_m=0.0, occluded_noise_m=0.0, seed=5
    )
    raised = NEUTRAL_POSE_M.copy()
    raised[Keypoint.RIGHT_WRIST] += (0.4, 0.0, 0.5)  # a raised hand
    hidden = ALL.copy()
    hidden[Keypoint.RIGHT_WRIST] = False
    source.capture(0.0, 0, raised + (1.0, 0.0, 0.0), ZERO_V, 1, ALL)  # seen raised
    source.capture(1 / RATE_HZ, 0, raised + (1.5, 0.2, 0.0), ZERO_V, 1, hidden)  # body moved, hand hidden
    (estimate,) = source.observe(1.0)
    np.testing.assert_allclose(
        estimate.keypoints_world_m[Keypoint.RIGHT_WRIST], raised[10] + (1.5, 0.2, 0.0), atol=1e-9
    )
    # a joint hidden from the first detection falls back to the neutral template
    fresh = EmulatedSource(rate_hz=RATE_HZ, latency_s=0.0, keypoint_noise_m=0.0, occluded_noise_m=0.0)
    fresh.capture(0.0, 0, raised + (1.0, 0.0, 0.0), ZERO_V, 1, hidden)
    (estimate,) = fresh.observe(0.0)
    np.testing.assert_allclose(
        estimate.keypoints_world_m[10], NEUTRAL_POSE_M[10] + (1.0, 0.0, 0.0), atol=1e-9
    )


def test_too_few_visible_joints_is_no_detection():
    source = EmulatedSource(rate_hz=RATE_HZ, latency_s=0.0, min_visible_joints=3)
    two = np.zeros(17, dtype=bool)
    two[[Keypoint.NOSE, Keypoint.LEFT_EYE]] = True
    source.capture(0.0, 0, walker(0.0), ZERO_V, 8, two)
    assert source.observe(1.0) == ()  # never seen
    source.capture(1 / RATE_HZ, 0, walker(1 / RATE_HZ), ZERO_V, 8, ALL)
    source.capture(2 / RATE_HZ, 0, walker(2 / RATE_HZ), ZERO_V, 8, two)
    (estimate,) = source.observe(1.0)
    assert estimate.stamp_s == pytest.approx(1 / RATE_HZ)  # the old frame, with its old stamp


def test_dropouts_seeded_and_order_independent():
    times = np.arange(300) / RATE_HZ

    def interleaved(seed):  # as the loop does: capture the frame, then observe
        source = EmulatedSource(rate_hz=RATE_HZ, latency_s=0.0, dropout_rate=0.5, seed=seed)
        stamps = {}
        for t in times:
            source.capture(t, 0, walker(t), ZERO_V, 8, ALL)
            out = source.observe(t)
            stamps[t] = out[0].stamp_s if out else None
        return stamps

    forward = interleaved(7)
    assert forward == interleaved(7) and forward != interleaved(8)
    later = EmulatedSource(rate_hz=RATE_HZ, latency_s=0.0, dropout_rate=0.5, seed=7)
    feed(later, 300)  # all frames first, then queries newest to oldest (within the kept history)
    for t in times[::-1][:40]:
        assert later.observe(t)[0].stamp_s == forward[t]
    stale = sum(s is not None and s < t - 1e-9 for t, s in forward.items())
    assert 100 < stale < 200  # about half the frames lost; the older frame returned with its stamp
    assert all(s is None or s <= t + 1e-12 for t, s in forward.items())


def test_velocity_is_the_finite_difference_of_delivered_frames():
    source = EmulatedSource(rate_hz=RATE_HZ, latency_s=0.0, dropout_rate=0.3, seed=9)
    previous = None
    checked = 0
    for k in range(120):
        t = k / RATE_HZ
        source.capture(t, 0, walker(t), np.full((17, 3), 99.0), 8, ALL)  # true velocity is ignored
        (estimate,) = source.observe(t)
        if previous is not None and estimate.stamp_s != previous.stamp_s:
            dt = estimate.stamp_s - previous.stamp_s
            expected = (estimate.keypoints_world_m - previous.keypoints_world_m) / dt
            if dt <= 0.2 + 1e-9:
                np.testing.assert_allclose(estimate.velocity_world_mps, expected, rtol=1e-12)
                checked += 1
            else:
                assert np.isnan(estimate.velocity_world_mps).all()
        previous = estimate
    assert checked > 50
    # over many frames the noisy differences average to the true 1 m/s along x
    first = EmulatedSource(rate_hz=RATE_HZ, latency_s=0.0, seed=2)
    velocities = []
    for k in range(300):
        first.capture(k / RATE_HZ, 0, walker(k / RATE_HZ), ZERO_V, 8, ALL)
        velocities.append(first.observe(k / RATE_HZ)[0].velocity_world_mps)
    assert np.isnan(velocities[0]).all()  # no previous frame
    v = np.array(velocities[1:])
    assert v[..., 0].mean() == pytest.approx(1.0, abs=0.05)
    assert v.std(axis=0).mean() == pytest.approx(np.sqrt(2) * 0.02 * RATE_HZ, rel=0.1)


def test_intention_is_soft():
    source = EmulatedSource(rate_hz=RATE_HZ, latency_s=0.0)
    source.capture(0.0, 0, walker(0.0), ZERO_V, 3, ALL)
    probs = source.observe(0.0)[0].intention_probs
    assert probs.argmax() == 3 and probs[3] == pytest.approx(0.6) and probs.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(np.delete(probs, 3), 0.4 / 11)


def test_deterministic_and_tracks_independent():
    def run(extra_track):
        source = EmulatedSource(rate_hz=RATE_HZ, latency_s=0.05, dropout_rate=0.2, seed=11)
        out = []
        for k in range(60):
            t = k / RATE_HZ
            source.capture(t, 0, walker(t), ZERO_V, 8, ALL)
            if extra_track:
                source.capture(t, 1, walker(t) + 2.0, ZERO_V, 0, ALL)
            out.append(source.observe(t))
        return out

    a, b, c = run(False), run(False), run(True)
    for ea, eb, ec in zip(a, b, c, strict=True):
        assert [e.to_dict() for e in ea] == [e.to_dict() for e in eb]
        assert [e.to_dict() for e in ea] == [e.to_dict() for e in ec if e.track_id == 0]
    assert {e.track_id for e in c[-1]} == {0, 1}


def test_memory_is_bounded():
    source = EmulatedSource(rate_hz=RATE_HZ, latency_s=0.1)
    feed(source, 2000)
    assert source.delivery.held(0) <= 64


def test_neutral_pose_is_the_skeletons_idle_pose():
    motion = MotionSequence(BodyDimensions.from_height(1.75), HumanStart((0.0, 0.0), 0.0), (), seed=0)
    kp = motion.keypoints(np.array([0.0]))[0]
    mid_hip = 0.5 * (kp[Keypoint.LEFT_HIP] + kp[Keypoint.RIGHT_HIP])
    np.testing.assert_allclose(kp - mid_hip, NEUTRAL_POSE_M, atol=1e-3)


@pytest.mark.parametrize(
    ("kwargs", "arg"),
    [
        ({"rate_hz": 0.0}, "rate_hz"),
        ({"latency_s": -0.1}, "latency_s"),
        ({"keypoint_noise_m": -0.01}, "keypoint_noise_m"),
        ({"dropout_rate": 1.0}, "dropout_rate"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"occluded_noise_m": float("nan")}, "occluded_noise_m"),
        ({"min_visible_joints": 0}, "min_visible_joints"),
        ({"visible_confidence": (0.9, 0.8)}, "visible_confidence"),
        ({"occluded_confidence": (0.0, 1.5)}, "occluded_confidence"),
        ({"intention_confidence": 0.01}, "intention_confidence"),
    ],
)
def test_invalid_arguments_raise(kwargs, arg):
    with pytest.raises(ValueError, match=arg):
        EmulatedSource(**kwargs)


def test_invalid_capture_raises():
    source = EmulatedSource()
    with pytest.raises(ValueError, match="keypoints_world_m"):
        source.capture(0.0, 0, np.zeros((16, 3)), ZERO_V, 0, ALL)
    with pytest.raises(ValueError, match="visible"):
        source.capture(0.0, 0, walker(0.0), ZERO_V, 0, ALL[:5])
    with pytest.raises(ValueError, match="intention"):
        source.capture(0.0, 0, walker(0.0), ZERO_V, 12, ALL)
    with pytest.raises(ValueError, match="track_id"):
        source.capture(0.0, -1, walker(0.0), ZERO_V, 0, ALL)
