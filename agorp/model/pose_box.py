"""Person boxes refined by the crop network's pose: the top-down pipeline's second look at a box.

The detector sees the whole frame at 160x120 (width x height), so its amodal boxes are its weakest
output: on img16k's validation split 60 % of its false positives at the 0.4 threshold overlap a
person with IoU 0.3-0.5 (the right person, the wrong extent). The crop network sees each boxed
person at 96x128 and places all 17 joints, the hidden ones included. The extent of those joints,
widened by the body beyond them (:data:`BODY_BEYOND_JOINTS`: the top of the head above the eyes,
the feet below the ankles), is a second box (:func:`pose_boxes`); the refined box is the mean of
the two (:func:`refine_boxes`), so neither one's error is taken alone. The crop's joint
confidences are a second opinion on whether a person is there at all (:func:`rescore`), and two
detections of one person, whose refined boxes now overlap more than their detector boxes did, are
suppressed (:func:`suppress`). :func:`second_look` does all three.

Boxes are ``[x, y, w, h]`` in frame pixels, pixel centres at integer coordinates (as
:class:`~agorp.model.person_detector.Detections`); keypoints (M, 17, 2) ``[u, v]`` in the same
frame's pixels.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "BODY_BEYOND_JOINTS",
    "POSE_SCORE_WEIGHT",
    "POSE_WEIGHT",
    "REFINED_NMS_IOU",
    "body_beyond_joints",
    "pose_boxes",
    "refine_boxes",
    "rescore",
    "second_look",
    "suppress",
]

# How far the amodal body reaches past its outermost joints, as fractions of the joints' height
# (left, top, right, bottom): the medians of `body_beyond_joints` over the 9,489 training frames
# of img16k (seed 7) with every joint in view and the body's box inside the frame.
BODY_BEYOND_JOINTS = (0.040, 0.084, 0.042, 0.040)
POSE_WEIGHT = 0.5  # the pose box's share of the refined box (chosen on img16k's validation split)
# the exponent of the crop's mean joint confidence in a person's score, and the IoU above which the
# lower-scored of two refined boxes is dropped (both chosen on img16k's validation split at the
# detector's 0.4 threshold)
POSE_SCORE_WEIGHT = 0.5
REFINED_NMS_IOU = 0.4


def pose_boxes(
    keypoints_uv_px: np.ndarray,
    frame_wh: tuple[int, int],
    beyond: tuple[float, float, float, float] = BODY_BEYOND_JOINTS,
) -> np.ndarray:
    """(M, 4) boxes around each person's (M, 17, 2) joints [px], widened by ``beyond``, clipped
    to the frame of ``frame_wh`` = (width, height) [px]."""
    uv = np.asarray(keypoints_uv_px, dtype=np.float64).reshape(-1, 17, 2)
    lo, hi = uv.min(axis=1), uv.max(axis=1)  # (M, 2) each
    height = np.maximum(hi[:, 1] - lo[:, 1], 1.0)
    left, top, right, bottom = np.asarray(beyond, dtype=np.float64)[:, None] * height
    x0 = np.maximum(lo[:, 0] - left, -0.5)
    y0 = np.maximum(lo[:, 1] - top, -0.5)
    x1 = np.minimum(hi[:, 0] + right, frame_wh[0] - 0.5)
    y1 = np.minimum(hi[:, 1] + bottom, frame_wh[1] - 0.5)
    return np.stack([x0, y0, np.maximum(x1 - x0, 1.0), np.maximum(y1 - y0, 1.0)], axis=1)


def refine_boxes(
    boxes_xywh: np.ndarray,
    keypoints_uv_px: np.ndarray,
    frame_wh: tuple[int, int],
    pose_weight: float = POSE_WEIGHT,
) -> np.ndarray:
    """(M, 4) detector boxes moved ``pose_weight`` of the way to their crops' pose boxes (corners
    averaged; ``keypoints_uv_px`` (M, 17, 2) the crop network's joints in each box [px])."""
    boxes = np.asarray(boxes_xywh, dtype=np.float64).reshape(-1, 4)
    posed = pose_boxes(keypoints_uv_px, frame_wh)
    corners = [np.concatenate([b[:, :2], b[:, :2] + b[:, 2:]], axis=1) for b in (boxes, posed)]
    mixed = (1.0 - pose_weight) * corners[0] + pose_weight * corners[1]
    return np.concatenate([mixed[:, :2], mixed[:, 2:] - mixed[:, :2]], axis=1)


