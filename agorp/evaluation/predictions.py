"""The prediction record every evaluated method produces, and its COCO-results JSON file.

One :class:`KeypointPrediction` per annotated image (the datasets have one target person per
image). Pixel coordinates are in the dataset's *original* image, with pixel centres at integer
coordinates (the dataset's convention, ``u = fx X / Z + cx``).

File format: a JSON list that ``pycocotools.coco.COCO.loadRes`` accepts unchanged, one entry per
prediction::

    {"image_id": int, "category_id": 1,
     "keypoints": [x, y, s] * 17,        # pixels, s = per-joint score in [0, 1]
     "score": float,                     # person score (ranks detections for AP)
     "box_xywh": [x, y, w, h] | null,    # pixels; null: derived from the keypoints, see below
     "keypoints_camera_m": [[X, Y, Z]] * 17 | null,   # metres, camera frame (OpenCV); null entries
                                                      # ([null, null, null]) for unknown joints
     "intention_probs": [p] * 12 | null} # robots.human.motion.Intention order

The box is written as ``box_xywh``, not ``bbox``: ``loadRes`` takes any list whose first entry has
a ``bbox`` as box detections and would not treat it as keypoint results.

When a method gives no box, :func:`box_from_keypoints` derives one from the 17 predicted joints:
their extent grown by :data:`BOX_MARGIN` (10 %) of the extent's width and height on every side,
clipped to the image. Joints are inside the body, so the joint extent misses the top of the head,
the hands and the feet; 10 % per side is about the head-top-above-the-eyes and feet-below-the-
ankles distance of a standing adult (0.1-0.15 m of 1.6 m between nose and ankles).
"""

from __future__ import annotations

import json
import math
from collections.abc import Collection, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agorp.errors import AgorpInputError
from agorp.estimate import NUM_INTENTIONS, NUM_KEYPOINTS
from agorp.files import write_text_atomically

__all__ = [
    "BOX_MARGIN",
    "PERSON_CATEGORY_ID",
    "KeypointPrediction",
    "box_from_keypoints",
    "check_image_ids",
    "from_coco_result",
    "read_predictions",
    "to_coco_result",
    "write_predictions",
]

BOX_MARGIN = 0.1  # fraction of the joint extent added on each side of a derived box
PERSON_CATEGORY_ID = 1
_PROB_SUM_TOL = 1e-3


