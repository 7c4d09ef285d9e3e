"""A track: one person's single-frame detections over consecutive frames, what the baselines fill.

A detector (the model's single-frame stage, or a predictions file) gives per frame the 2-D joint
peaks with their confidences and, for RGB-D, the depth measured at each peak. The temporal
baselines (:mod:`agorp.evaluation.baselines`, :mod:`agorp.evaluation.kalman`) replace the
low-confidence joints of a track and hand back a track; :meth:`TrackDetections.to_predictions`
turns it into :class:`~agorp.evaluation.predictions.KeypointPrediction` records, back-projecting
(u, v, depth) to the camera frame with the frame's K: ``X = (u - cx) Z / fx``, ``Y = (v - cy) Z / fy``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from agorp.estimate import NUM_INTENTIONS, NUM_KEYPOINTS
from agorp.evaluation.predictions import KeypointPrediction

if TYPE_CHECKING:
    from agorp.evaluation.split import EvalSplit

__all__ = ["TrackDetections", "back_project", "tracks_from_predictions"]


def back_project(keypoints_2d: np.ndarray, depth_m: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(17, 2) pixels [px] and (17,) depth [m] with K (3, 3) -> (17, 3) camera-frame points [m];
    NaN rows where the depth is not > 0 (invalid)."""
    z = np.asarray(depth_m, dtype=np.float64)
    u, v = keypoints_2d[:, 0], keypoints_2d[:, 1]
    x = (u - K[0, 2]) * z / K[0, 0]
    y = (v - K[1, 2]) * z / K[1, 1]
    out = np.stack([x, y, z], axis=1)
    out[~(z > 0)] = np.nan
    return out


def _float_array(name: str, value, shape: tuple[int, ...]) -> np.ndarray | None:
    if value is None:
        return None
    array = np.asarray(value, dtype=np.float64)
    if array.shape != shape:
        raise ValueError(f"TrackDetections.{name}: expected shape {shape}, got {array.shape}")
    return array


