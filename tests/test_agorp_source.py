"""The perception-source protocol: the shared delayed delivery, the registry, the agorp source."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pytest
import torch
from test_export import save_random_checkpoint

from agorp.errors import AgorpInputError
from agorp.estimate import HumanEstimate
from agorp.model.config import get_config
from agorp.perception import SOURCES, DelayedDelivery, PerceptionSource, SourceOptions, build_source
from agorp.perception.agorp_source import AgorpSource


def _estimate(stamp_s: float, track_id: int) -> HumanEstimate:
    return HumanEstimate(
        stamp_s=stamp_s,
        keypoints_world_m=np.zeros((17, 3)),
        confidence=np.ones(17),
        occluded=np.zeros(17, dtype=bool),
        velocity_world_mps=np.full((17, 3), np.nan),
        intention_probs=np.full(12, 1 / 12),
        track_id=track_id,
    )


def test_delayed_delivery_delivers_latency_late_per_track():
    d = DelayedDelivery(rate_hz=10.0, latency_s=0.25)
    assert d.frame_index(0.3) == 3 and d.frame_index(0.33) is None
    d.push(0, [_estimate(0.0, 0), _estimate(0.0, 1)])
    d.push(1, [_estimate(0.1, 0)])  # track 1 not seen in frame 1
    d.push(2, [_estimate(0.2, 0), _estimate(0.2, 1)])
    assert d.observe(0.2) == ()  # nothing has arrived yet
    assert [(e.track_id, e.stamp_s) for e in d.observe(0.36)] == [(0, 0.1), (1, 0.0)]
    assert [(e.track_id, e.stamp_s) for e in d.observe(0.45)] == [(0, 0.2), (1, 0.2)]
    with pytest.raises(ValueError, match="not after"):
        d.push(2, [_estimate(0.2, 0)])


def test_every_registered_source_satisfies_the_protocol(tmp_path):
    weights = save_random_checkpoint(tmp_path / "topdown.pt", config_name="tiny_crop")
    assert set(SOURCES) == {"ground_truth", "emulated", "agorp"}
    for name in SOURCES:
        source = build_source(name, SourceOptions(rate_hz=15.0, latency_s=0.1, weights=weights))
        assert isinstance(source, PerceptionSource), name
        assert source.is_frame_time(2 / 15) and not source.is_frame_time(0.01)
        # the agorp source delivers a person after their body was located in 3 frames in a row
        assert source.confirmation_frames == (3 if name == "agorp" else 1), name
    # a missed person is followed for 2 s whatever the frame rate
    for rate_hz, frames in ((15.0, 30), (30.0, 60)):
        source = build_source("agorp", SourceOptions(rate_hz=rate_hz, latency_s=0.1, weights=weights))
        assert source.max_followed_frames == frames
    with pytest.raises(ValueError, match="unknown"):
        build_source("oracle", SourceOptions())


@dataclass
class _Frame:
    rgb: np.ndarray
    depth_m: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray


class _Scene:
    """A camera that sees a grey room, with or without a dark person-shaped block in it."""

    names = ("a",)

    def __init__(
        self, person: bool, depth_valid: bool = True, robot: bool = False, background: str = "room"
    ) -> None:
        self.person, self.depth_valid, self.robot, self.background = person, depth_valid, robot, background

    def robot_pixels(self, frame):
        """With ``robot`` the arm fills the view (what a self-filter would say), else none of it."""
        return np.full(frame.depth_m.shape, self.robot, dtype=bool)

    def background_depth(self, frame):
        """The empty room 4 m away (static camera), the person block as part of it ("block": a
        person-shaped piece of furniture), or None (a camera on the robot)."""
        if self.background is None:
            return None
        depth = np.full(frame.depth_m.shape, 4.0, dtype=np.float32)
        if self.background == "block":
            depth[40:200, 140:180] = 2.0
        return depth

    def render(self, width_px, height_px):
        rgb = np.full((height_px, width_px, 3), 150, dtype=np.uint8)
        depth = np.full((height_px, width_px), 4.0, dtype=np.float32)
        if self.person:
            rgb[40:200, 140:180] = (60, 70, 90)
            depth[40:200, 140:180] = 2.0
        if not self.depth_valid:
            depth[:] = 0.0
        K = np.array([[250.0, 0, (width_px - 1) / 2], [0, 250.0, (height_px - 1) / 2], [0, 0, 1]])
        return _Frame(rgb, depth, K, np.eye(4))


@pytest.mark.slow
def test_agorp_source_runs_the_model_and_is_deterministic(tmp_path):
    config = get_config("tiny_crop")
    config = dataclasses.replace(config, detector=dataclasses.replace(config.detector, threshold=1e-5))
    weights = save_random_checkpoint(tmp_path / "topdown.pt", config=config)  # detects (near) anything
    runs = []
    for _ in range(2):
        source = AgorpSource(
            weights, rate_hz=15.0, latency_s=0.1, seed=3, min_kept_joints=0, min_located_joints=0
        )
        for k in range(6):
            source.sense(k / 15.0, _Scene(person=True))
        runs.append(source.observe(1.0))
    a, b = runs
    assert len(a) >= 1 and len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.track_id == y.track_id and x.stamp_s == y.stamp_s
        np.testing.assert_array_equal(x.keypoints_world_m, y.keypoints_world_m)
        np.testing.assert_array_equal(x.intention_probs, y.intention_probs)
        assert x.source == "agorp" and abs(x.intention_probs.sum() - 1.0) < 1e-9


@pytest.mark.slow
def test_peaks_on_the_arm_or_the_empty_cell_measure_no_depth_and_an_unlocated_body_is_no_person(
    tmp_path, monkeypatch
):
    from agorp.runtime.perceiver import TrackWindow

    config = get_config("tiny_crop")
    config = dataclasses.replace(config, detector=dataclasses.replace(config.detector, threshold=1e-5))
    weights = save_random_checkpoint(tmp_path / "topdown.pt", config=config)  # detects (near) anything
    pushed = []
    push = TrackWindow.push
    monkeypatch.setattr(
        TrackWindow, "push", lambda self, *a, **kw: pushed.append(np.asarray(a[4])) or push(self, *a, **kw)
    )
    delivered = {}
    # (the random model's peaks fall anywhere: on a camera without a reference the room is measured)
    for robot, background in ((False, None), (True, None), (False, "block")):
        pushed.clear()
        source = AgorpSource(weights, rate_hz=15.0, latency_s=0.0, min_kept_joints=0, min_located_joints=0)
        for k in range(6):
            source.sense(k / 15.0, _Scene(person=True, robot=robot, background=background))
        delivered[robot, background] = len(source.observe(1.0))
        # the arm fills the view, or the block is the empty cell's furniture: no depth
        nothing_measured = robot or background == "block"
        assert pushed and (np.count_nonzero(pushed) == 0) == nothing_measured
    assert delivered[False, None] >= 1
    # the same frames, but a person must be located by the depth camera: no body, no person
    source = AgorpSource(weights, rate_hz=15.0, latency_s=0.0, min_kept_joints=0, min_located_joints=1)
    for k in range(6):
        source.sense(k / 15.0, _Scene(person=True, robot=True, background=None))
    assert source.observe(1.0) == ()


@pytest.mark.slow
def test_a_person_the_detector_misses_is_followed_for_a_bounded_time(tmp_path, monkeypatch):
    import agorp.model.topdown as topdown
    from agorp.model.person_detector import Detections

    config = get_config("tiny_crop")
    config = dataclasses.replace(config, detector=dataclasses.replace(config.detector, threshold=1e-5))
    weights = save_random_checkpoint(tmp_path / "topdown.pt", config=config)  # detects (near) anything
    detect = topdown.detect_people
    for limit in (0, 4):
        blind = {"on": False}

        def detect_or_not(model, rgb, depth, threshold=None, blind=blind):
            found = detect(model, rgb, depth, threshold)
            if not blind["on"]:
                return found
            return [Detections(d.boxes_xywh[:0], d.scores[:0]) for d in found]

        monkeypatch.setattr(topdown, "detect_people", detect_or_not)
        source = AgorpSource(
            weights, latency_s=0.0, min_kept_joints=0, min_located_joints=0, max_followed_frames=limit
        )
        for k in range(4):
            source.sense(k / 15.0, _Scene(person=True))
        assert source.observe(1.0), "delivered while detected"
        blind["on"] = True  # the detector loses everyone
        newest = []
        for k in range(4, 10):
            source.sense(k / 15.0, _Scene(person=True))
            newest.append(max(e.stamp_s for e in source.observe(k / 15.0)))
        expected = [(min(k, 3 + limit)) / 15.0 for k in range(4, 10)]  # followed for `limit` frames
        np.testing.assert_allclose(newest, expected)
        assert source.frames_followed == limit * len(source.observe(1.0))


@pytest.mark.slow
def test_the_crops_confidence_revises_which_detections_are_confident(tmp_path, monkeypatch):
    """A box the detector is unsure of (0.3, threshold 0.4) whose crop sees a whole person is a
    person; the same box with an unsure crop is not, and neither is a sure box on no one."""
    import agorp.model.topdown as topdown
    from agorp.model.person_detector import Detections

    config = get_config("tiny_crop")
    config = dataclasses.replace(config, detector=dataclasses.replace(config.detector, threshold=0.4))
    weights = save_random_checkpoint(tmp_path / "topdown.pt", config=config)
    observe = topdown.observe_crops
    delivered = {}
    for score, crop_confidence in ((0.3, 0.9), (0.3, 0.2), (0.6, 0.1), (0.6, 0.9)):

        def detect(model, rgb, depth, threshold=None, score=score):
            assert threshold <= 0.3  # boxes under the detector's threshold are cropped too
            box = torch.tensor([[140.0, 40.0, 40.0, 160.0]])
            return [Detections(box, torch.tensor([score]))]

        def observe_with(*args, c=crop_confidence, **kwargs):
            seen = observe(*args, **kwargs)
            return seen._replace(confidence=torch.full_like(seen.confidence, c))

        monkeypatch.setattr(topdown, "detect_people", detect)
        monkeypatch.setattr(topdown, "observe_crops", observe_with)
        source = AgorpSource(weights, latency_s=0.0, min_kept_joints=0, min_located_joints=0)
        for k in range(4):
            source.sense(k / 15.0, _Scene(person=True))
        delivered[score, crop_confidence] = len(source.observe(1.0))
        assert source.crops_run == 4  # one crop a frame: the one detection
    # revised score (0.3 x 0.9) ** 0.5 = 0.52, (0.3 x 0.2) ** 0.5 = 0.24, (0.6 x 0.1) ** 0.5 = 0.24
    assert delivered == {(0.3, 0.9): 1, (0.3, 0.2): 0, (0.6, 0.1): 0, (0.6, 0.9): 1}


def test_agorp_source_blind_frames_are_no_detection_not_errors(tmp_path):
    weights = save_random_checkpoint(tmp_path / "topdown.pt", config_name="tiny_crop")
    source = AgorpSource(weights, rate_hz=15.0, latency_s=0.0)
    for k in range(4):
        source.sense(k / 15.0, _Scene(person=False, depth_valid=False))  # nothing valid in depth
    assert all(np.isfinite(e.keypoints_world_m).all() for e in source.observe(1.0))
    with pytest.raises(ValueError, match="frame grid"):
        source.sense(0.01, _Scene(person=True))


def test_the_loop_waits_for_the_sources_confirmation_of_a_person():
    """With the agorp source the robot holds until a person standing in view from the start can
    have been confirmed (3 frames) and delivered (the latency), not one frame's latency only."""
    from control.closed_loop import make_controller
    from control.runner import perception_override
    from control.scenario import load_scenario
    from control.scenario.build import build_world
    from control.scenario.loader import with_overrides

    scenario = load_scenario("two_people")
    period_s = 1.0 / scenario.controller.rate_hz
    for source, frames in (("emulated", 1), ("agorp", 3)):
        world = build_world(with_overrides(scenario, {"perception": perception_override(scenario, source)}))
        rate_hz, latency_s = world.perception.rate_hz, world.perception.latency_s
        for controller in ("safe", "ssm-stop"):
            first = make_controller(controller, world, period_s).first_delivery_s
            assert first == pytest.approx(latency_s + (frames - 1) / rate_hz + period_s), (source, controller)


