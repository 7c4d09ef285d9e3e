"""Prediction records and their COCO results file: round trip, loadRes accepts the file, the box
derived from keypoints, and bad files or mismatched image ids raise AgorpInputError naming the
file and the reason."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json

import numpy as np
import pytest
from test_evaluation_synthetic import HEIGHT, WIDTH, make_split, noisy_detections, perfect_predictions

from agorp.errors import AgorpInputError
from agorp.evaluation.predictions import (
    KeypointPrediction,
    box_from_keypoints,
    read_predictions,
    write_predictions,
)
from agorp.evaluation.runner import evaluate_predictions
from agorp.evaluation.split import split_from_coco_dict

SPLIT = make_split(num_sequences=2, frames=8)


def test_round_trip_and_pycocotools_loads_the_file(tmp_path):
    preds = perfect_predictions(SPLIT)
    cam = preds[0].keypoints_camera_m.copy()
    cam[3] = np.nan  # an unknown 3-D joint is written as nulls
    preds[0] = dataclasses.replace(preds[0], keypoints_camera_m=cam, box=None)
    path = write_predictions(tmp_path / "p.json", preds)
    back = read_predictions(path, SPLIT.image_ids)
    assert len(back) == len(preds)
    for a, b in zip(preds, back, strict=True):
        np.testing.assert_array_equal(a.keypoints_2d, b.keypoints_2d)
        np.testing.assert_array_equal(a.keypoint_scores, b.keypoint_scores)
        np.testing.assert_array_equal(a.keypoints_camera_m, b.keypoints_camera_m)  # NaN == NaN here
        np.testing.assert_array_equal(a.intention_probs, b.intention_probs)
        assert a.box == b.box and a.score == b.score and a.image_id == b.image_id
    assert json.loads(path.read_text())[0]["keypoints_camera_m"][3] == [None, None, None]
    with contextlib.redirect_stdout(io.StringIO()):
        res = SPLIT.coco.loadRes(str(path))
    assert len(res.getAnnIds()) == len(preds)
    assert evaluate_predictions(SPLIT, back, "file").overall.keypoints.ap == pytest.approx(1.0)


def test_box_from_keypoints_adds_the_margin_and_clips():
    kp = np.zeros((17, 2))
    kp[:, 0] = np.linspace(100, 200, 17)
    kp[:, 1] = np.linspace(50, 150, 17)
    assert box_from_keypoints(kp, WIDTH, HEIGHT) == pytest.approx((90.0, 40.0, 120.0, 120.0))
    kp[:, 0] += 120  # right edge 320 + 10 clipped at W - 0.5
    x, y, w, h = box_from_keypoints(kp, WIDTH, HEIGHT)
    assert x == pytest.approx(210.0) and x + w == pytest.approx(WIDTH - 0.5)
    p = noisy_detections(SPLIT)[0]
    assert p.box is None and p.detection_box(WIDTH, HEIGHT) == box_from_keypoints(
        p.keypoints_2d, WIDTH, HEIGHT
    )


def test_record_validation():
    good = perfect_predictions(SPLIT)[0]
    with pytest.raises(ValueError, match="keypoints_2d"):
        dataclasses.replace(good, keypoints_2d=np.zeros((16, 2)))
    with pytest.raises(ValueError, match="keypoint_scores"):
        dataclasses.replace(good, keypoint_scores=np.full(17, 1.5))
    with pytest.raises(ValueError, match="intention_probs"):
        dataclasses.replace(good, intention_probs=np.full(12, 0.5))
    with pytest.raises(ValueError, match="non-finite"):
        dataclasses.replace(good, keypoints_2d=np.full((17, 2), np.nan))
    with pytest.raises(ValueError, match="score"):
        KeypointPrediction(1, np.zeros((17, 2)), np.zeros(17), 2.0)


def _write(tmp_path, content) -> str:
    path = tmp_path / "bad.json"
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return str(path)


def _entry(**changes):
    entry = {"image_id": 1, "category_id": 1, "keypoints": [1.0, 2.0, 0.5] * 17, "score": 0.9}
    entry.update(changes)
    return entry


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        ("{not json", "not valid JSON"),
        ({"image_id": 1}, "expected a JSON list"),
        ([{"keypoints": [0] * 51, "score": 1}], "missing field 'image_id'"),
        ([_entry(keypoints=[0.0] * 50)], "keypoints: expected 51 numbers"),
        ([_entry(category_id=2)], "category_id"),
        ([_entry(score="high")], "score"),
        ([_entry(keypoints=[1.0, 2.0, 3.0] * 17)], "keypoint_scores"),
        ([_entry(image_id=999)], "image_id 999 is not an image"),
        ([_entry(), _entry()], "image_id 1: more than one prediction"),
    ],
)
def test_bad_prediction_files_name_the_file_and_the_reason(tmp_path, content, reason):
    path = _write(tmp_path, content)
    with pytest.raises(AgorpInputError) as err:
        read_predictions(path, SPLIT.image_ids)
    assert path in str(err.value) and reason in str(err.value)


def test_missing_file_and_runner_id_check(tmp_path):
    with pytest.raises(AgorpInputError, match="not found"):
        read_predictions(tmp_path / "absent.json")
    other = make_split(num_sequences=1, frames=8)
    shifted = [dataclasses.replace(p, image_id=p.image_id + 10_000) for p in perfect_predictions(other)]
    with pytest.raises(AgorpInputError, match="my-method: image_id 10001"):
        evaluate_predictions(SPLIT, shifted, "my-method")


def test_bad_annotation_file_names_the_field():
    from test_evaluation_synthetic import coco_dict

    data = coco_dict(num_sequences=1, frames=8)
    del data["annotations"][2]["head_box"]
    with pytest.raises(AgorpInputError, match="gt.json: annotation 3 .*'head_box'"):
        split_from_coco_dict(data, "gt.json", "test")
    data = coco_dict(num_sequences=1, frames=8)
    data["annotations"][0]["severity"] = "extreme"
    with pytest.raises(AgorpInputError, match="severity 'extreme'"):
        split_from_coco_dict(data, "gt.json", "test")
    data = coco_dict(num_sequences=1, frames=8)
    data["annotations"].append(dict(data["annotations"][0], id=99))
    with pytest.raises(AgorpInputError, match="more than one annotation"):
        split_from_coco_dict(data, "gt.json", "test")
