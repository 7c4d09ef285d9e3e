"""Person detection F1 at box IoU >= 0.5 (the paper's "F1 (Det.)").

One target person per image, so matching is per image: a prediction whose box overlaps the
ground-truth ``bbox`` (the amodal body box) with IoU >= the threshold is a true positive; a
prediction below it is a false positive *and* its person a false negative; an image without a
prediction is a false negative. Precision = TP / (TP + FP), recall = TP / (TP + FN),
F1 = 2 P R / (P + R).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

__all__ = ["DETECTION_IOU", "DetectionResult", "box_iou", "detection_f1"]

DETECTION_IOU = 0.5


@dataclass(frozen=True)
class DetectionResult:
    """Counts and rates (None when undefined: no prediction, or no ground truth)."""

    tp: int
    fp: int
    fn: int
    precision: float | None
    recall: float | None
    f1: float | None


def box_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boxes [x, y, w, h] [px] (0 when both are empty)."""
    ax0, ay0, aw, ah = (float(v) for v in a)
    bx0, by0, bw, bh = (float(v) for v in b)
    iw = max(0.0, min(ax0 + aw, bx0 + bw) - max(ax0, bx0))
    ih = max(0.0, min(ay0 + ah, by0 + bh) - max(ay0, by0))
    inter = iw * ih
    union = aw * ah + bw * bh - inter
    return inter / union if union > 0 else 0.0


def detection_f1(
    pairs: Iterable[tuple[np.ndarray, np.ndarray | None]], iou_threshold: float = DETECTION_IOU
) -> DetectionResult:
    """F1 over ``(gt_box (4,), predicted_box (4,) or None)`` per image."""
    tp = fp = fn = 0
    for gt_box, pred_box in pairs:
        if pred_box is None:
            fn += 1
        elif box_iou(gt_box, pred_box) >= iou_threshold:
            tp += 1
        else:
            fp += 1
            fn += 1
    precision = tp / (tp + fp) if tp + fp else None
    recall = tp / (tp + fn) if tp + fn else None
    if precision is None or recall is None:
        f1 = None
    else:
        f1 = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    return DetectionResult(tp, fp, fn, precision, recall, f1)
