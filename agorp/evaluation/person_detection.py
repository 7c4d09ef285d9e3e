"""Person-detection F1 of a detector over every person in each frame (the paper's detection metric).

Ground truth per image: the annotated target's amodal box and, where the frame has one, the
second person's (``images[].other_bbox``; it has no keypoint labels but is a person all the
same). Detections above the score threshold are matched greedily, best score first, to the
unmatched ground-truth box of highest IoU; a match needs IoU >= 0.5. Precision = TP / detections,
recall = TP / ground-truth boxes, F1 their harmonic mean. :func:`best_threshold` picks the
score threshold of highest F1 (on a split other than the one reported).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agorp.errors import AgorpInputError
from agorp.evaluation.detection import DETECTION_IOU, box_iou

__all__ = ["THRESHOLDS", "PersonDetectionResult", "best_threshold", "other_boxes", "person_detection_f1"]

THRESHOLDS = np.arange(0.05, 0.951, 0.05)  # the score thresholds :func:`best_threshold` sweeps


@dataclass(frozen=True)
class PersonDetectionResult:
    """Counts and rates at one threshold (``f1`` etc. are None when undefined)."""

    threshold: float
    true_positives: int
    false_positives: int
    false_negatives: int
    precision: float | None
    recall: float | None
    f1: float | None


def other_boxes(annotation_file: Path) -> dict[int, np.ndarray]:
    """Image id -> the second person's box (4,) [px], for the images that have one."""
    try:
        doc = json.loads(Path(annotation_file).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as e:
        raise AgorpInputError(f"{annotation_file}: cannot read ({e})") from e
    out = {}
    for img in doc.get("images", []):
        box = img.get("other_bbox")
        if box is not None:
            out[int(img["id"])] = np.asarray(box, dtype=np.float64)
    return out


def person_detection_f1(
    truth: dict[int, list[np.ndarray]],
    detections: dict[int, tuple[np.ndarray, np.ndarray]],
    threshold: float,
    iou: float = DETECTION_IOU,
) -> PersonDetectionResult:
    """F1 of ``detections`` (image id -> (boxes (M, 4), scores (M,))) against ``truth`` boxes."""
    tp = fp = fn = 0
    for image_id, gts in truth.items():
        boxes, scores = detections.get(image_id, (np.zeros((0, 4)), np.zeros(0)))
        order = np.argsort(-scores, kind="stable")
        taken = [False] * len(gts)
        for i in order:
            if scores[i] < threshold:
                continue
            ious = [(-1.0 if taken[g] else box_iou(gt, boxes[i])) for g, gt in enumerate(gts)]
            best = int(np.argmax(ious)) if ious else -1
            if best >= 0 and ious[best] >= iou:
                taken[best] = True
                tp += 1
            else:
                fp += 1
        fn += taken.count(False)
    precision = tp / (tp + fp) if tp + fp else None
    recall = tp / (tp + fn) if tp + fn else None
    f1 = 2 * precision * recall / (precision + recall) if precision and recall else None
    return PersonDetectionResult(float(threshold), tp, fp, fn, precision, recall, f1)


def best_threshold(
    truth: dict[int, list[np.ndarray]],
    detections: dict[int, tuple[np.ndarray, np.ndarray]],
    candidates: np.ndarray | None = None,
) -> PersonDetectionResult:
    """The candidate threshold (default :data:`THRESHOLDS`) of highest F1, and its result."""
    grid = THRESHOLDS if candidates is None else candidates
    results = [person_detection_f1(truth, detections, float(t)) for t in grid]
    return max(results, key=lambda r: -1.0 if r.f1 is None else r.f1)
