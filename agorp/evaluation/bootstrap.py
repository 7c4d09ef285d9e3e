"""How sure an AP difference is: a paired bootstrap over sequences.

Two methods' predictions on the same split differ in AP by some points; the question is whether
another split of the same generator would show the same. Frames of one sequence are correlated
(the same person, motion and occluders), so the resampled unit is the sequence: each replicate
draws the split's sequences with replacement, keeps their images of one severity bucket, and
scores both methods on exactly those images (paired). The report is the observed difference, the
2.5 / 97.5 % percentiles of the replicates' differences and the share of replicates in which the
method is ahead.

COCOeval cannot score a multiset of images (it takes ``np.unique`` of ``params.imgIds``), so a
replicate's AP is computed here from per-image OKS values that COCOeval itself computed once per
method: with one annotated person and at most one prediction per image (our splits), keypoint AP is
a function of each image's OKS and person score alone (:func:`average_precision`).
:func:`check_against_cocoeval` confirms that on the whole bucket before any replicate is drawn.
Images whose ground truth COCO ignores (no labelled joint) are left out of the bootstrap, and the
report says how many.

    python -m agorp.evaluation.bootstrap --data DIR --split test --predictions EVAL/predictions \\
        --method "AGORP_kept_joints_pass" --against single-frame kalman-cv --bucket severe
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from agorp.errors import AgorpInputError
from agorp.evaluation.buckets import SEVERITY_BUCKETS, bucket_image_ids
from agorp.evaluation.coco_metrics import coco_keypoint_metrics
from agorp.evaluation.predictions import KeypointPrediction, check_image_ids, read_predictions
from agorp.evaluation.split import EvalSplit, load_split

__all__ = [
    "BootstrapResult",
    "ScoredImages",
    "average_precision",
    "bootstrap_difference",
    "check_against_cocoeval",
    "scored_images",
]

OKS_THRESHOLDS = np.linspace(0.5, 0.95, 10)  # COCOeval Params.setKpParams iouThrs
RECALL_POINTS = np.linspace(0.0, 1.0, 101)  # COCOeval recThrs


def average_precision(oks: np.ndarray, scores: np.ndarray, num_truth: int) -> float:
    """COCO keypoint AP@[.5:.95] for images with one annotated person each and one prediction on
    each of the first ``len(oks)`` of them (``num_truth`` >= that counts the images, predicted or
    not): ``oks`` (N,) each prediction's OKS with its image's person, ``scores`` (N,) the person
    scores that rank predictions across images. The same arithmetic as COCOeval.accumulate:
    stable descending sort by score, a true positive where OKS >= threshold, precision made
    monotone, sampled at 101 recall points, averaged over the ten thresholds.
    """
    if num_truth <= 0:
        raise ValueError("average_precision needs at least one annotated image")
    order = np.argsort(-np.asarray(scores, dtype=np.float64), kind="mergesort")
    ranked = np.asarray(oks, dtype=np.float64)[order]
    per_threshold = []
    for t in OKS_THRESHOLDS:
        tp = np.cumsum(ranked >= min(t, 1.0 - 1e-10))
        fp = np.cumsum(ranked < min(t, 1.0 - 1e-10))
        recall = tp / num_truth
        precision = tp / np.maximum(tp + fp, np.spacing(1))
        precision = np.maximum.accumulate(precision[::-1])[::-1]  # monotone, as COCO's loop
        index = np.searchsorted(recall, RECALL_POINTS, side="left")
        sampled = np.where(index < len(precision), precision[np.minimum(index, len(precision) - 1)], 0.0)
        per_threshold.append(sampled.mean())
    return float(np.mean(per_threshold))


@dataclass(frozen=True)
class ScoredImages:
    """One method on one bucket: per image (bucket order) its sequence, OKS and person score.

    ``predicted`` is False for images without a prediction (OKS and score then unused);
    ``ignored`` counts the bucket's images left out because COCO ignores their ground truth.
    """

    image_ids: np.ndarray  # (N,) int
    sequence_ids: np.ndarray  # (N,) int
    oks: np.ndarray  # (N,)
    scores: np.ndarray  # (N,)
    predicted: np.ndarray  # (N,) bool
    ignored: int
    cocoeval_ap: float | None


def scored_images(split: EvalSplit, predictions: list[KeypointPrediction], bucket: str) -> ScoredImages:
    """Run COCOeval once on the bucket and keep what a replicate needs."""
    if bucket not in SEVERITY_BUCKETS and bucket != "all":
        raise AgorpInputError(
            f"bootstrap: bucket {bucket!r}: must be 'all' or one of {list(SEVERITY_BUCKETS)}"
        )
    ids = split.image_ids if bucket == "all" else bucket_image_ids(split)[bucket]
    if not ids:
        raise AgorpInputError(f"{split.annotation_file}: bucket {bucket!r} has no images")
    predictions = check_image_ids(predictions, split.image_ids, "bootstrap")
    by_image = {p.image_id: p for p in predictions}
    metrics = coco_keypoint_metrics(split.coco, predictions, ids)
    kept = [
        i
        for i in ids
        if i in metrics.oks_per_image or (i not in by_image and split.images[i].visibility.any())
    ]
    return ScoredImages(
        image_ids=np.array(kept, dtype=int),
        sequence_ids=np.array([split.images[i].sequence_id for i in kept], dtype=int),
        oks=np.array([metrics.oks_per_image.get(i, 0.0) for i in kept]),
        scores=np.array([by_image[i].score if i in by_image else 0.0 for i in kept]),
        predicted=np.array([i in by_image for i in kept], dtype=bool),
        ignored=len(ids) - len(kept),
        cocoeval_ap=metrics.ap,
    )


def _ap(images: ScoredImages, rows: np.ndarray) -> float:
    chosen = rows[images.predicted[rows]]
    return average_precision(images.oks[chosen], images.scores[chosen], len(rows))


def check_against_cocoeval(images: ScoredImages, tol: float = 1e-9) -> float:
    """AP of the whole bucket from the per-image values; raises when it differs from COCOeval's
    (possible only if a bucket image has ignored ground truth, which the check then exposes)."""
    ap = _ap(images, np.arange(len(images.image_ids)))
    if images.ignored == 0 and images.cocoeval_ap is not None and abs(ap - images.cocoeval_ap) > tol:
        raise AgorpInputError(
            f"bootstrap: AP from per-image OKS {ap:.6f} != COCOeval {images.cocoeval_ap:.6f}"
        )
    return ap


@dataclass(frozen=True)
class BootstrapResult:
    """AP difference (method - baseline) [AP points, 0-100] with its bootstrap percentiles."""

    method: str
    baseline: str
    bucket: str
    images: int
    sequences: int
    ignored: int
    method_ap: float
    baseline_ap: float
    difference: float
    low: float
    high: float
    share_ahead: float
    samples: int
    seed: int


def bootstrap_difference(
    method: ScoredImages,
    baseline: ScoredImages,
    *,
    samples: int,
    seed: int,
    names: tuple[str, str] = ("method", "baseline"),
    bucket: str = "",
) -> BootstrapResult:
    """Paired bootstrap of AP(method) - AP(baseline) over sequences (see the module docstring)."""
    if not np.array_equal(method.image_ids, baseline.image_ids):
        raise AgorpInputError("bootstrap: the two methods were scored on different images")
    if samples < 1:
        raise AgorpInputError(f"bootstrap: samples must be >= 1, got {samples}")
    sequences, members = np.unique(method.sequence_ids, return_inverse=True)
    rows_of = [np.flatnonzero(members == s) for s in range(len(sequences))]
    rng = np.random.default_rng(seed)
    diffs = np.empty(samples)
    for b in range(samples):
        draw = rng.integers(0, len(sequences), len(sequences))
        rows = np.concatenate([rows_of[s] for s in draw])
        diffs[b] = _ap(method, rows) - _ap(baseline, rows)
    ap_m, ap_b = check_against_cocoeval(method), check_against_cocoeval(baseline)
    low, high = np.percentile(diffs, [2.5, 97.5])
    return BootstrapResult(
        names[0], names[1], bucket, len(method.image_ids), len(sequences), method.ignored,
        100 * ap_m, 100 * ap_b, 100 * (ap_m - ap_b), 100 * low, 100 * high,
        float(np.mean(diffs > 0)), samples, seed,
    )  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="dataset directory (agorp datagen)")
    parser.add_argument("--split", default="test", help="split the predictions are of (default: test)")
    parser.add_argument(
        "--predictions", required=True, help="directory of NAME.json files (agorp eval's predictions/)"
    )
    parser.add_argument("--method", required=True, help="the method's file name without .json")
    parser.add_argument("--against", nargs="+", required=True, help="baselines' file names without .json")
    parser.add_argument("--bucket", default="severe", help="severity bucket, or all (default: severe)")
    parser.add_argument("--samples", type=int, default=1000, help="bootstrap replicates (default: 1000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the resampling (default: 0)")
    parser.add_argument("--json", help="also write the results to this file")
    args = parser.parse_args(argv)
    split = load_split(args.data, args.split)
    directory = Path(args.predictions)

    def scored(name: str) -> ScoredImages:
        return scored_images(
            split, read_predictions(directory / f"{name}.json", split.image_ids), args.bucket
        )

    mine = scored(args.method)
    results = []
    for name in args.against:
        r = bootstrap_difference(
            mine,
            scored(name),
            samples=args.samples,
            seed=args.seed,
            names=(args.method, name),
            bucket=args.bucket,
        )
        results.append(r)
        print(
            f"{r.method} - {r.baseline}, {r.bucket} ({r.images} images, {r.sequences} sequences, "
            f"{r.ignored} ignored): {r.method_ap:.1f} - {r.baseline_ap:.1f} = {r.difference:+.1f} AP points, "
            f"95 % interval [{r.low:+.1f}, {r.high:+.1f}], ahead in {100 * r.share_ahead:.1f} % of "
            f"{r.samples} replicates (seed {r.seed})"
        )
    if args.json:
        Path(args.json).write_text(json.dumps([asdict(r) for r in results], indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
