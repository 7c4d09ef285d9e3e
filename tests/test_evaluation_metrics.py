"""Metrics on synthetic splits: perfect predictions score perfectly; known perturbations change
each metric by the hand-derived amount (OKS, AP, PCKh, joint errors, detection F1, intention)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_evaluation_synthetic import make_split, one_hot, perfect_predictions

from agorp.evaluation.coco_metrics import COCO_OKS_SIGMAS, coco_keypoint_metrics, object_keypoint_similarity
from agorp.evaluation.detection import box_iou, detection_f1
from agorp.evaluation.intention_metrics import intention_metrics
from agorp.evaluation.pckh import head_size_px
from agorp.evaluation.runner import evaluate_predictions

SPLIT = make_split()


def shifted(pred, dxy=(0.0, 0.0), d3=(0.0, 0.0, 0.0), **changes):
    return dataclasses.replace(
        pred,
        keypoints_2d=pred.keypoints_2d + np.asarray(dxy),
        keypoints_camera_m=pred.keypoints_camera_m + np.asarray(d3),
        **changes,
    )


def test_perfect_predictions_score_perfectly_overall_and_per_bucket():
    result = evaluate_predictions(SPLIT, perfect_predictions(SPLIT), "perfect")
    for name, m in [("overall", result.overall), *result.buckets.items()]:
        assert m.keypoints.num_images > 0, name
        assert m.keypoints.ap == pytest.approx(1.0) and m.keypoints.ap50 == pytest.approx(1.0), name
        assert m.keypoints.ap75 == pytest.approx(1.0), name
        assert m.keypoints.oks_mean == pytest.approx(1.0, abs=1e-12), name
        assert m.pckh.pckh == 1.0 and m.detection.f1 == 1.0, name
        for errors in (m.errors_px, m.errors_m):
            for group in (errors.visible, errors.occluded):
                assert group.count == 0 or group.mean == 0.0, name
        assert m.intention.accuracy == 1.0 and m.intention.macro_f1 == 1.0, name
    assert result.buckets["unoccluded"].errors_px.occluded.count == 0
    assert result.overall.errors_px.occluded.count > 0


def test_oks_of_a_uniform_shift_matches_the_formula_and_pycocotools():
    d = 6.0  # px along u and v: squared distance 2 d^2 on every joint
    preds = [shifted(p, (d, d)) for p in perfect_predictions(SPLIT)]
    kp = coco_keypoint_metrics(SPLIT.coco, preds, SPLIT.image_ids)
    for image_id, oks in kp.oks_per_image.items():
        truth = SPLIT.images[image_id]
        labelled = truth.visibility > 0
        expected = np.mean(np.exp(-2 * d**2 / (2 * truth.area * (2 * COCO_OKS_SIGMAS[labelled]) ** 2)))
        assert oks == pytest.approx(expected, rel=1e-9)
        ours = object_keypoint_similarity(truth.keypoints[:, :2] + d, truth.keypoints, truth.area)
        assert ours == pytest.approx(expected, rel=1e-9)
    assert kp.oks_mean == pytest.approx(np.mean(list(kp.oks_per_image.values())))
    assert 0.0 < kp.oks_mean < 1.0


def test_ap_with_half_the_images_wrong_is_51_of_101():
    # Ranked first: the perfect half (score 0.9); then the other half, far off (OKS ~ 0, score 0.1).
    # Recall reaches 0.5 at precision 1, so 51 of COCO's 101 recall thresholds (0, 0.01, ..., 0.5)
    # have precision 1 and the rest 0, at every OKS threshold.
    preds = []
    for i, p in enumerate(perfect_predictions(SPLIT)):
        preds.append(dataclasses.replace(p, score=0.9) if i % 2 == 0 else shifted(p, (150.0, 0.0), score=0.1))
    kp = coco_keypoint_metrics(SPLIT.coco, preds, SPLIT.image_ids)
    assert len(SPLIT.images) % 2 == 0
    assert kp.ap == pytest.approx(51 / 101) and kp.ap50 == pytest.approx(51 / 101)
    assert kp.ap75 == pytest.approx(51 / 101)


def test_missing_predictions_lower_ap_and_recall_but_not_mean_oks():
    preds = perfect_predictions(SPLIT)[: len(SPLIT.images) // 4]
    result = evaluate_predictions(SPLIT, preds, "quarter")
    o = result.overall
    assert o.keypoints.num_predicted == len(preds) and o.keypoints.oks_mean == pytest.approx(1.0)
    assert o.keypoints.ap == pytest.approx(26 / 101)  # recall 0.25 at precision 1
    assert o.detection.recall == pytest.approx(0.25) and o.detection.precision == 1.0
    assert o.pckh.pckh == pytest.approx(
        sum((SPLIT.images[p.image_id].visibility > 0).sum() for p in preds)
        / sum((t.visibility > 0).sum() for t in SPLIT.images.values())
    )


def test_pckh_counts_joints_within_half_the_head_size():
    # Even joints displaced by 0.3 head sizes (inside the 0.5 threshold), odd joints by 0.6
    # (outside): PCKh = labelled even joints / labelled joints.
    preds = []
    even = np.arange(17) % 2 == 0
    for p in perfect_predictions(SPLIT):
        size = head_size_px(SPLIT.images[p.image_id].head_box)
        step = np.where(even, 0.3 * size, 0.6 * size)[:, None] * np.array([0.6, 0.8])
        preds.append(dataclasses.replace(p, keypoints_2d=p.keypoints_2d + step))
    result = evaluate_predictions(SPLIT, preds, "pckh")
    labelled = np.stack([t.visibility > 0 for t in SPLIT.images.values()])
    assert result.overall.pckh.pckh == pytest.approx(labelled[:, even].sum() / labelled.sum())
    vis = np.stack([t.visibility == 2 for t in SPLIT.images.values()])
    assert result.overall.pckh.pckh_visible == pytest.approx(vis[:, even].sum() / vis.sum())


def test_joint_errors_of_known_offsets_split_visible_and_occluded():
    preds = [shifted(p, (3.0, 4.0), (0.0, 0.0, 0.1)) for p in perfect_predictions(SPLIT)]
    m = evaluate_predictions(SPLIT, preds, "offset").overall
    for errors, value in ((m.errors_px, 5.0), (m.errors_m, 0.1)):
        assert errors.visible.mean == pytest.approx(value) and errors.occluded.mean == pytest.approx(value)
        assert errors.visible.median == pytest.approx(value)
    vis = np.stack([t.visibility for t in SPLIT.images.values()])
    assert m.errors_px.visible.count == (vis == 2).sum() and m.errors_px.occluded.count == (vis == 1).sum()
    assert m.errors_px.occluded.per_joint_count[0] == 0 and np.isnan(m.errors_px.occluded.per_joint_mean[0])
    # a 3-D-less method: no 3-D errors, every joint missing
    no3d = [dataclasses.replace(p, keypoints_camera_m=None) for p in preds]
    m = evaluate_predictions(SPLIT, no3d, "no3d").overall
    assert m.errors_m.visible.mean is None and m.errors_m.visible.missing == (vis == 2).sum()


def test_detection_f1_half_the_boxes_off():
    preds = []
    for i, p in enumerate(perfect_predictions(SPLIT)):
        x, y, w, h = p.box
        preds.append(p if i % 2 == 0 else dataclasses.replace(p, box=(x + 0.7 * w, y, w, h)))  # IoU 0.3/1.7
    d = evaluate_predictions(SPLIT, preds, "boxes").overall.detection
    n = len(SPLIT.images)
    assert (d.tp, d.fp, d.fn) == (n // 2, n // 2, n // 2)
    assert d.precision == 0.5 and d.recall == 0.5 and d.f1 == 0.5


def test_box_iou_values():
    assert box_iou([0, 0, 10, 10], [0, 0, 10, 10]) == 1.0
    assert box_iou([0, 0, 10, 10], [5, 0, 10, 10]) == pytest.approx(50 / 150)
    assert box_iou([0, 0, 10, 10], [20, 0, 10, 10]) == 0.0
    assert detection_f1([(np.array([0, 0, 10, 10]), None)]).f1 is None


def test_intention_accuracy_and_macro_f1_by_hand():
    true = np.array([0, 0, 0, 1, 1, 2])
    pred = np.array([0, 0, 1, 1, 3, 2])  # class 3 is absent from the truth
    r = intention_metrics(true, np.stack([one_hot(c) for c in pred]))
    assert r.accuracy == pytest.approx(4 / 6)
    # F1: class 0: tp 2, fp 0, fn 1 -> 0.8; class 1: tp 1, fp 1, fn 1 -> 0.5; class 2: 1.0
    assert r.per_class_f1 == pytest.approx({0: 0.8, 1: 0.5, 2: 1.0})
    assert r.macro_f1 == pytest.approx((0.8 + 0.5 + 1.0) / 3) and r.classes == (0, 1, 2)
    assert intention_metrics(np.zeros(0), np.zeros((0, 12))).accuracy is None
