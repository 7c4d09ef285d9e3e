"""COCO keypoint annotations of the synthetic dataset (the dataset contract, docs/dataset-format.md).

Builds one ``images[]`` and one ``annotations[]`` record per frame (the target person) and writes
the split files that ``pycocotools.coco.COCO`` loads unchanged. Coordinates: keypoints
``u = fx X / Z + cx`` with pixel centres at integer coordinates; boxes ``[x, y, w, h]`` in the same
frame, so a box around pixels ``c0..c1`` spans ``[c0 - 0.5, c1 + 0.5]``. Ids: image id = annotation
id = ``sequence_id * sequence_length + frame_index + 1``. Numbers are rounded (pixels to 1e-3,
metres to 1e-6, matrices to 1e-9) and written in a fixed key order, so equal data give equal bytes.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from agorp.datagen.severity import severity_bucket
from robots.human import COCO_KEYPOINTS
from robots.human.motion import Intention

__all__ = [
    "COCO_SKELETON",
    "PERSON_CATEGORY",
    "annotation_record",
    "frame_stem",
    "image_id",
    "image_record",
    "mask_box",
    "split_document",
    "write_json",
]

# The COCO person skeleton (1-based keypoint indices), as in the COCO 2017 annotations.
COCO_SKELETON: tuple[tuple[int, int], ...] = (
    (16, 14), (14, 12), (17, 15), (15, 13), (12, 13), (6, 12), (7, 13), (6, 7), (6, 8), (7, 9),
    (8, 10), (9, 11), (2, 3), (1, 2), (1, 3), (2, 4), (3, 5), (4, 6), (5, 7),
)  # fmt: skip
PERSON_CATEGORY: dict[str, object] = {
    "id": 1,
    "name": "person",
    "supercategory": "person",
    "keypoints": list(COCO_KEYPOINTS),
    "skeleton": [list(p) for p in COCO_SKELETON],
}
_PX = 3  # decimals of pixel coordinates
_M = 6  # decimals of metres
_MAT = 9  # decimals of K and T entries


def image_id(sequence_id: int, frame_index: int, sequence_length: int) -> int:
    """COCO image (and annotation) id of a frame: ``sequence_id * sequence_length + frame_index + 1``."""
    return int(sequence_id) * int(sequence_length) + int(frame_index) + 1


def frame_stem(sequence_id: int, frame_index: int) -> str:
    """``sequences/seq_<id:06d>/<frame:03d>`` (relative to the dataset root)."""
    return f"sequences/seq_{int(sequence_id):06d}/{int(frame_index):03d}"


def _round(values: np.ndarray, decimals: int) -> list:
    return np.round(np.asarray(values, dtype=float), decimals).tolist()


def mask_box(mask: np.ndarray) -> tuple[list[float], float]:
    """``([x, y, w, h], area)`` of a boolean mask (H, W) in the pixel-centre convention; zeros if empty."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return [0.0, 0.0, 0.0, 0.0], 0.0
    cols = np.flatnonzero(mask.any(axis=0))
    r0, r1, c0, c1 = int(rows[0]), int(rows[-1]), int(cols[0]), int(cols[-1])
    return [c0 - 0.5, r0 - 0.5, float(c1 - c0 + 1), float(r1 - r0 + 1)], float(np.count_nonzero(mask))


def image_record(
    *,
    sequence_id: int,
    frame_index: int,
    sequence_length: int,
    width: int,
    height: int,
    stamp_s: float,
    K: np.ndarray,
    T_world_camera: np.ndarray,
    with_files: bool,
    other_bbox: Sequence[float] | None = None,
) -> dict[str, object]:
    """One ``images[]`` entry; file names are None when the dataset has no images (keypoints-only).

    ``other_bbox``: ``[x, y, w, h]`` of the second person's amodal mask, or None when absent.
    """
    stem = frame_stem(sequence_id, frame_index)
    return {
        "id": image_id(sequence_id, frame_index, sequence_length),
        "file_name": f"{stem}_rgb.png" if with_files else None,
        "width": int(width),
        "height": int(height),
        "depth_file": f"{stem}_depth.png" if with_files else None,
        "occlusion_file": f"{stem}_occlusion.png" if with_files else None,
        "visible_file": f"{stem}_visible.png" if with_files else None,
        "sequence_id": int(sequence_id),
        "frame_index": int(frame_index),
        "stamp_s": round(float(stamp_s), _M),
        "K": _round(K, _MAT),
        "T_world_camera": _round(T_world_camera, _MAT),
        "other_bbox": None if other_bbox is None else [round(float(x), _M) for x in other_bbox],
    }


def annotation_record(
    *,
    sequence_id: int,
    frame_index: int,
    sequence_length: int,
    keypoints_px: np.ndarray,
    visibility: np.ndarray,
    keypoints_camera_m: np.ndarray,
    keypoints_world_m: np.ndarray,
    bbox: Sequence[float],
    area: float,
    head_box: Sequence[float],
    intention: int,
    track_id: int,
) -> dict[str, object]:
    """One ``annotations[]`` entry for the target (keypoints (17, 2) px, visibility (17,) COCO v)."""
    v = np.asarray(visibility, dtype=np.int64)
    uv = np.where((v > 0)[:, None], np.asarray(keypoints_px, dtype=float), 0.0)
    triplets = np.concatenate([np.round(uv, _PX), v[:, None].astype(float)], axis=1)
    flat = [int(x) if i % 3 == 2 else float(x) for i, x in enumerate(triplets.reshape(-1).tolist())]
    fraction = float(np.count_nonzero(v != 2)) / float(v.size)
    aid = image_id(sequence_id, frame_index, sequence_length)
    return {
        "id": aid,
        "image_id": aid,
        "category_id": 1,
        "iscrowd": 0,
        "keypoints": flat,
        "num_keypoints": int(np.count_nonzero(v > 0)),
        "bbox": _round(bbox, _PX),
        "area": round(float(area), 1),
        "keypoints_camera_m": _round(keypoints_camera_m, _M),
        "keypoints_world_m": _round(keypoints_world_m, _M),
        "occluded_fraction": fraction,
        "severity": severity_bucket(fraction),
        "intention": int(intention),
        "intention_name": Intention(int(intention)).name.lower(),
        "track_id": int(track_id),
        "head_box": _round(head_box, _PX),
    }


def split_document(
    split: str,
    images: Iterable[Mapping[str, object]],
    annotations: Iterable[Mapping[str, object]],
    info: Mapping,
) -> dict[str, object]:
    """A COCO keypoint document for one split."""
    return {
        "info": {**info, "split": split},
        "licenses": [],
        "images": list(images),
        "annotations": list(annotations),
        "categories": [PERSON_CATEGORY],
    }


def write_json(path: Path, document: object, *, indent: int | None = None) -> None:
    """Write ``document`` as JSON to ``path`` atomically (a temporary file renamed over it)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    separators = (",", ":") if indent is None else (",", ": ")
    text = json.dumps(document, indent=indent, separators=separators, allow_nan=False)
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text + "\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