def test_agorp_source_refuses_bad_weights(tmp_path):
    with pytest.raises(AgorpInputError, match="not found|missing|No such"):
        AgorpSource(tmp_path / "nope.pt")
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"not a checkpoint at all")
    with pytest.raises(AgorpInputError, match=str(corrupt)):
        AgorpSource(corrupt)
    whole_frame = save_random_checkpoint(tmp_path / "tiny.pt", config_name="tiny")
    with pytest.raises(AgorpInputError, match="no person detector"):
        AgorpSource(whole_frame)


def test_a_scenario_with_missing_weights_fails_before_the_run(tmp_path):
    from control.scenario import bundled_scenarios
    from control.scenario.build import build_world
    from control.scenario.loader import ScenarioError, parse_scenario

    text = bundled_scenarios()["handover"].read_text()
    line = next(x for x in text.splitlines() if x.startswith("perception:"))
    bad = text.replace(
        line, f"perception: {{source: agorp, camera: cam_front, weights: {tmp_path / 'no.pt'}}}"
    )
    with pytest.raises(ScenarioError, match=r"perception\.weights: .*no\.pt: checkpoint file not found"):
        build_world(parse_scenario(bad, tmp_path / "s.yaml"))


def _person_at(stamp_s: float, x_m: float, track_id: int = 0) -> HumanEstimate:
    return dataclasses.replace(
        _estimate(stamp_s, track_id), keypoints_world_m=np.tile([x_m, 0.0, 1.0], (17, 1))
    )