@dataclass(frozen=True)
class TrackDetections:
    """Single-frame detections of one track, T frames in time order (pixels in the original image).

    Built from outside data (a predictions file) with :meth:`checked`; the plain constructor,
    which the detection sources and the fillers use on arrays they made, checks nothing.

    Attributes:
        image_ids: (T,) COCO image ids.
        stamps_s: (T,) sensing times [s], strictly increasing.
        keypoints_2d: (T, 17, 2) joint positions [px].
        keypoint_scores: (T, 17) per-joint confidence in [0, 1].
        scores: (T,) person scores in [0, 1].
        depth_m: (T, 17) camera z at each joint [m], 0 = invalid; None without depth.
        K: (T, 3, 3) intrinsics [px] of each frame (needed with ``depth_m``).
        boxes: (T, 4) person boxes [x, y, w, h] [px], NaN rows for none; None for no boxes.
        intention_probs: (T, 12), NaN rows for none; None for no intention output.
        occlusion: (T, 17) occlusion probability at each joint (the model's occlusion map), or None.
    """

    image_ids: np.ndarray
    stamps_s: np.ndarray
    keypoints_2d: np.ndarray
    keypoint_scores: np.ndarray
    scores: np.ndarray
    depth_m: np.ndarray | None = None
    K: np.ndarray | None = None
    boxes: np.ndarray | None = None
    intention_probs: np.ndarray | None = None
    occlusion: np.ndarray | None = None

    @classmethod
    def checked(
        cls,
        image_ids,
        stamps_s,
        keypoints_2d,
        keypoint_scores,
        scores,
        depth_m=None,
        K=None,
        boxes=None,
        intention_probs=None,
        occlusion=None,
    ) -> TrackDetections:
        """The track of these arrays (any array-likes, as the attributes say): ``image_ids`` as
        int64, the others as float64, shapes checked against T = ``len(image_ids)``.

        Raises:
            ValueError: naming the array of the wrong shape, stamps that do not increase, depth
                without K.
        """
        t, k = len(image_ids), NUM_KEYPOINTS
        given = (
            ("stamps_s", stamps_s, (t,)),
            ("keypoints_2d", keypoints_2d, (t, k, 2)),
            ("keypoint_scores", keypoint_scores, (t, k)),
            ("scores", scores, (t,)),
            ("depth_m", depth_m, (t, k)),
            ("K", K, (t, 3, 3)),
            ("boxes", boxes, (t, 4)),
            ("intention_probs", intention_probs, (t, NUM_INTENTIONS)),
            ("occlusion", occlusion, (t, k)),
        )
        arrays = {name: _float_array(name, value, shape) for name, value, shape in given}
        if t > 1 and (np.diff(arrays["stamps_s"]) <= 0).any():
            raise ValueError("TrackDetections.stamps_s: must increase strictly")
        if arrays["depth_m"] is not None and arrays["K"] is None:
            raise ValueError("TrackDetections: depth_m needs K to back-project")
        return cls(np.asarray(image_ids, dtype=np.int64), **arrays)

    def __len__(self) -> int:
        return len(self.image_ids)

    def with_keypoints(self, keypoints_2d: np.ndarray, depth_m: np.ndarray | None) -> TrackDetections:
        """The same track with new joint positions (and depths); scores and boxes unchanged."""
        return dataclasses.replace(self, keypoints_2d=keypoints_2d, depth_m=depth_m)

    def to_predictions(self) -> list[KeypointPrediction]:
        """One :class:`KeypointPrediction` per frame."""
        out = []
        for t in range(len(self)):
            cam = None
            if self.depth_m is not None:
                cam = back_project(self.keypoints_2d[t], self.depth_m[t], self.K[t])
            box = None if self.boxes is None or np.isnan(self.boxes[t]).any() else self.boxes[t]
            probs = None
            if self.intention_probs is not None and not np.isnan(self.intention_probs[t]).any():
                probs = self.intention_probs[t]
            out.append(
                KeypointPrediction(
                    image_id=int(self.image_ids[t]),
                    keypoints_2d=self.keypoints_2d[t],
                    keypoint_scores=np.clip(self.keypoint_scores[t], 0.0, 1.0),
                    score=float(self.scores[t]),
                    keypoints_camera_m=cam,
                    box=box,
                    intention_probs=probs,
                )
            )
        return out


def tracks_from_predictions(
    split: EvalSplit, predictions: Iterable[KeypointPrediction]
) -> dict[int, TrackDetections]:
    """Group per-image predictions into one track per sequence of ``split`` (frame order; images
    without a prediction are skipped). Depth is the z of ``keypoints_camera_m`` (0 where NaN); a
    track has depth only if every one of its predictions has ``keypoints_camera_m``."""
    by_image = {p.image_id: p for p in predictions}
    tracks: dict[int, TrackDetections] = {}
    for seq, image_ids in split.sequences.items():
        preds = [by_image[i] for i in image_ids if i in by_image]
        if not preds:
            continue
        truths = [split.images[p.image_id] for p in preds]
        has_depth = all(p.keypoints_camera_m is not None for p in preds)
        depth = None
        if has_depth:
            depth = np.nan_to_num(np.stack([p.keypoints_camera_m[:, 2] for p in preds]), nan=0.0)
        nan_box = np.full(4, np.nan)
        nan_probs = np.full(NUM_INTENTIONS, np.nan)
        any_box = any(p.box is not None for p in preds)
        any_probs = any(p.intention_probs is not None for p in preds)
        tracks[seq] = TrackDetections.checked(
            image_ids=np.array([p.image_id for p in preds]),
            stamps_s=np.array([t.stamp_s for t in truths]),
            keypoints_2d=np.stack([p.keypoints_2d for p in preds]),
            keypoint_scores=np.stack([p.keypoint_scores for p in preds]),
            scores=np.array([p.score for p in preds]),
            depth_m=depth,
            K=np.stack([t.K for t in truths]),
            boxes=np.stack([nan_box if p.box is None else p.box for p in preds]) if any_box else None,
            intention_probs=(
                np.stack([nan_probs if p.intention_probs is None else p.intention_probs for p in preds])
                if any_probs
                else None
            ),
        )
    return tracks
