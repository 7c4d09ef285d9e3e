"""Perception faults between a source and the loop (`agorp.perception.faults`), alone and in a run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from agorp.perception.faults import GHOST_TRACK_ID, FaultySource, PerceptionFault
from agorp.perception.ground_truth import GroundTruthSource
from control.runner import run_scenario
from control.scenario import resolve_scenario_path
from control.scenario.loader import ScenarioError, parse_scenario
from robots.human import BodyDimensions
from robots.human.motion import HumanStart, Intention, MotionSequence, MotionStep

RATE_HZ, LATENCY_S = 30.0, 0.1


def walker() -> MotionSequence:
    steps = (MotionStep(intention=Intention.WALK_BY, to_xy_m=(2.0, 2.0), speed_mps=1.0),)
    return MotionSequence(BodyDimensions.from_height(1.75), HumanStart((2.0, -2.0), None), steps, seed=1)


def delivered(faults, until_s=3.0):
    """What the loop sees at each tick: (now, {track: estimate})."""
    source = FaultySource(GroundTruthSource([walker()], rate_hz=RATE_HZ, latency_s=LATENCY_S), faults, 7)
    out = []
    for k in range(int(until_s * RATE_HZ)):
        now = k / RATE_HZ
        source.sense(now, None)
        out.append((now, {e.track_id: e for e in source.observe(now)}))
    return out


def clean():
    return {round(now, 6): seen for now, seen in delivered(())}


def test_no_fault_changes_nothing():
    plain = GroundTruthSource([walker()], rate_hz=RATE_HZ, latency_s=LATENCY_S)
    for now, seen in delivered(()):
        reference = plain.observe(now)
        assert [e.stamp_s for e in seen.values()] == [e.stamp_s for e in reference]


def test_a_dropout_burst_leaves_the_last_frame_before_it_growing_old():
    for now, seen in delivered((PerceptionFault("dropout", 1.0, 0.5),)):
        if 1.0 + LATENCY_S <= now < 1.5 + LATENCY_S:
            assert seen[0].stamp_s < 1.0  # nothing sensed in the burst arrives
        if now >= 1.6 + LATENCY_S:
            assert seen[0].stamp_s == pytest.approx(now - LATENCY_S)


def test_a_latency_spike_delays_the_frames_sensed_in_it():
    for now, seen in delivered((PerceptionFault("latency", 1.0, 0.5, extra_latency_s=0.3),)):
        stamp = seen[0].stamp_s if seen else None
        if 1.0 <= now - LATENCY_S < 1.5:
            assert stamp < 1.0 or now >= stamp + LATENCY_S + 0.3 - 1e-9


def test_noise_frozen_and_nonfinite_change_only_the_frames_in_their_window():
    reference = clean()
    faults = (
        PerceptionFault("noise", 0.5, 0.5, noise_m=0.1),
        PerceptionFault("frozen", 1.5, 0.5),
        PerceptionFault("nonfinite", 2.5, 0.2),
    )
    runs = [delivered(faults), delivered(faults)]
    for (now, seen), (_, again) in zip(*runs, strict=True):
        if not seen:
            continue
        e, truth = seen[0], reference[round(now, 6)][0]
        assert e.stamp_s == truth.stamp_s
        assert np.array_equal(e.keypoints_world_m, again[0].keypoints_world_m, equal_nan=True)  # seeded
        if 0.5 <= e.stamp_s < 1.0:
            assert 0.03 < np.abs(e.keypoints_world_m - truth.keypoints_world_m).mean() < 0.2
        elif 1.5 <= e.stamp_s < 2.0:  # the last frame before the stall, under a new stamp
            frozen_at = reference[round(1.5 - 1 / RATE_HZ + LATENCY_S, 6)][0]
            np.testing.assert_array_equal(e.keypoints_world_m, frozen_at.keypoints_world_m)
            assert e.frame_index == frozen_at.frame_index == round((1.5 - 1 / RATE_HZ) * RATE_HZ)
        elif 2.5 <= e.stamp_s < 2.7:
            assert np.isnan(e.keypoints_world_m).all()
        else:
            np.testing.assert_array_equal(e.keypoints_world_m, truth.keypoints_world_m)
        if not 1.5 <= e.stamp_s < 2.0:  # the sensor's frame counter of the frame's own sense time
            assert e.frame_index == round(e.stamp_s * RATE_HZ)


def test_a_ghost_is_reported_with_fresh_frames_in_its_window_only():
    phantom = MotionSequence(
        BodyDimensions.from_height(1.75),
        HumanStart((1.2, 0.3), None),
        (MotionStep(Intention.IDLE, duration_s=9),),
        seed=2,
    )
    for now, seen in delivered((PerceptionFault("ghost", 1.0, 1.0, ghost=phantom),)):
        ghost = seen.get(GHOST_TRACK_ID)
        if now < 1.0 + LATENCY_S - 1e-9:
            assert ghost is None
        elif now < 2.0 + LATENCY_S:
            assert ghost.stamp_s == pytest.approx(np.floor((now - LATENCY_S) * RATE_HZ + 1e-9) / RATE_HZ)
            hip = 0.5 * (ghost.keypoints_world_m[11] + ghost.keypoints_world_m[12])
            np.testing.assert_allclose(hip[:2], (1.2, 0.3), atol=0.15)
        else:  # gone: its last frame stays, growing old, as any person's who vanished
            assert ghost.stamp_s == pytest.approx(2.0 - 1 / RATE_HZ)


def test_each_newer_frame_of_a_ghost_has_a_higher_frame_index():
    """Its last frame, at the end of a window off the frame grid, too: the loop must not take it
    for a repetition of the frame before."""
    phantom = MotionSequence(
        BodyDimensions.from_height(1.75),
        HumanStart((1.2, 0.3), None),
        (MotionStep(Intention.IDLE, duration_s=9),),
        seed=2,
    )
    frames = {}
    for _, seen in delivered((PerceptionFault("ghost", 1.0, 1.013, ghost=phantom),)):
        if GHOST_TRACK_ID in seen:
            frames[seen[GHOST_TRACK_ID].stamp_s] = seen[GHOST_TRACK_ID].frame_index
    stamps = sorted(frames)
    assert stamps[-1] == pytest.approx(2.013 - 1 / RATE_HZ)  # off the grid
    assert all(frames[a] < frames[b] for a, b in zip(stamps, stamps[1:], strict=False))


def _with_faults(name: str, faults: str) -> tuple:
    text = resolve_scenario_path(name).read_text()
    text = text.replace(
        "perception: {source: emulated,", f"perception: {{faults: {faults}, source: emulated,"
    )
    return parse_scenario(text, f"{name}+faults"), text


@pytest.mark.slow
def test_a_run_with_nonfinite_frames_stops_the_robot_and_says_why(tmp_path: Path):
    scenario, text = _with_faults("handover", "[{kind: nonfinite, start_s: 4.0, duration_s: 0.2}]")
    result = run_scenario(
        scenario, scenario_text=text, out_dir=tmp_path, duration_s=6.0, progress=False, write_log=False
    )
    (episode,) = result.metrics["protective_stop_episodes"]
    assert episode["start_s"] == pytest.approx(4.0 + 0.1)  # at the corrupt frame's arrival
    assert episode["reasons"] == ["nonfinite_perception: track 0: non-finite values"]


@pytest.mark.slow
def test_a_run_with_a_frozen_stream_stops_the_robot_once_its_last_true_frame_is_too_old(tmp_path: Path):
    """The frames republished under new stamps keep their frame index: the loop discards them, so
    the frame sensed just before the stall ages past `max_perception_age_s` (0.5 s)."""
    scenario, text = _with_faults("handover", "[{kind: frozen, start_s: 4.0, duration_s: 1.0}]")
    result = run_scenario(
        scenario, scenario_text=text, out_dir=tmp_path, duration_s=6.0, progress=False, write_log=False
    )
    (episode,) = result.metrics["protective_stop_episodes"]
    last_true_s = 4.0 - 1 / RATE_HZ
    assert last_true_s + 0.5 < episode["start_s"] <= last_true_s + 0.5 + 1 / RATE_HZ + 1e-9
    assert episode["reasons"][0].startswith("stale_perception: track 0: newest frame is 0.5")


def test_a_fault_missing_its_field_is_refused_with_the_field_named():
    with pytest.raises(
        ScenarioError, match=r"perception.faults\[0\]: extra_latency_s: a latency fault needs it"
    ):
        _with_faults("handover", "[{kind: latency, start_s: 4.0, duration_s: 0.2}]")
    with pytest.raises(ScenarioError, match=r"noise_m: only a noise fault uses it, not ghost"):
        _with_faults("handover", "[{kind: ghost, start_s: 4.0, duration_s: 0.2, xy_m: [1, 0], noise_m: 0.1}]")