@pytest.mark.slow
def test_a_new_track_within_a_lost_persons_reach_continues_that_person(tmp_path):
    from agorp.runtime.tracker import Track

    weights = save_random_checkpoint(tmp_path / "topdown.pt", config_name="tiny_crop")
    source = AgorpSource(weights, rate_hz=15.0, latency_s=0.0)
    source._lost = {5: _person_at(1.0, 1.0, track_id=5)}
    # 0.5 s later at most 2 m/s x 0.5 s + 0.5 m = 1.5 m away: the lost person, found again
    near = Track(9, np.zeros(4))
    assert source._reidentify(near, _person_at(1.5, 2.4, track_id=9), live=set())
    assert near.history["delivered"] and near.history["delivered_id"] == 5 and 5 not in source._lost
    assert near.history["previous"].stamp_s == 1.0  # its velocity continues from the lost estimate
    delivered = source._with_velocity(near, _person_at(1.5, 2.4, track_id=9))
    assert delivered.track_id == 5  # from its first frame on, under the lost person's id
    # farther than that: a different person (stays tentative); and never a person seen right now
    source._lost = {5: _person_at(1.0, 1.0, track_id=5)}
    far = Track(10, np.zeros(4))
    assert not source._reidentify(far, _person_at(1.5, 2.6, track_id=10), live=set())
    assert "delivered" not in far.history and "delivered_id" not in far.history
    assert not source._reidentify(Track(11, np.zeros(4)), _person_at(1.5, 1.0), live={5})


