"""Evaluate one predictor over a split: every metric, overall and per occlusion severity bucket.

A predictor is anything with a ``name`` and ``predict(split) -> list[KeypointPrediction]`` (at
most one prediction per image; an image without one is a missed detection). The runner checks
the predictions' image ids against the split (AgorpInputError naming the method), then computes,
on the whole split and on each bucket's images (:mod:`agorp.evaluation.buckets`):

- COCO keypoint AP@[.5:.95], AP50, AP75, mean OKS (:mod:`~agorp.evaluation.coco_metrics`),
- PCKh@0.5 (:mod:`~agorp.evaluation.pckh`), detection F1 at IoU >= 0.5
  (:mod:`~agorp.evaluation.detection`; a prediction without a box gets one from its keypoints),
- per-joint 2-D [px] and 3-D [m] errors, visible / occluded (:mod:`~agorp.evaluation.joint_errors`),
  and the 3-D errors again over the joints whose true camera depth is within ``NEAR_RANGE_M``,
- intention accuracy and macro-F1 (:mod:`~agorp.evaluation.intention_metrics`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from agorp.errors import invalid_input
from agorp.estimate import NUM_INTENTIONS, NUM_KEYPOINTS
from agorp.evaluation.buckets import bucket_image_ids
from agorp.evaluation.coco_metrics import KeypointAP, coco_keypoint_metrics
from agorp.evaluation.detection import DETECTION_IOU, DetectionResult, detection_f1
from agorp.evaluation.intention_metrics import IntentionResult, intention_metrics
from agorp.evaluation.joint_errors import JointErrors, joint_errors
from agorp.evaluation.pckh import PCKH_ALPHA, PckhResult, pckh
from agorp.evaluation.predictions import BOX_MARGIN, KeypointPrediction, check_image_ids
from agorp.evaluation.split import EvalSplit
from robots.config_model import PositiveFraction, Probability, config_model

NEAR_RANGE_M = (1.0, 3.0)  # true camera depth of the joints in the "1-3 m" 3-D error [m]

__all__ = [
    "NEAR_RANGE_M",
    "EvalConfig",
    "MethodResult",
    "Predictor",
    "SubsetMetrics",
    "evaluate_predictions",
    "evaluate_predictor",
    "subset_metrics",
]


class Predictor(Protocol):
    """A method to evaluate: ``name`` labels its row."""

    name: str

    def predict(self, split: EvalSplit) -> list[KeypointPrediction]: ...


@config_model(invalid_input)
class EvalConfig:
    """Metric parameters.

    Attributes:
        pckh_alpha: PCKh threshold as a fraction of the head size (0.5), in (0, 1].
        detection_iou: box IoU for a true positive detection (0.5), in (0, 1].
        box_margin: margin of a box derived from keypoints, fraction of the joint extent per side,
            in [0, 1].
    """

    pckh_alpha: PositiveFraction = PCKH_ALPHA
    detection_iou: PositiveFraction = DETECTION_IOU
    box_margin: Probability = BOX_MARGIN


_DEFAULT_CONFIG = EvalConfig()


@dataclass(frozen=True)
class SubsetMetrics:
    """Every metric on one set of images (the split, or one bucket)."""

    keypoints: KeypointAP
    pckh: PckhResult
    detection: DetectionResult
    errors_px: JointErrors
    errors_m: JointErrors
    errors_m_near: JointErrors
    intention: IntentionResult

    def to_dict(self) -> dict[str, Any]:
        out = {
            "num_images": self.keypoints.num_images,
            "num_predicted": self.keypoints.num_predicted,
            "ap": self.keypoints.ap,
            "ap50": self.keypoints.ap50,
            "ap75": self.keypoints.ap75,
            "oks_mean": self.keypoints.oks_mean,
            "pckh": dataclasses.asdict(self.pckh),
            "detection": dataclasses.asdict(self.detection),
            "joint_error_px": dataclasses.asdict(self.errors_px),
            "joint_error_m": dataclasses.asdict(self.errors_m),
            "joint_error_m_1_3m": dataclasses.asdict(self.errors_m_near),
            "intention": {
                **dataclasses.asdict(self.intention),
                "per_class_f1": {str(k): v for k, v in self.intention.per_class_f1.items()},
            },
        }
        return _json_safe(out)


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


@dataclass(frozen=True)
class MethodResult:
    """One method's metrics: ``overall`` and per bucket name (severity order).

    Attributes:
        name: the row label; description: what the method is (for the report).
        predictions: what was evaluated; seconds: wall time of ``predict`` [s] (None if not timed).
        info: method-specific facts for the report (thresholds, checkpoint, ablation switches).
    """

    name: str
    overall: SubsetMetrics
    buckets: dict[str, SubsetMetrics]
    predictions: tuple[KeypointPrediction, ...] = ()
    description: str = ""
    seconds: float | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "description": self.description,
            "predict_seconds": self.seconds,
            "info": self.info,
            "overall": self.overall.to_dict(),
            "buckets": {k: v.to_dict() for k, v in self.buckets.items()},
        }


def subset_metrics(
    split: EvalSplit,
    by_image: dict[int, KeypointPrediction],
    image_ids: Collection[int],
    config: EvalConfig = _DEFAULT_CONFIG,
) -> SubsetMetrics:
    """Every metric on ``image_ids`` of ``split`` given the predictions by image id."""
    ids = sorted(image_ids)
    truths = [split.images[i] for i in ids]
    preds = [by_image.get(i) for i in ids]
    kp = coco_keypoint_metrics(split.coco, [p for p in preds if p is not None], ids)
    pck = pckh(
        (
            (t.keypoints, t.head_box, None if p is None else p.keypoints_2d)
            for t, p in zip(truths, preds, strict=True)
        ),
        config.pckh_alpha,
    )
    det = detection_f1(
        (
            (t.bbox, None if p is None else np.asarray(p.detection_box(t.width, t.height, config.box_margin)))
            for t, p in zip(truths, preds, strict=True)
        ),
        config.detection_iou,
    )
    pairs = [(t, p) for t, p in zip(truths, preds, strict=True) if p is not None]
    err_px = joint_errors((t.keypoints[:, :2], t.visibility, p.keypoints_2d) for t, p in pairs)
    nan3 = np.full((NUM_KEYPOINTS, 3), np.nan)
    err_m = joint_errors(
        (t.keypoints_camera_m, t.visibility, nan3 if p.keypoints_camera_m is None else p.keypoints_camera_m)
        for t, p in pairs
    )
    lo, hi = NEAR_RANGE_M
    err_m_near = joint_errors(  # joints whose true camera depth is 1-3 m (the cell's working range)
        (
            t.keypoints_camera_m,
            np.where(
                (t.keypoints_camera_m[:, 2] >= lo) & (t.keypoints_camera_m[:, 2] <= hi), t.visibility, 0
            ),
            nan3 if p.keypoints_camera_m is None else p.keypoints_camera_m,
        )
        for t, p in pairs
    )
    with_int = [(t, p) for t, p in pairs if p.intention_probs is not None]
    intent = intention_metrics(
        np.array([t.intention for t, _ in with_int], dtype=np.int64),
        np.array([p.intention_probs for _, p in with_int]).reshape(len(with_int), NUM_INTENTIONS),
    )
    return SubsetMetrics(kp, pck, det, err_px, err_m, err_m_near, intent)


def evaluate_predictions(
    split: EvalSplit,
    predictions: Sequence[KeypointPrediction],
    name: str = "predictions",
    config: EvalConfig = _DEFAULT_CONFIG,
    description: str = "",
    info: dict[str, Any] | None = None,
    seconds: float | None = None,
) -> MethodResult:
    """All metrics of ``predictions`` on ``split``, overall and per bucket.

    Raises AgorpInputError (naming ``name``) for an image id not in the split or seen twice.
    """
    preds = check_image_ids(predictions, split.image_ids, name)
    by_image = {p.image_id: p for p in preds}
    overall = subset_metrics(split, by_image, split.image_ids, config)
    buckets = {b: subset_metrics(split, by_image, ids, config) for b, ids in bucket_image_ids(split).items()}
    return MethodResult(name, overall, buckets, tuple(preds), description, seconds, dict(info or {}))


def evaluate_predictor(
    predictor: Predictor,
    split: EvalSplit,
    config: EvalConfig = _DEFAULT_CONFIG,
    description: str = "",
    info: dict[str, Any] | None = None,
) -> MethodResult:
    """Run ``predictor`` on ``split`` (timed) and evaluate its predictions."""
    start = time.perf_counter()
    preds = predictor.predict(split)
    seconds = time.perf_counter() - start
    return evaluate_predictions(split, preds, predictor.name, config, description, info, seconds)
