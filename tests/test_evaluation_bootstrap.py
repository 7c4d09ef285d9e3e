"""Paired bootstrap of AP differences: the AP computed from per-image OKS equals COCOeval's
(with ties in score, images without a prediction, every bucket), the resampling is seeded and
paired, and a method that is better on every image is ahead in every replicate."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_evaluation_synthetic import make_split, noisy_detections, perfect_predictions

from agorp.errors import AgorpInputError
from agorp.evaluation.bootstrap import (
    average_precision,
    bootstrap_difference,
    check_against_cocoeval,
    scored_images,
)
from agorp.evaluation.buckets import SEVERITY_BUCKETS, bucket_image_ids
from agorp.evaluation.coco_metrics import coco_keypoint_metrics


def _noisier(split, seed, hidden_error_px, drop_every=0, tie_scores=False):
    preds = noisy_detections(split, seed=seed, noise_px=3.0, hidden_error_px=hidden_error_px)
    if tie_scores:
        preds = [dataclasses.replace(p, score=round(p.score, 1)) for p in preds]
    if drop_every:
        preds = [p for i, p in enumerate(preds) if i % drop_every]
    return preds


@pytest.mark.parametrize("bucket", ["all", *SEVERITY_BUCKETS])
@pytest.mark.parametrize("drop_every,tie_scores", [(0, False), (5, True)])
def test_ap_from_per_image_oks_equals_cocoeval(bucket, drop_every, tie_scores):
    split = make_split(num_sequences=6, frames=12, seed=3)
    preds = _noisier(split, seed=2, hidden_error_px=12.0, drop_every=drop_every, tie_scores=tie_scores)
    images = scored_images(split, preds, bucket)
    ids = split.image_ids if bucket == "all" else bucket_image_ids(split)[bucket]
    expected = coco_keypoint_metrics(split.coco, preds, ids).ap
    assert images.ignored == 0 and 0.0 < expected < 1.0
    assert check_against_cocoeval(images) == pytest.approx(expected, abs=1e-12)


def test_average_precision_of_hand_computed_cases():
    # all right: AP 1; all wrong: AP 0; a wrong prediction ranked first costs precision at every recall
    assert average_precision(np.ones(4), np.array([0.9, 0.8, 0.7, 0.6]), 4) == pytest.approx(1.0)
    assert average_precision(np.zeros(4), np.array([0.9, 0.8, 0.7, 0.6]), 4) == 0.0
    ap = average_precision(np.array([0.0, 1.0]), np.array([0.9, 0.8]), 2)
    # recall 0.5 reached at precision 1/2; recall points 0..0.5 -> 0.5, above -> 0
    assert ap == pytest.approx(0.5 * 51 / 101)
    with pytest.raises(ValueError, match="at least one"):
        average_precision(np.zeros(0), np.zeros(0), 0)


def test_bootstrap_is_seeded_paired_and_sees_a_uniformly_better_method():
    split = make_split(num_sequences=6, frames=12, seed=3)
    good = scored_images(split, perfect_predictions(split), "all")
    bad = scored_images(split, _noisier(split, seed=2, hidden_error_px=25.0), "all")
    a = bootstrap_difference(good, bad, samples=200, seed=4)
    b = bootstrap_difference(good, bad, samples=200, seed=4)
    assert a == b  # seeded
    assert a.share_ahead == 1.0 and a.low > 0.0 and a.method_ap == pytest.approx(100.0)
    assert a.low <= a.difference <= a.high
    same = bootstrap_difference(bad, bad, samples=50, seed=4)  # paired: a method against itself
    assert (same.difference, same.low, same.high, same.share_ahead) == (0.0, 0.0, 0.0, 0.0)


def test_bootstrap_refuses_unpaired_sets_and_unknown_buckets():
    split = make_split(num_sequences=6, frames=12, seed=3)
    full = scored_images(split, perfect_predictions(split), "all")
    severe = scored_images(split, perfect_predictions(split), "severe")
    with pytest.raises(AgorpInputError, match="different images"):
        bootstrap_difference(full, severe, samples=10, seed=0)
    with pytest.raises(AgorpInputError, match="bucket 'hidden'"):
        scored_images(split, perfect_predictions(split), "hidden")
