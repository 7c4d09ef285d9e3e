"""Per-joint position errors, split by the ground truth's COCO visibility.

2-D: Euclidean pixel distance in the original image between predicted and true joint, for
visible (v = 2) and occluded (v = 1) joints; v = 0 joints (outside the image) have no 2-D truth.
3-D: Euclidean distance [m] in the camera frame between ``keypoints_camera_m`` and the truth, for
the same two groups (keyed on the 2-D visibility of the joint); joints a method gives no 3-D value
for (NaN) are left out and counted as ``missing``. Only images with a prediction count.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from agorp.estimate import NUM_KEYPOINTS

__all__ = ["JointErrorStats", "JointErrors", "joint_errors"]


@dataclass(frozen=True)
class JointErrorStats:
    """Errors of one group of joints (unit: px for 2-D, m for 3-D; None where no joint counted).

    Attributes:
        mean, median: over every joint instance of the group.
        count: joint instances counted; missing: instances without a value (3-D only).
        per_joint_mean: (17,) mean per COCO joint, NaN where none; per_joint_count: (17,).
    """

    mean: float | None
    median: float | None
    count: int
    missing: int
    per_joint_mean: tuple[float, ...]
    per_joint_count: tuple[int, ...]


@dataclass(frozen=True)
class JointErrors:
    """Visible (v = 2) and occluded (v = 1) groups."""

    visible: JointErrorStats
    occluded: JointErrorStats


def _stats(errors: np.ndarray, mask: np.ndarray, present: np.ndarray) -> JointErrorStats:
    # errors, mask, present: (N, 17); mask selects the group, present marks finite values.
    use = mask & present
    values = errors[use]
    counts = use.sum(axis=0)
    sums = np.where(use, errors, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_joint = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return JointErrorStats(
        mean=float(values.mean()) if values.size else None,
        median=float(np.median(values)) if values.size else None,
        count=int(values.size),
        missing=int(np.count_nonzero(mask & ~present)),
        per_joint_mean=tuple(float(v) for v in per_joint),
        per_joint_count=tuple(int(c) for c in counts),
    )


def joint_errors(items: Iterable[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> JointErrors:
    """Errors over ``(truth (17, D), visibility (17,), predicted (17, D))`` per image, D = 2 [px] or
    3 [m]; NaN predicted rows are missing values."""
    truth, vis, pred = [], [], []
    for t, v, p in items:
        truth.append(np.asarray(t, dtype=np.float64))
        vis.append(np.asarray(v, dtype=np.int64))
        pred.append(np.asarray(p, dtype=np.float64))
    if not truth:
        empty = np.zeros((0, NUM_KEYPOINTS))
        truth_a, vis_a, pred_a = empty[..., None], empty.astype(np.int64), empty[..., None]
    else:
        truth_a, vis_a, pred_a = np.stack(truth), np.stack(vis), np.stack(pred)
    errors = np.linalg.norm(pred_a - truth_a, axis=-1)  # (N, 17)
    present = np.isfinite(errors)
    errors = np.where(present, errors, 0.0)
    return JointErrors(
        visible=_stats(errors, vis_a == 2, present), occluded=_stats(errors, vis_a == 1, present)
    )
