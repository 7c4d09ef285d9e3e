"""Z_d of a perception, measured: the 3-D error of its visible joints on the people it detected.

The loop's reachable occupancy and SSM rows grow every joint by Z_d, the bound on its position
error (``PerceptionSource.position_uncertainty_m``). For the ``agorp`` source it is measured on a
split's predictions (``agorp eval``'s ``predictions/AGORP.json``): over the images whose predicted
box overlaps the true amodal box by IoU >= 0.5 (the person was detected; the loop only ever
receives detected people), the distance [m] between predicted and true camera-frame joint of each
visible joint (COCO v = 2) whose true depth is 1-3 m (the cell's working range). Z_d is the 75th
percentile, rounded up to the centimetre; the quarter above it are gross errors (the wrong person,
a joint on the background) that no Z_d covers without freezing the robot.

    python -m agorp.evaluation.position_uncertainty --data data/img_wide2 --split val \\
        --predictions eval/wide2_val/predictions/AGORP.json
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterable

import numpy as np

from agorp.errors import AgorpInputError
from agorp.evaluation.detection import DETECTION_IOU, box_iou
from agorp.evaluation.predictions import KeypointPrediction, read_predictions
from agorp.evaluation.runner import NEAR_RANGE_M
from agorp.evaluation.split import EvalSplit, load_split

__all__ = ["ZD_PERCENTILE", "detected_visible_joint_errors_m", "position_uncertainty_m"]

ZD_PERCENTILE = 75.0
REPORTED_PERCENTILES = (50.0, 75.0, 80.0, 90.0)


def detected_visible_joint_errors_m(
    split: EvalSplit,
    predictions: Iterable[KeypointPrediction],
    depth_range_m: tuple[float, float] = NEAR_RANGE_M,
) -> tuple[np.ndarray, int]:
    """3-D errors [m] of the visible joints at ``depth_range_m`` true depth over the images whose
    prediction detected the person, and the number of those images."""
    by_image = {p.image_id: p for p in predictions}
    lo, hi = depth_range_m
    errors, detected = [], 0
    for image_id, truth in split.images.items():
        p = by_image.get(image_id)
        if p is None or p.keypoints_camera_m is None:
            continue
        if box_iou(p.detection_box(truth.width, truth.height), truth.bbox) < DETECTION_IOU:
            continue  # the person was not detected
        detected += 1
        depth = truth.keypoints_camera_m[:, 2]
        use = (truth.keypoints[:, 2] == 2) & (depth >= lo) & (depth <= hi)
        e = np.linalg.norm(p.keypoints_camera_m[use] - truth.keypoints_camera_m[use], axis=1)
        errors.append(e[np.isfinite(e)])
    return (np.concatenate(errors) if errors else np.zeros(0)), detected


def position_uncertainty_m(errors_m: np.ndarray) -> float:
    """Z_d [m]: the :data:`ZD_PERCENTILE` percentile of ``errors_m``, rounded up to the centimetre."""
    if errors_m.size == 0:
        raise AgorpInputError("no visible joint of a detected person at 1-3 m: nothing to measure Z_d on")
    return math.ceil(round(100.0 * float(np.percentile(errors_m, ZD_PERCENTILE)), 6)) / 100.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="dataset directory (agorp datagen)")
    parser.add_argument("--split", default="val", help="split (default val: Z_d is a choice)")
    parser.add_argument("--predictions", required=True, help="agorp eval's predictions/AGORP.json")
    args = parser.parse_args(argv)
    try:
        split = load_split(args.data, args.split)
        errors, detected = detected_visible_joint_errors_m(split, read_predictions(args.predictions))
        z_d = position_uncertainty_m(errors)
    except AgorpInputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    percentiles = " / ".join(f"{100 * np.percentile(errors, q):.1f}" for q in REPORTED_PERCENTILES)
    print(
        f"{detected} of {len(split.images)} images detected (box IoU >= {DETECTION_IOU}); "
        f"{errors.size} visible joints at {NEAR_RANGE_M[0]:g}-{NEAR_RANGE_M[1]:g} m"
    )
    print(f"3-D error percentiles {' / '.join(f'{q:g}' for q in REPORTED_PERCENTILES)}: {percentiles} cm")
    print(f"Z_d = {z_d:.2f} m (the {ZD_PERCENTILE:g}th percentile, rounded up to the centimetre)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