def _array(value: Any, shape: tuple[int, ...], name: str, allow_nan: bool = False) -> np.ndarray:
    array = np.array(value, dtype=np.float64, copy=True)
    if array.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {array.shape}")
    bad = ~np.isfinite(array) if not allow_nan else np.isinf(array)
    if bad.any():
        raise ValueError(f"{name}: non-finite value at index {tuple(int(i) for i in np.argwhere(bad)[0])}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True)
class KeypointPrediction:
    """One method's estimate of the target person in one image.

    Attributes:
        image_id: COCO image id.
        keypoints_2d: (17, 2) joint pixel coordinates (u, v) in the original image [px].
        keypoint_scores: (17,) per-joint confidence in [0, 1].
        score: person score in [0, 1]; ranks predictions across images for AP.
        keypoints_camera_m: (17, 3) joints in the camera frame (OpenCV: x right, y down, z forward)
            [m], NaN rows for joints without a 3-D estimate; None when the method has no 3-D output.
        box: person box [x, y, w, h] [px], or None (then :func:`box_from_keypoints`).
        intention_probs: (12,) intention class probabilities summing to 1, or None.
    """

    image_id: int
    keypoints_2d: np.ndarray
    keypoint_scores: np.ndarray
    score: float
    keypoints_camera_m: np.ndarray | None = None
    box: tuple[float, float, float, float] | None = None
    intention_probs: np.ndarray | None = None

    def __post_init__(self) -> None:
        if isinstance(self.image_id, bool) or not isinstance(self.image_id, int | np.integer):
            raise ValueError(f"image_id: expected an integer, got {self.image_id!r}")
        object.__setattr__(self, "image_id", int(self.image_id))
        object.__setattr__(
            self, "keypoints_2d", _array(self.keypoints_2d, (NUM_KEYPOINTS, 2), "keypoints_2d")
        )
        scores = _array(self.keypoint_scores, (NUM_KEYPOINTS,), "keypoint_scores")
        if (scores < 0).any() or (scores > 1).any():
            raise ValueError(
                f"keypoint_scores: must lie in [0, 1], got min {scores.min()} max {scores.max()}"
            )
        object.__setattr__(self, "keypoint_scores", scores)
        score = float(self.score)
        if not 0.0 <= score <= 1.0:
            raise ValueError(f"score: must lie in [0, 1], got {self.score!r}")
        object.__setattr__(self, "score", score)
        if self.keypoints_camera_m is not None:
            cam = _array(self.keypoints_camera_m, (NUM_KEYPOINTS, 3), "keypoints_camera_m", allow_nan=True)
            object.__setattr__(self, "keypoints_camera_m", cam)
        if self.box is not None:
            box = _array(self.box, (4,), "box")
            if box[2] < 0 or box[3] < 0:
                raise ValueError(f"box: width and height must be >= 0, got {box.tolist()}")
            object.__setattr__(self, "box", tuple(float(b) for b in box))
        if self.intention_probs is not None:
            probs = _array(self.intention_probs, (NUM_INTENTIONS,), "intention_probs")
            if (probs < 0).any() or abs(probs.sum() - 1.0) > _PROB_SUM_TOL:
                raise ValueError(f"intention_probs: must be >= 0 and sum to 1, got sum {probs.sum():.6f}")
            object.__setattr__(self, "intention_probs", probs)

    def detection_box(self, width: int, height: int, margin: float = BOX_MARGIN) -> tuple[float, ...]:
        """The box [x, y, w, h] [px]: :attr:`box`, or one derived from the keypoints."""
        if self.box is not None:
            return self.box
        return box_from_keypoints(self.keypoints_2d, width, height, margin)


def box_from_keypoints(
    keypoints_2d: np.ndarray, width: int, height: int, margin: float = BOX_MARGIN
) -> tuple[float, float, float, float]:
    """Box [x, y, w, h] [px] around (17, 2) joints, grown by ``margin`` x extent per side, clipped
    to the ``width`` x ``height`` image (pixel centres at integer coordinates, so the image spans
    [-0.5, W - 0.5] x [-0.5, H - 0.5])."""
    kp = np.asarray(keypoints_2d, dtype=np.float64)
    lo, hi = kp.min(axis=0), kp.max(axis=0)
    pad = margin * (hi - lo)
    lo = np.maximum(lo - pad, -0.5)
    hi = np.minimum(hi + pad, np.array([width - 0.5, height - 0.5]))
    size = np.maximum(hi - lo, 0.0)
    return float(lo[0]), float(lo[1]), float(size[0]), float(size[1])


def _nan_to_none(rows: np.ndarray) -> list:
    return [[None if math.isnan(v) else float(v) for v in row] for row in rows]


def to_coco_result(prediction: KeypointPrediction) -> dict[str, Any]:
    """The COCO results entry of one prediction (JSON-serialisable)."""
    kp = np.concatenate([prediction.keypoints_2d, prediction.keypoint_scores[:, None]], axis=1)
    cam = prediction.keypoints_camera_m
    probs = prediction.intention_probs
    return {
        "image_id": prediction.image_id,
        "category_id": PERSON_CATEGORY_ID,
        "keypoints": [float(v) for v in kp.reshape(-1)],
        "score": prediction.score,
        "box_xywh": None if prediction.box is None else list(prediction.box),
        "keypoints_camera_m": None if cam is None else _nan_to_none(cam),
        "intention_probs": None if probs is None else [float(p) for p in probs],
    }


def from_coco_result(entry: Any) -> KeypointPrediction:
    """Parse one results entry; raises ValueError naming the field that is wrong."""
    if not isinstance(entry, dict):
        raise ValueError(f"expected a JSON object, got {type(entry).__name__}")
    for key in ("image_id", "keypoints", "score"):
        if key not in entry:
            raise ValueError(f"missing field {key!r}")
    category = entry.get("category_id", PERSON_CATEGORY_ID)
    if category != PERSON_CATEGORY_ID:
        raise ValueError(f"category_id: expected {PERSON_CATEGORY_ID} (person), got {category!r}")
    kp = np.array(entry["keypoints"], dtype=np.float64)
    if kp.shape != (3 * NUM_KEYPOINTS,):
        raise ValueError(
            f"keypoints: expected {3 * NUM_KEYPOINTS} numbers [x, y, s] * 17, got shape {kp.shape}"
        )
    kp = kp.reshape(NUM_KEYPOINTS, 3)
    cam = entry.get("keypoints_camera_m")
    if cam is not None:
        try:
            cam = np.array([[np.nan if v is None else v for v in row] for row in cam], dtype=np.float64)
        except TypeError as e:
            raise ValueError(f"keypoints_camera_m: expected 17 rows of 3 numbers or nulls ({e})") from e
    if isinstance(entry["score"], bool) or not isinstance(entry["score"], int | float):
        raise ValueError(f"score: expected a number, got {entry['score']!r}")
    return KeypointPrediction(
        image_id=entry["image_id"],
        keypoints_2d=kp[:, :2],
        keypoint_scores=kp[:, 2],
        score=entry["score"],
        keypoints_camera_m=cam,
        box=entry.get("box_xywh"),
        intention_probs=entry.get("intention_probs"),
    )


def write_predictions(path: str | Path, predictions: Iterable[KeypointPrediction]) -> Path:
    """Write predictions as a COCO results JSON list; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    entries = [to_coco_result(p) for p in predictions]
    write_text_atomically(path, json.dumps(entries, allow_nan=False))
    return path


def check_image_ids(
    predictions: Iterable[KeypointPrediction], image_ids: Collection[int], source: str
) -> list[KeypointPrediction]:
    """The predictions as a list, after checking each image id is in ``image_ids`` and appears once.

    Raises AgorpInputError naming ``source`` (a file or method name) and the offending image id.
    Images without a prediction are allowed: they count as missed detections.
    """
    known = set(int(i) for i in image_ids)
    seen: set[int] = set()
    out = list(predictions)
    for p in out:
        if p.image_id not in known:
            raise AgorpInputError(
                f"{source}: image_id {p.image_id} is not an image of the evaluated annotation file "
                f"({len(known)} images); predictions and ground truth do not match"
            )
        if p.image_id in seen:
            raise AgorpInputError(
                f"{source}: image_id {p.image_id}: more than one prediction (one target person per image)"
            )
        seen.add(p.image_id)
    return out


def read_predictions(path: str | Path, image_ids: Collection[int] | None = None) -> list[KeypointPrediction]:
    """Read a predictions file written by :func:`write_predictions` (or any COCO keypoint results
    list with the optional extra fields). With ``image_ids``, also check them (:func:`check_image_ids`).

    Raises AgorpInputError naming the file, the entry and the reason.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError as e:
        raise AgorpInputError(f"{path}: predictions file not found") from e
    except (OSError, UnicodeDecodeError) as e:
        raise AgorpInputError(f"{path}: cannot read predictions file ({e})") from e
    except json.JSONDecodeError as e:
        raise AgorpInputError(f"{path}: not valid JSON ({e})") from e
    if not isinstance(data, list):
        raise AgorpInputError(
            f"{path}: expected a JSON list of COCO keypoint results, got {type(data).__name__}"
        )
    predictions = []
    for i, entry in enumerate(data):
        try:
            predictions.append(from_coco_result(entry))
        except (ValueError, TypeError) as e:
            image = entry.get("image_id") if isinstance(entry, dict) else None
            raise AgorpInputError(f"{path}: entry {i} (image_id {image}): {e}") from e
    if image_ids is not None:
        check_image_ids(predictions, image_ids, str(path))
    return predictions
