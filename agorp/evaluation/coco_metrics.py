"""COCO keypoint AP@[.5:.95], AP50, AP75 and mean OKS, computed by ``pycocotools`` unchanged.

OKS between a prediction d and a ground truth g (pycocotools ``computeOks``):
``OKS = mean over labelled joints (v > 0) of exp(-|d_i - g_i|^2 / (2 s^2 (2 sigma_i)^2))`` with
``s^2`` the ground truth ``area`` (our amodal mask area [px^2], so occlusion does not shrink the
tolerance) and sigma_i :data:`COCO_OKS_SIGMAS`. AP averages the 101-point interpolated precision
over the OKS thresholds .50:.05:.95 (area range "all", 20 detections per image); predictions are
ranked across images by their person ``score``.

Mean OKS is over the matched pairs: one target person per image, so each image with a
prediction gives one pair (its prediction and its ground truth); images without a prediction are
counted in ``num_images`` but not in the mean, and ground truth that COCO ignores
(``num_keypoints == 0``) is left out of it too.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from agorp.evaluation.predictions import PERSON_CATEGORY_ID, KeypointPrediction

__all__ = ["COCO_OKS_SIGMAS", "KeypointAP", "coco_keypoint_metrics", "object_keypoint_similarity"]

# pycocotools cocoeval.py Params.setKpParams, COCO order (DESIGN.md, "Reference figures").
COCO_OKS_SIGMAS = np.array(
    [0.026, 0.025, 0.025, 0.035, 0.035, 0.079, 0.079, 0.072, 0.072, 0.062, 0.062, 0.107, 0.107]
    + [0.087, 0.087, 0.089, 0.089]
)


@dataclass(frozen=True)
class KeypointAP:
    """COCO keypoint results on a set of images (AP values in [0, 1]; None when undefined).

    Attributes:
        ap: AP@[.50:.05:.95]; ap50, ap75: AP at OKS 0.50 and 0.75.
        oks_mean: mean OKS over matched pairs (None without any).
        num_images: images evaluated; num_predicted: those with a prediction.
        oks_per_image: image id -> OKS of its pair.
    """

    ap: float | None
    ap50: float | None
    ap75: float | None
    oks_mean: float | None
    num_images: int
    num_predicted: int
    oks_per_image: dict[int, float]


def object_keypoint_similarity(
    keypoints_2d: np.ndarray, gt_keypoints: np.ndarray, area: float, sigmas: np.ndarray = COCO_OKS_SIGMAS
) -> float:
    """OKS of (17, 2) predicted joints against (17, 3) ground truth [u, v, visibility] [px] with
    ``area`` [px^2]; the formula of the module docstring (needs at least one labelled joint)."""
    gt = np.asarray(gt_keypoints, dtype=np.float64)
    labelled = gt[:, 2] > 0
    if not labelled.any():
        raise ValueError("OKS needs at least one labelled joint (v > 0)")
    d2 = np.sum((np.asarray(keypoints_2d, dtype=np.float64) - gt[:, :2]) ** 2, axis=1)
    e = d2 / (2.0 * sigmas) ** 2 / (area + np.spacing(1)) / 2.0
    return float(np.mean(np.exp(-e[labelled])))


def _result_entries(predictions: Sequence[KeypointPrediction]) -> list[dict[str, Any]]:
    entries = []
    for p in predictions:
        kp = np.concatenate([p.keypoints_2d, p.keypoint_scores[:, None]], axis=1)
        entries.append(
            {
                "image_id": p.image_id,
                "category_id": PERSON_CATEGORY_ID,
                "keypoints": [float(v) for v in kp.reshape(-1)],
                "score": p.score,
            }
        )
    return entries


def coco_keypoint_metrics(
    coco_gt: Any, predictions: Sequence[KeypointPrediction], image_ids: Collection[int]
) -> KeypointAP:
    """COCOeval (iouType "keypoints") restricted to ``image_ids`` (``params.imgIds``).

    ``coco_gt`` is the split's ``pycocotools.coco.COCO``; predictions on other images are dropped
    (so one bucket is scored exactly, see :mod:`agorp.evaluation.buckets`). With no image, every
    value is None; with images but no prediction, AP is 0.
    """
    from pycocotools.cocoeval import COCOeval

    ids = sorted(int(i) for i in image_ids)
    wanted = set(ids)
    preds = [p for p in predictions if p.image_id in wanted]
    if not ids:
        return KeypointAP(None, None, None, None, 0, 0, {})
    if not preds:
        return KeypointAP(0.0, 0.0, 0.0, None, len(ids), 0, {})
    quiet = io.StringIO()
    with contextlib.redirect_stdout(quiet):
        coco_dt = coco_gt.loadRes(_result_entries(preds))
        evaluator = COCOeval(coco_gt, coco_dt, iouType="keypoints")
        evaluator.params.imgIds = ids
        evaluator.params.kpt_oks_sigmas = COCO_OKS_SIGMAS.copy()
        evaluator.evaluate()
        evaluator.accumulate()
        evaluator.summarize()
    stats = evaluator.stats

    def stat(i: int) -> float | None:
        return None if stats[i] < 0 else float(stats[i])

    oks: dict[int, float] = {}
    for image_id in ids:
        gts = evaluator._gts[image_id, PERSON_CATEGORY_ID]
        ious = evaluator.ious.get((image_id, PERSON_CATEGORY_ID))
        if len(gts) == 1 and not gts[0]["ignore"] and ious is not None and len(ious):
            oks[image_id] = float(np.asarray(ious)[0, 0])
    oks_mean = float(np.mean(list(oks.values()))) if oks else None
    return KeypointAP(stat(0), stat(1), stat(2), oks_mean, len(ids), len(preds), oks)
