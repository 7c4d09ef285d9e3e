"""Boxes refined by the crop network's pose (agorp.model.pose_box)."""

import numpy as np
import pytest

from agorp.model.pose_box import BODY_BEYOND_JOINTS, body_beyond_joints, pose_boxes, refine_boxes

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
