"""Boxes refined by the crop network's pose (agorp.model.pose_box)."""

import numpy as np
import pytest

from agorp.model.pose_box import (
    BODY_BEYOND_JOINTS,
    POSE_SCORE_WEIGHT,
    body_beyond_joints,
    pose_boxes,
    refine_boxes,
    rescore,
    second_look,
    suppress,
)

FRAME_WH = (320, 240)


def _standing(x0: float, y0: float, height: float) -> np.ndarray:
    """(17, 2) joints of a person whose joints span [x0, x0 + height / 3] x [y0, y0 + height]."""
    rng = np.random.default_rng(0)
    uv = np.column_stack([x0 + rng.uniform(0, height / 3, 17), y0 + rng.uniform(0, height, 17)])
    uv[0] = (x0, y0)
    uv[1] = (x0 + height / 3, y0 + height)
    return uv


def test_the_pose_box_reaches_past_the_joints_by_the_body_beyond_them():
    uv = _standing(100.0, 50.0, 100.0)
    (box,) = pose_boxes(uv[None], FRAME_WH)
    left, top, right, bottom = BODY_BEYOND_JOINTS
    expected = [
        100.0 - 100 * left,
        50.0 - 100 * top,
        100 / 3 + 100 * (left + right),
        100.0 * (1 + top + bottom),
    ]
    np.testing.assert_allclose(box, expected, atol=1e-9)


def test_the_pose_box_is_clipped_to_the_frame():
    uv = _standing(-30.0, 150.0, 150.0)  # past the left and the bottom edge
    (box,) = pose_boxes(uv[None], FRAME_WH)
    assert box[0] == -0.5 and box[1] + box[3] == pytest.approx(FRAME_WH[1] - 0.5)


def test_the_refined_box_averages_the_corners_of_the_two_boxes():
    uv = _standing(100.0, 50.0, 100.0)
    detector = np.array([[80.0, 40.0, 80.0, 160.0]])
    posed = pose_boxes(uv[None], FRAME_WH)
    half = refine_boxes(detector, uv[None], FRAME_WH, pose_weight=0.5)
    corners = lambda b: np.concatenate([b[:, :2], b[:, :2] + b[:, 2:]], axis=1)  # noqa: E731
    np.testing.assert_allclose(corners(half), 0.5 * (corners(detector) + corners(posed)))
    np.testing.assert_allclose(refine_boxes(detector, uv[None], FRAME_WH, pose_weight=0.0), detector)
    np.testing.assert_allclose(refine_boxes(detector, uv[None], FRAME_WH, pose_weight=1.0), posed)


def test_no_boxes_refine_to_no_boxes():
    assert refine_boxes(np.zeros((0, 4)), np.zeros((0, 17, 2)), FRAME_WH).shape == (0, 4)


def test_the_body_beyond_the_joints_is_measured_on_frames_with_the_whole_body_in_view():
    uv = _standing(100.0, 50.0, 100.0)
    keypoints = np.concatenate([uv, np.full((17, 1), 2.0)], axis=1)
    box = [96.0, 42.0, 100 / 3 + 8.0, 112.0]  # 4 px left and right, 8 px up, 4 px down
    hidden = keypoints.copy()
    hidden[3, 2] = 0  # a joint out of view: not measured
    reach = body_beyond_joints(np.stack([keypoints, hidden]), np.array([box, [0, 0, 9, 9]]), FRAME_WH)
    np.testing.assert_allclose(reach, [0.04, 0.08, 0.04, 0.04], atol=1e-9)
    with pytest.raises(ValueError, match="no frame"):
        body_beyond_joints(hidden[None], np.array([box]), FRAME_WH)


def test_a_crop_that_finds_no_confident_joint_lowers_its_detections_score():
    scores = np.array([0.6, 0.6, 0.3])
    confidence = np.stack([np.full(17, 0.9), np.full(17, 0.1), np.full(17, 0.9)])
    revised = rescore(scores, confidence)
    np.testing.assert_allclose(
        revised, scores ** (1 - POSE_SCORE_WEIGHT) * confidence[:, 0] ** POSE_SCORE_WEIGHT
    )
    assert revised[0] > 0.6 > 0.4 > revised[1]  # a confident pose passes the 0.4 threshold, an empty crop not
    np.testing.assert_allclose(rescore(scores, confidence, weight=0.0), scores)


def test_of_two_boxes_on_one_person_the_lower_scored_is_suppressed_a_neighbour_is_not():
    boxes = np.array([[100.0, 50, 40, 120], [104, 54, 40, 120], [150, 50, 40, 120]])
    assert suppress(boxes, np.array([0.5, 0.7, 0.6])).tolist() == [1, 2]


def test_the_second_look_refines_rescores_and_suppresses():
    uv = np.stack([_standing(100.0, 50.0, 100.0), _standing(102.0, 52.0, 100.0)])
    boxes = np.array([[90.0, 40, 60, 130], [80.0, 30, 80, 150]])  # two detections of one person
    kept, refined, scores = second_look(boxes, np.array([0.5, 0.45]), uv, np.full((2, 17), 0.8), FRAME_WH)
    assert kept.tolist() == [0]
    np.testing.assert_allclose(refined, refine_boxes(boxes, uv, FRAME_WH)[:1])
    np.testing.assert_allclose(scores, rescore(np.array([0.5]), np.full((1, 17), 0.8)))


def test_a_frame_without_detections_has_none_after_the_second_look():
    kept, boxes, scores = second_look(
        np.zeros((0, 4)), np.zeros(0), np.zeros((0, 17, 2)), np.zeros((0, 17)), FRAME_WH
    )
    assert kept.shape == (0,) and boxes.shape == (0, 4) and scores.shape == (0,)