def rescore(
    scores: np.ndarray, joint_confidence: np.ndarray, weight: float = POSE_SCORE_WEIGHT
) -> np.ndarray:
    """(M,) person scores in [0, 1]: the detector's ``scores`` (M,) to the power 1 - ``weight``
    times the crops' mean (M, 17) ``joint_confidence`` to the power ``weight`` (a weighted
    geometric mean)."""
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    c = np.asarray(joint_confidence, dtype=np.float64).reshape(len(s), 17).mean(axis=1)
    return s ** (1.0 - weight) * c**weight


def suppress(boxes_xywh: np.ndarray, scores: np.ndarray, iou: float = REFINED_NMS_IOU) -> np.ndarray:
    """Indices of the (M, 4) boxes [px] kept by non-maximum suppression at ``iou``, by
    descending score (:func:`agorp.model.person_detector.nms_xywh`, in float64)."""
    import torch

    from agorp.model.person_detector import nms_xywh

    return nms_xywh(
        torch.from_numpy(np.asarray(boxes_xywh, dtype=np.float64).reshape(-1, 4)),
        torch.from_numpy(np.asarray(scores, dtype=np.float64).reshape(-1)),
        iou,
    ).numpy()


def second_look(
    boxes_xywh: np.ndarray,
    scores: np.ndarray,
    keypoints_uv_px: np.ndarray,
    joint_confidence: np.ndarray,
    frame_wh: tuple[int, int],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The detections of one frame after their crops' look: the kept rows (K,), their refined
    boxes (K, 4) [px] and rescored scores (K,), by descending score. ``keypoints_uv_px`` (M, 17, 2)
    [px] and ``joint_confidence`` (M, 17) are the crops' joints in each of the (M, 4) boxes."""
    refined = refine_boxes(boxes_xywh, keypoints_uv_px, frame_wh)
    rescored = rescore(scores, joint_confidence)
    kept = suppress(refined, rescored)
    return kept, refined[kept], rescored[kept]


def body_beyond_joints(
    keypoints: np.ndarray, boxes_xywh: np.ndarray, frame_wh: tuple[int, int]
) -> np.ndarray:
    """(4,) the median reach of the body past its outermost joints (left, top, right, bottom),
    in fractions of the joints' height, over the frames whose (N, 17, 3) COCO keypoints are all in
    view (v > 0) and whose amodal (N, 4) box lies inside the frame: how :data:`BODY_BEYOND_JOINTS`
    is measured (``python -m agorp.model.pose_box DATASET``)."""
    k = np.asarray(keypoints, dtype=np.float64).reshape(-1, 17, 3)
    b = np.asarray(boxes_xywh, dtype=np.float64).reshape(-1, 4)
    lo, hi = k[:, :, :2].min(axis=1), k[:, :, :2].max(axis=1)
    height = np.maximum(hi[:, 1] - lo[:, 1], 1.0)
    inside = (
        (k[:, :, 2] > 0).all(axis=1)
        & (b[:, 0] > 1.0)
        & (b[:, 1] > 1.0)
        & (b[:, 0] + b[:, 2] < frame_wh[0] - 2.0)
        & (b[:, 1] + b[:, 3] < frame_wh[1] - 2.0)
    )
    if not inside.any():
        raise ValueError("no frame with every joint in view and the body inside the frame")
    reach = np.stack(
        [lo[:, 0] - b[:, 0], lo[:, 1] - b[:, 1], b[:, 0] + b[:, 2] - hi[:, 0], b[:, 1] + b[:, 3] - hi[:, 1]],
        axis=1,
    )
    return np.median(reach[inside] / height[inside, None], axis=0)


def main(argv: list[str] | None = None) -> int:
    """Print :func:`body_beyond_joints` over a dataset's training split."""
    import argparse
    import sys

    from agorp.errors import AgorpInputError
    from agorp.evaluation.split import load_split

    parser = argparse.ArgumentParser(description="measure BODY_BEYOND_JOINTS on a dataset's train split")
    parser.add_argument("dataset", help="a directory written by agorp datagen")
    args = parser.parse_args(argv)
    try:
        images = list(load_split(args.dataset, "train").images.values())
        if not images:
            raise AgorpInputError(f"{args.dataset}: its train split has no images")
        frame_wh = (images[0].width, images[0].height)
        keypoints = np.stack([t.keypoints for t in images])
        reach = body_beyond_joints(keypoints, np.stack([t.bbox for t in images]), frame_wh)
    except (AgorpInputError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print("left, top, right, bottom reach / joints' height:", ", ".join(f"{r:.3f}" for r in reach))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
