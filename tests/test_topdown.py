"""Top-down AGORP: crop geometry, the person detector, the tracker, detection F1, the crop stage."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from agorp.data.crops import FLIP_PERMUTATION, crop_frames, crop_windows, from_crop_px, to_crop_px
from agorp.evaluation.person_detection import best_threshold, person_detection_f1
from agorp.model.agorp_model import AgorpModel
from agorp.model.config import get_config
from agorp.model.person_detector import (
    DETECTOR_STRIDE,
    DetectorOutput,
    PersonDetector,
    decode_detections,
    detector_loss,
)
from agorp.model.topdown import detect_people, observe_crops
from agorp.runtime.tracker import BoxTracker, boxes_iou
from agorp.training.crop_stage import crop_batch, crop_stage_loss

torch.set_num_threads(1)
CROP = (128, 96)


def test_crop_window_keeps_the_aspect_and_the_margin():
    w = crop_windows(torch.tensor([[10.0, 20.0, 30.0, 120.0], [0.0, 0.0, 200.0, 60.0]]), CROP)
    cx, cy, ch, cw = w.unbind(-1)
    assert torch.allclose(cx, torch.tensor([25.0, 100.0])) and torch.allclose(cy, torch.tensor([80.0, 30.0]))
    assert torch.allclose(ch, torch.tensor([150.0, 200.0 * 4 / 3 * 1.25]))  # tall: height; wide: width
    assert torch.allclose(cw / ch, torch.tensor(96 / 128))


def test_crop_pixel_maps_are_inverse_and_mirror():
    g = torch.Generator().manual_seed(0)
    windows = torch.tensor([[150.0, 100.0, 200.0, 150.0], [30.0, 40.0, 64.0, 48.0]], dtype=torch.float64)
    uv = torch.rand(2, 17, 2, generator=g, dtype=torch.float64) * 300
    back = from_crop_px(to_crop_px(uv, windows, CROP), windows, CROP)
    assert torch.allclose(back, uv, atol=1e-9)
    # the window centre is the crop centre
    centre = to_crop_px(windows[:, None, :2], windows, CROP)[:, 0]
    assert torch.allclose(centre, torch.tensor([[47.5, 63.5]] * 2, dtype=torch.float64))


def test_crop_frames_samples_the_right_pixels():
    """A frame whose pixel values are their own coordinates: each crop pixel reads the pixel its
    centre maps to (nearest), and a mirrored crop reads it mirrored."""
    h, w = 240, 320
    vs, us = torch.meshgrid(
        torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32), indexing="ij"
    )
    coords = torch.stack([us, vs])[None]  # (1, 2, H, W)
    rgb = torch.zeros(1, 3, h, w)
    window = torch.tensor([[160.0, 120.0, 128.0, 96.0]])  # 1 crop px = 1 frame px
    _, (c,) = crop_frames(window, CROP, rgb, (coords,))
    expected_u = 160.0 - 47.5 + torch.arange(96.0)
    assert torch.allclose(c[0, 0, 10], expected_u.floor() + (expected_u % 1 >= 0.5).float(), atol=1.0)
    _, (m,) = crop_frames(window, CROP, rgb, (coords,), flip=torch.tensor([True]))
    assert torch.equal(m[0, 0, 10], c[0, 0, 10].flip(-1))


def test_crop_batch_puts_the_keypoints_on_their_pixels_and_swaps_sides_when_mirrored():
    h, w = 240, 320
    g = torch.Generator().manual_seed(1)
    uv = torch.rand(1, 1, 17, 2, generator=g) * torch.tensor([60.0, 150.0]) + torch.tensor([130.0, 45.0])
    rgb = torch.zeros(1, 1, 3, h, w)
    for j, (u, v) in enumerate(uv[0, 0]):
        rgb[0, 0, 0, round(float(v)), round(float(u))] = (j + 1) / 17.0  # a marker per joint
    batch = {
        "rgb": rgb,
        "depth": torch.ones(1, 1, 1, h, w),
        "occlusion_mask": torch.zeros(1, 1, 1, h, w),
        "keypoints_2d": uv,
        "visibility": torch.full((1, 1, 17), 2),
        "bbox": torch.tensor([[[125.0, 40.0, 70.0, 160.0]]]),
    }
    for rng in (None, np.random.default_rng(3)):
        crops = crop_batch(batch, CROP, rng)
        for j in range(17):
            u, v = crops["keypoints_2d"][0, j]
            if crops["visibility"][0, j] == 0:
                continue
            r0, c0 = round(float(v)), round(float(u))
            patch = crops["rgb"][0, 0, max(r0 - 2, 0) : r0 + 3, max(c0 - 2, 0) : c0 + 3]
            # the brightest marker near the label is this joint's (or its mirror twin's: same pixel)
            assert patch.max() > 0.0, j
    flipped = crop_batch(batch, CROP, np.random.default_rng(0))
    plain = crop_batch(batch, CROP, None)
    assert FLIP_PERMUTATION[FLIP_PERMUTATION[5]] == 5 and FLIP_PERMUTATION[5] == 6
    assert flipped["rgb"].shape == plain["rgb"].shape == (1, 3, *CROP)


@pytest.mark.slow
def test_crop_stage_loss_trains():
    config = get_config("tiny_crop")
    torch.manual_seed(0)
    model = AgorpModel(config)
    h, w = 64, 64
    g = torch.Generator().manual_seed(0)
    batch = {
        "rgb": torch.rand(2, 1, 3, h, w, generator=g),
        "depth": 1.0 + torch.rand(2, 1, 1, h, w, generator=g),
        "occlusion_mask": torch.zeros(2, 1, 1, h, w),
        "keypoints_2d": 16 + 32 * torch.rand(2, 1, 17, 2, generator=g),
        "visibility": torch.full((2, 1, 17), 2),
        "bbox": torch.tensor([[[10.0, 10.0, 40.0, 44.0]], [[12.0, 8.0, 36.0, 48.0]]]),
    }
    crops = crop_batch(batch, (config.image_height, config.image_width), None)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(15):
        terms = crop_stage_loss(model, crops, config)
        opt.zero_grad()
        terms.total.backward()
        opt.step()
        losses.append(float(terms.total.detach()))
    assert losses[-1] < 0.8 * losses[0]
    assert terms.temp == 0 and terms.intention == 0


def _output_with_one_person(h, w, row, col, size_px, offset):
    logits = torch.full((1, 1, h, w), -8.0)
    logits[0, 0, row, col] = 4.0
    log_size = torch.zeros(1, 2, h, w)
    log_size[0, :, row, col] = torch.log(torch.tensor(size_px) / DETECTOR_STRIDE)
    off = torch.zeros(1, 2, h, w)
    off[0, :, row, col] = torch.tensor(offset)
    return DetectorOutput(logits, log_size, off)


def test_decode_detections_gives_the_encoded_box_in_frame_pixels():
    out = _output_with_one_person(30, 40, 12, 20, [24.0, 60.0], [0.25, -0.5])
    (det,) = decode_detections(out, threshold=0.5, max_people=4, scale_xy=(2.0, 2.0))
    assert det.boxes_xywh.shape == (1, 4) and det.scores[0] > 0.9
    cx = (20 + 0.25 + 0.5) * 4 - 0.5
    cy = (12 - 0.5 + 0.5) * 4 - 0.5
    x, y, bw, bh = det.boxes_xywh[0].tolist()
    assert bw == pytest.approx(48.0) and bh == pytest.approx(120.0)
    assert (x + 0.5) / 2 - 0.5 + 12.0 == pytest.approx(cx, abs=1e-4)
    assert (y + 0.5) / 2 - 0.5 + 30.0 == pytest.approx(cy, abs=1e-4)
    assert decode_detections(out, threshold=0.999, max_people=4)[0].boxes_xywh.shape == (0, 4)


@pytest.mark.slow
def test_detector_learns_a_box_in_depth():
    torch.manual_seed(0)
    net = PersonDetector(width=8)
    rgb = torch.full((2, 3, 60, 80), 0.5)
    depth = torch.full((2, 1, 60, 80), 4.0)
    depth[0, :, 10:50, 20:36] = 1.5
    depth[1, :, 5:40, 50:70] = 2.0
    boxes = [torch.tensor([[19.5, 9.5, 16.0, 40.0]]), torch.tensor([[49.5, 4.5, 20.0, 35.0]])]
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    first = None
    for _ in range(60):
        loss = detector_loss(net(rgb, depth), boxes)
        opt.zero_grad()
        loss.backward()
        opt.step()
        first = float(loss) if first is None else first
    assert float(loss) < 0.3 * first
    net.eval()
    with torch.no_grad():
        dets = decode_detections(net(rgb, depth), threshold=0.2, max_people=2)
    for d, b in zip(dets, boxes, strict=True):
        assert len(d.scores) >= 1
        assert boxes_iou(d.boxes_xywh[:1].numpy(), b.numpy())[0, 0] > 0.5


@pytest.mark.slow
def test_topdown_functions_run_on_a_top_down_model_and_refuse_others():
    config = get_config("tiny_crop")
    model = AgorpModel(config).eval()
    rgb, depth = torch.rand(2, 3, 120, 160), 1.0 + torch.rand(2, 1, 120, 160)
    dets = detect_people(model, rgb, depth, threshold=0.01)
    assert len(dets) == 2
    obs = observe_crops(
        model, rgb, depth, torch.tensor([0, 1]), torch.tensor([[10.0, 5, 40, 90], [60, 20, 30, 70]])
    )
    assert obs.uv_px.shape == (2, 17, 2) and obs.confidence.shape == (2, 17)
    assert torch.all((obs.confidence >= 0) & (obs.confidence <= 1))
    with pytest.raises(ValueError, match="no person detector"):
        detect_people(AgorpModel(get_config("tiny")), rgb, depth)


def test_detector_flip_test_scores_a_frame_and_its_mirror_image_alike():
    torch.manual_seed(0)
    model = AgorpModel(get_config("tiny_crop")).eval()
    rgb, depth = torch.rand(1, 3, 120, 160), 1.0 + torch.rand(1, 1, 120, 160)
    plain = detect_people(model, rgb, depth, threshold=0.0, flip=False)[0]
    one = detect_people(model, rgb, depth, threshold=0.0, flip=True)[0]
    mirror = detect_people(model, rgb.flip(-1), depth.flip(-1), threshold=0.0, flip=True)[0]
    assert not torch.equal(one.scores, plain.scores)  # the mirrored look counts
    # mirrored centre maps and box sizes (to rounding: a convolution of the mirror is not bit-mirrored)
    torch.testing.assert_close(mirror.scores, one.scores, rtol=1e-4, atol=1e-6)
    torch.testing.assert_close(mirror.boxes_xywh[:, 2:], one.boxes_xywh[:, 2:], rtol=1e-4, atol=1e-4)


def test_tracker_predicts_a_walking_person_through_missed_frames():
    tracker = BoxTracker(min_iou=0.1, max_misses=5)
    box = np.array([10.0, 50.0, 40.0, 100.0])
    step = np.array([30.0, 0.0, 0.0, 0.0])  # 30 px per frame across the image, wider than 3/4 of the box
    ids = [tracker.update(box[None] + k * step)[0][0].track_id for k in range(3)]
    # two frames without a detection, then the person 3 steps on: no overlap with the last box
    tracker.update(np.zeros((0, 4)))
    tracker.update(np.zeros((0, 4)))
    later = box + 5 * step
    assert float(boxes_iou(later[None], (box + 2 * step)[None])[0, 0]) == 0.0
    assert tracker.update(later[None])[0][0].track_id == ids[0] == ids[1] == ids[2] == 0
    assert len(tracker.tracks) == 1


def test_tracker_confirms_only_a_streak_of_matches():
    tracker = BoxTracker(min_iou=0.1, max_misses=10, min_hits=3)
    box = np.array([[100.0, 50.0, 40.0, 100.0]])
    none = np.zeros((0, 4))
    for frame in (box, none, box, none, box, none, box):  # a detection that flickers
        tracker.update(frame)
    (flicker,) = tracker.tracks
    assert flicker.hits == 4 and not flicker.confirmed
    for _ in range(3):
        tracker.update(box)
    assert flicker.confirmed and len(tracker.tracks) == 1


def test_continuation_boxes_continue_a_track_and_never_start_one():
    """ByteTrack's second association: a low-score box continues the track the confident boxes
    left unmatched (its streak goes on, so it is confirmed in three frames); low-score boxes
    matching no track are dropped, and never take a track a confident box matched."""
    tracker = BoxTracker(min_iou=0.1, max_misses=10, min_hits=3)
    walker = np.array([[100.0, 50.0, 40.0, 100.0]])
    ghost = np.array([[250.0, 20.0, 30.0, 60.0]])  # a low-score box on nobody
    none = np.zeros((0, 4))
    assert tracker.update(none, ghost) == [] and tracker.tracks == []  # never starts a track
    ((track, row),) = tracker.update(walker)
    assert row == 0 and not track.confirmed
    # unsure of the walker in this frame: the low-score box continues the track (row M + 1)
    assigned = tracker.update(none, np.concatenate([ghost, walker + [4, 0, 0, 0]]))
    assert assigned == [(track, 1)] and track.streak == 2 and track.misses == 0
    tracker.update(none, walker + [8, 0, 0, 0])
    assert track.confirmed and len(tracker.tracks) == 1
    # a low-score box overlapping the predicted box by less than 0.5 (the arm beside the
    # person) does not continue the track: it stays unmatched (and could be followed)
    beside = walker + [30, 0, 0, 0]
    assert 0.1 < float(boxes_iou(track.predicted_box()[None], beside)[0, 0]) < 0.5
    assert tracker.update(none, beside) == [] and track.misses == 1
    # a track the owner does not let continue stays unmatched
    assert tracker.update(none, track.predicted_box()[None], lambda t: t is not track) == []
    # a confident box and a low-score one on the same person: the confident one wins
    assigned = tracker.update(walker + [12, 0, 0, 0], walker + [13, 0, 0, 0])
    assert assigned == [(track, 0)]
    np.testing.assert_allclose(track.box, (walker + [12, 0, 0, 0])[0])


def test_tracker_keeps_ids_across_frames_and_ends_lost_tracks():
    tracker = BoxTracker(min_iou=0.2, max_misses=2)
    a, b = np.array([0.0, 0, 20, 50]), np.array([100.0, 0, 20, 50])
    first = tracker.update(np.stack([a, b]))
    assert [t.track_id for t, _ in first] == [0, 1]
    moved = tracker.update(np.stack([b + [3, 0, 0, 0], a + [2, 1, 0, 0]]))  # order swapped
    assert [t.track_id for t, _ in moved] == [1, 0]
    for _ in range(3):
        tracker.update(np.stack([a]))  # b unseen three times: its track ends
    assert [t.track_id for t in tracker.tracks] == [0]
    again = tracker.update(np.stack([a, b]))
    assert [t.track_id for t, _ in again] == [0, 2]  # ids are never reused
    with pytest.raises(ValueError):
        BoxTracker(min_iou=0.0)


def test_a_followed_track_moves_with_its_pose_and_keeps_its_id():
    tracker = BoxTracker(min_iou=0.1, max_misses=3)
    box = np.array([10.0, 50.0, 40.0, 100.0])
    step = np.array([30.0, 0.0, 0.0, 0.0])
    for k in range(3):
        tracker.update(box[None] + k * step)
    (track,) = tracker.tracks
    for k in range(3, 8):  # five frames the detector misses, more than max_misses
        tracker.update(np.zeros((0, 4)))
        assert track.misses == 1
        np.testing.assert_allclose(track.expected_box(), box + k * step)  # where it should be now
        track.followed(box + k * step)  # a crop there found the person
        assert track.misses == 0 and track.followed_frames == k - 2
    assert tracker.tracks == [track] and track.streak == 3  # alive; the streak is the detector's
    ((matched, _),) = tracker.update((box + 8 * step)[None])
    assert matched is track and track.followed_frames == 0


def test_person_detection_f1_by_hand():
    truth = {1: [np.array([0.0, 0, 10, 10]), np.array([50.0, 50, 10, 10])], 2: [np.array([0.0, 0, 10, 10])]}
    detections = {
        1: (np.array([[0.0, 0, 10, 10], [0.0, 0, 10, 11], [80.0, 80, 5, 5]]), np.array([0.9, 0.8, 0.3])),
        2: (np.array([[1.0, 1, 10, 10]]), np.array([0.6])),
    }
    r = person_detection_f1(truth, detections, threshold=0.5)
    # image 1: one TP, the duplicate is a FP, the low-score box is below threshold; one GT missed
    assert (r.true_positives, r.false_positives, r.false_negatives) == (2, 1, 1)
    assert r.f1 == pytest.approx(2 / 3)
    best = best_threshold(truth, detections)
    assert best.f1 >= r.f1 and math.isfinite(best.threshold)


def test_the_eval_note_gives_the_refined_boxes_f1_and_the_detectors_own():
    from agorp.commands.eval import setup_note

    refined = {"threshold": 0.4, "f1": 0.792, "precision": 0.85, "recall": 0.741}
    own = {"threshold": 0.4, "f1": 0.719, "precision": 0.772, "recall": 0.672}
    note = setup_note({**refined, "best_on_this_split": refined, "detector_boxes": own})
    assert note.startswith("Person detection on every person in the frames: F1 0.792 (precision 0.850")
    assert (
        "the detector's own boxes and scores, before the crops' second look: F1 0.719 (precision 0.772"
        in note
    )
    assert "own boxes" not in setup_note(refined)
    loop = {"threshold": 0.4, "f1": 0.843, "precision": 0.88, "recall": 0.809}
    note = setup_note({**refined, "detector_boxes": own, "loop_detections": loop})
    assert note.endswith("as the loop's agorp source tracks them: F1 0.843 (precision 0.880, recall 0.809).")
    assert "the loop" not in setup_note(refined)
