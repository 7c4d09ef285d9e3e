"""Per-bucket scoring: restricting COCOeval's imgIds equals evaluating a file of that bucket's
images alone; COCO's num_keypoints = 0 ignore trick does not (an unmatched prediction on an
ignored image stays a false positive); buckets partition the split."""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
from pathlib import Path

import numpy as np
import pytest
from test_evaluation_synthetic import coco_dict, make_split, noisy_detections, perfect_predictions

from agorp.evaluation.buckets import SEVERITY_BUCKETS, bucket_image_ids
from agorp.evaluation.coco_metrics import coco_keypoint_metrics
from agorp.evaluation.runner import evaluate_predictions
from agorp.evaluation.split import split_from_coco_dict

SPLIT = make_split()


def _sub_split(image_ids):
    data = coco_dict()
    keep = set(image_ids)
    data["images"] = [i for i in data["images"] if i["id"] in keep]
    data["annotations"] = [a for a in data["annotations"] if a["image_id"] in keep]
    return split_from_coco_dict(data, Path("sub.json"), "sub")


def test_buckets_partition_the_split_in_severity_order():
    buckets = bucket_image_ids(SPLIT)
    assert tuple(buckets) == SEVERITY_BUCKETS
    ids = [i for b in buckets.values() for i in b]
    assert sorted(ids) == sorted(SPLIT.image_ids) and len(ids) == len(set(ids))
    assert all(SPLIT.images[i].severity == b for b, group in buckets.items() for i in group)


def test_restricting_image_ids_equals_evaluating_the_bucket_alone():
    preds = noisy_detections(SPLIT)
    full = evaluate_predictions(SPLIT, preds, "noisy")
    for bucket, ids in bucket_image_ids(SPLIT).items():
        alone = evaluate_predictions(_sub_split(ids), [p for p in preds if p.image_id in set(ids)], "noisy")
        a, b = full.buckets[bucket], alone.overall
        assert a.keypoints.num_images == len(ids) > 0
        for field in ("ap", "ap50", "ap75", "oks_mean"):
            assert getattr(a.keypoints, field) == pytest.approx(getattr(b.keypoints, field), abs=1e-12), (
                bucket
            )
        assert a.pckh == b.pckh and a.detection == b.detection
        assert a.errors_px.occluded.mean == pytest.approx(b.errors_px.occluded.mean)
    severe, unoccluded = full.buckets["severe"].keypoints, full.buckets["unoccluded"].keypoints
    assert severe.oks_mean < unoccluded.oks_mean and severe.ap < unoccluded.ap


def test_the_num_keypoints_ignore_trick_would_count_unmatched_predictions_as_false_positives():
    from pycocotools.cocoeval import COCOeval

    ids = bucket_image_ids(SPLIT)["unoccluded"]
    preds = perfect_predictions(SPLIT)
    # Out-of-bucket predictions far off (OKS < .5), ranked above the bucket's perfect ones.
    preds = [
        p if p.image_id in ids else dataclasses.replace(p, keypoints_2d=p.keypoints_2d + 200.0) for p in preds
    ]
    preds = [p if p.image_id in ids else dataclasses.replace(p, score=1.0) for p in preds]
    preds = [dataclasses.replace(p, score=0.5) if p.image_id in ids else p for p in preds]
    restricted = coco_keypoint_metrics(SPLIT.coco, preds, ids)
    assert restricted.ap == pytest.approx(1.0)
    trick = copy.deepcopy(SPLIT.coco)
    for ann in trick.dataset["annotations"]:
        if ann["image_id"] not in ids:
            ann["num_keypoints"] = 0
    with contextlib.redirect_stdout(io.StringIO()):
        trick.createIndex()
        dt = trick.loadRes(
            [
                {
                    "image_id": p.image_id,
                    "category_id": 1,
                    "keypoints": np.concatenate([p.keypoints_2d, p.keypoint_scores[:, None]], 1)
                    .ravel()
                    .tolist(),
                    "score": p.score,
                }
                for p in preds
            ]
        )
        e = COCOeval(trick, dt, "keypoints")
        e.evaluate()
        e.accumulate()
        e.summarize()
    assert e.stats[0] < 0.5 < restricted.ap


def test_empty_bucket_has_no_values():
    ids = bucket_image_ids(SPLIT)["unoccluded"] + bucket_image_ids(SPLIT)["light"]
    split = _sub_split(ids)
    result = evaluate_predictions(split, perfect_predictions(split), "perfect")
    assert (
        result.buckets["severe"].keypoints.num_images == 0 and result.buckets["severe"].keypoints.ap is None
    )
    assert result.overall.keypoints.ap == pytest.approx(1.0)
