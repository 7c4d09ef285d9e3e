"""PCKh@alpha: the fraction of labelled joints within alpha x head size of the ground truth.

Head size (MPII's convention, as in its evaluation code): ``0.6 x`` the diagonal of the head box,
here the annotation's ``head_box`` [x, y, w, h] [px] (the renderer's box of the head segment).
A joint is correct when its pixel distance to the ground truth is at most ``alpha x head size``
(alpha = 0.5 for PCKh@0.5). Counted over every labelled joint (v = 1 occluded and v = 2 visible;
v = 0 joints are outside the image and have no 2-D truth). An image without a prediction counts
all its labelled joints as wrong; an image whose head box has zero diagonal is left out (counted
in ``excluded_images``).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

__all__ = ["HEAD_SIZE_FACTOR", "PCKH_ALPHA", "PckhResult", "head_size_px", "pckh"]

HEAD_SIZE_FACTOR = 0.6  # MPII: head segment length = 0.6 x head-rectangle diagonal
PCKH_ALPHA = 0.5


@dataclass(frozen=True)
class PckhResult:
    """PCKh over a set of images (fractions in [0, 1]; None where nothing was counted).

    Attributes:
        pckh: over all labelled joints; pckh_visible (v = 2), pckh_occluded (v = 1).
        num_joints, num_visible, num_occluded: joints counted.
        excluded_images: images left out for a degenerate head box.
    """

    pckh: float | None
    pckh_visible: float | None
    pckh_occluded: float | None
    num_joints: int
    num_visible: int
    num_occluded: int
    excluded_images: int


def head_size_px(head_box: np.ndarray) -> float:
    """``0.6 x`` the diagonal of the head box [x, y, w, h] [px]."""
    return HEAD_SIZE_FACTOR * float(np.hypot(head_box[2], head_box[3]))


def pckh(
    items: Iterable[tuple[np.ndarray, np.ndarray, np.ndarray | None]], alpha: float = PCKH_ALPHA
) -> PckhResult:
    """PCKh@alpha over ``(gt_keypoints (17, 3), head_box (4,), predicted (17, 2) or None)`` per image."""
    correct = {1: 0, 2: 0}
    total = {1: 0, 2: 0}
    excluded = 0
    for gt, head_box, pred in items:
        size = head_size_px(head_box)
        if not size > 0:
            excluded += 1
            continue
        vis = gt[:, 2].astype(np.int64)
        if pred is None:
            hit = np.zeros(len(gt), dtype=bool)
        else:
            hit = np.linalg.norm(np.asarray(pred) - gt[:, :2], axis=1) <= alpha * size
        for v in (1, 2):
            total[v] += int(np.count_nonzero(vis == v))
            correct[v] += int(np.count_nonzero(hit & (vis == v)))

    def frac(c: int, n: int) -> float | None:
        return c / n if n else None

    n_all = total[1] + total[2]
    return PckhResult(
        pckh=frac(correct[1] + correct[2], n_all),
        pckh_visible=frac(correct[2], total[2]),
        pckh_occluded=frac(correct[1], total[1]),
        num_joints=n_all,
        num_visible=total[2],
        num_occluded=total[1],
        excluded_images=excluded,
    )