def test_a_new_detection_takes_over_a_person_who_is_only_followed(tmp_path):
    from agorp.runtime.tracker import Track

    weights = save_random_checkpoint(tmp_path / "topdown.pt", config_name="tiny_crop")
    source = AgorpSource(weights, rate_hz=15.0, latency_s=0.0)
    followed = Track(5, np.zeros(4), misses=1)
    followed.history.update(delivered=True, detected=_person_at(1.0, 1.0, track_id=5))
    source._tracker.tracks = [followed]
    new = Track(9, np.zeros(4))
    source._tracker.tracks.append(new)
    # the followed track's last *detected* estimate is what the new one is measured against
    assert source._reidentify(new, _person_at(1.2, 1.6, track_id=9), live=set(), followed=[followed])
    assert new.history["delivered_id"] == 5 and source._tracker.tracks == [new]  # the follow ends
    too_far = Track(10, np.zeros(4))
    followed.history["detected"] = _person_at(1.0, 1.0, track_id=5)
    assert not source._reidentify(too_far, _person_at(1.2, 2.0, track_id=10), live=set(), followed=[followed])


def _track_seeing(track_id: int, u_px: float, depth_m: float, *, delivered: bool):
    """A track whose newest crop measured all 17 joints over a 40 x 120 px body at ``u_px``."""
    from types import SimpleNamespace

    from agorp.runtime.tracker import Track

    track = Track(track_id, np.array([u_px, 40.0, 40.0, 130.0]), hits=10 if delivered else 1)
    uv = np.column_stack([np.linspace(u_px + 2, u_px + 38, 17), np.linspace(45, 165, 17)])
    last = SimpleNamespace(
        keypoints_uv_px=uv[None], depth_m=np.full((1, 17), depth_m), measured=np.ones((1, 17), bool)
    )
    track.history.update(window=SimpleNamespace(last_window=last), located=2)
    if delivered:
        track.history["delivered"] = True
    return track


def test_a_second_crop_of_a_delivered_person_is_held_back_or_becomes_their_alias(tmp_path):
    from agorp.runtime.duplicates import body_of

    weights = save_random_checkpoint(tmp_path / "topdown.pt", config_name="tiny_crop")
    source = AgorpSource(weights, rate_hz=15.0, latency_s=0.0)
    person = _track_seeing(0, 100.0, 2.0, delivered=True)
    body = body_of(person.box, *source._measured_depths(person))
    # a tentative track on the same body never becomes a person: its located streak restarts
    tentative = _track_seeing(3, 102.0, 2.1, delivered=False)
    assert source._is_duplicate(tentative, [(body, person)]) and tentative.history["located"] == 0
    # a person 0.6 m behind in the same pixels is somebody else
    behind = _track_seeing(4, 102.0, 2.6, delivered=False)
    assert not source._is_duplicate(behind, [(body, person)]) and behind.history["located"] == 2
    # a delivered duplicate ends; its id carries the person's estimate from now on
    ghost = _track_seeing(2, 101.0, 2.0, delivered=True)
    source._tracker.tracks = [person, ghost]
    source._lost = {2: _person_at(1.0, 1.0, track_id=2)}
    assert source._is_duplicate(ghost, [(body, person)])
    assert source._tracker.tracks == [person] and 2 not in source._lost and source.duplicates == 1
    delivered = source._with_aliases([_person_at(1.5, 2.0, track_id=0)])
    assert [e.track_id for e in delivered] == [0, 2]
    np.testing.assert_array_equal(delivered[1].keypoints_world_m, delivered[0].keypoints_world_m)
    assert source._with_aliases([_person_at(1.5, 2.0, track_id=7)])[1:] == []  # the person unseen: nothing


def test_a_body_confirmed_within_a_followed_persons_reach_continues_them(tmp_path):
    from agorp.runtime.tracker import Track

    weights = save_random_checkpoint(tmp_path / "topdown.pt", config_name="tiny_crop")
    source = AgorpSource(weights, rate_hz=15.0, latency_s=0.0)
    followed = Track(5, np.zeros(4), misses=1)
    followed.history.update(delivered=True, detected=_person_at(1.0, 1.0, track_id=5))
    new = Track(9, np.zeros(4))
    new.history["located"] = source._tracker.min_hits  # a person of its own from this frame on
    source._tracker.tracks = [followed, new]
    # it is delivered, and as the followed person, not as a second one beside them
    assert source._is_person(new, _person_at(1.1, 1.2, track_id=9), live=set(), followed=[followed])
    assert new.history["delivered_id"] == 5 and source._tracker.tracks == [new]
    # far from anyone: a new person; not yet located often enough: not delivered
    alone = Track(10, np.zeros(4))
    alone.history["located"] = source._tracker.min_hits
    assert source._is_person(alone, _person_at(1.1, 4.0, track_id=10), live=set(), followed=[])
    assert alone.history["delivered"] and "delivered_id" not in alone.history
    early = Track(11, np.zeros(4))
    early.history["located"] = 1
    assert not source._is_person(early, _person_at(1.1, 6.0, track_id=11), live=set(), followed=[])


def test_an_estimate_farther_than_the_person_can_move_is_not_theirs(tmp_path):
    from agorp.runtime.tracker import Track

    weights = save_random_checkpoint(tmp_path / "topdown.pt", config_name="tiny_crop")
    source = AgorpSource(weights, rate_hz=15.0, latency_s=0.0)
    track = Track(0, np.zeros(4))
    assert source._moves_plausibly(track, _person_at(1.0, 1.0))  # nothing to compare with
    track.history["previous"] = _person_at(1.0, 1.0)
    # one frame (1/15 s) later: 2 m/s x 0.067 s + 0.3 m = 0.43 m
    assert source._moves_plausibly(track, _person_at(1.0 + 1 / 15, 1.4))
    assert not source._moves_plausibly(track, _person_at(1.0 + 1 / 15, 1.5))
    assert source.implausible_steps == 1
    assert source._moves_plausibly(track, _person_at(1.5, 1.5))  # later, the same place is reachable
