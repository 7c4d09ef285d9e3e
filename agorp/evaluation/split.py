"""The ground truth of one dataset split, read from its COCO keypoint file and checked.

``DIR/annotations/person_keypoints_<split>.json`` (the dataset contract, ``agorp datagen``): one
annotated target person per image; the fields evaluation needs beyond COCO are ``severity``,
``head_box``, ``keypoints_camera_m``, ``intention`` on each annotation and ``sequence_id``,
``frame_index``, ``stamp_s``, ``K`` on each image. Anything missing or malformed raises
AgorpInputError naming the file, the image or annotation id and the field.
"""

from __future__ import annotations

import contextlib
import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agorp.errors import AgorpInputError
from agorp.estimate import NUM_INTENTIONS, NUM_KEYPOINTS
from agorp.evaluation.buckets import SEVERITY_BUCKETS

__all__ = ["EvalSplit", "ImageTruth", "annotation_path", "load_split", "split_from_coco_dict"]


@dataclass(frozen=True)
class ImageTruth:
    """Ground truth of one image and its target person (pixels in the original image).

    Attributes:
        image_id, width, height [px], sequence_id, frame_index, stamp_s [s].
        K: (3, 3) camera intrinsics [px]; T_world_camera: (4, 4) camera pose in the world (robot
            base) frame [m], None where the file has none.
        keypoints: (17, 3) COCO [u, v, visibility]; v = 2 visible, 1 occluded, 0 outside (u = v = 0).
        keypoints_camera_m: (17, 3) joints in the camera frame [m].
        bbox: (4,) amodal body box [x, y, w, h] [px]; area: amodal mask area [px^2].
        head_box: (4,) head segment box [x, y, w, h] [px] (PCKh).
        severity: one of :data:`SEVERITY_BUCKETS`; intention: class index 0..11.
        file_name: RGB image path relative to the dataset directory; depth_file: the depth PNG's
            (16-bit, millimetres, 0 = invalid); None in a keypoints-only dataset (no images).
    """

    image_id: int
    width: int
    height: int
    sequence_id: int
    frame_index: int
    stamp_s: float
    K: np.ndarray
    keypoints: np.ndarray
    keypoints_camera_m: np.ndarray
    bbox: np.ndarray
    area: float
    head_box: np.ndarray
    severity: str
    intention: int
    file_name: str | None = None
    depth_file: str | None = None
    T_world_camera: np.ndarray | None = None

    @property
    def visibility(self) -> np.ndarray:
        """(17,) COCO visibility flags as integers."""
        return self.keypoints[:, 2].astype(np.int64)


@dataclass(frozen=True)
class EvalSplit:
    """One split's ground truth.

    Attributes:
        name: split name (``test``, ``val``, ...).
        annotation_file: the COCO file read.
        root: dataset directory, or None for a bare annotation file.
        seed: the dataset's generator seed (``dataset.json``), or None when unknown.
        coco: the ``pycocotools`` COCO object of the file, unchanged.
        images: image id -> :class:`ImageTruth`, in increasing image id.
        sequences: sequence id -> its image ids in frame order.
    """

    name: str
    annotation_file: Path
    root: Path | None
    seed: int | None
    coco: Any
    images: dict[int, ImageTruth]
    sequences: dict[int, tuple[int, ...]]

    @property
    def image_ids(self) -> tuple[int, ...]:
        return tuple(self.images)


def annotation_path(root: str | Path, split: str) -> Path:
    """``root/annotations/person_keypoints_<split>.json``."""
    return Path(root) / "annotations" / f"person_keypoints_{split}.json"


def _field(record: dict, key: str, where: str, source: Path) -> Any:
    if key not in record:
        raise AgorpInputError(f"{source}: {where}: missing field {key!r}")
    return record[key]


def _matrix(value: Any, shape: tuple[int, ...], key: str, where: str, source: Path) -> np.ndarray:
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise AgorpInputError(f"{source}: {where}: field {key!r} is not numeric ({e})") from e
    if array.shape != shape:
        raise AgorpInputError(f"{source}: {where}: field {key!r} must have shape {shape}, got {array.shape}")
    if not np.isfinite(array).all():
        raise AgorpInputError(f"{source}: {where}: field {key!r} has non-finite values")
    return array


def _build_coco(data: dict) -> Any:
    from pycocotools.coco import COCO

    coco = COCO()
    coco.dataset = data
    with contextlib.redirect_stdout(io.StringIO()):
        coco.createIndex()
    return coco


def split_from_coco_dict(
    data: Any, source: Path, name: str, root: Path | None = None, seed: int | None = None
) -> EvalSplit:
    """Check a loaded COCO keypoint dict and build the :class:`EvalSplit` (``source`` names it in errors)."""
    if not isinstance(data, dict):
        raise AgorpInputError(f"{source}: expected a COCO JSON object, got {type(data).__name__}")
    for key in ("images", "annotations", "categories"):
        if not isinstance(data.get(key), list):
            raise AgorpInputError(f"{source}: missing or non-list field {key!r}")
    if not data["images"]:
        raise AgorpInputError(f"{source}: no images")
    raw_images: dict[int, dict] = {}
    for img in data["images"]:
        image_id = _field(img, "id", "an image", source)
        if image_id in raw_images:
            raise AgorpInputError(f"{source}: image id {image_id} appears twice")
        raw_images[image_id] = img
    by_image: dict[int, dict] = {}
    for ann in data["annotations"]:
        where = f"annotation {ann.get('id')}"
        image_id = _field(ann, "image_id", where, source)
        if image_id not in raw_images:
            raise AgorpInputError(f"{source}: {where}: image_id {image_id} is not in 'images'")
        if image_id in by_image:
            raise AgorpInputError(
                f"{source}: image {image_id} has more than one annotation (one target person per image)"
            )
        by_image[image_id] = ann
    images: dict[int, ImageTruth] = {}
    for image_id in sorted(raw_images):
        img = raw_images[image_id]
        if image_id not in by_image:
            raise AgorpInputError(
                f"{source}: image {image_id} has no annotation (one target person per image)"
            )
        ann = by_image[image_id]
        where = f"annotation {ann.get('id')} (image {image_id})"
        kp = _matrix(
            _field(ann, "keypoints", where, source), (3 * NUM_KEYPOINTS,), "keypoints", where, source
        )
        kp = kp.reshape(NUM_KEYPOINTS, 3)
        if not np.isin(kp[:, 2], (0, 1, 2)).all():
            raise AgorpInputError(f"{source}: {where}: keypoint visibility must be 0, 1 or 2")
        if int(_field(ann, "num_keypoints", where, source)) != int(np.count_nonzero(kp[:, 2] > 0)):
            raise AgorpInputError(f"{source}: {where}: num_keypoints disagrees with the visibility flags")
        severity = _field(ann, "severity", where, source)
        if severity not in SEVERITY_BUCKETS:
            raise AgorpInputError(f"{source}: {where}: severity {severity!r} not in {list(SEVERITY_BUCKETS)}")
        intention = _field(ann, "intention", where, source)
        if (
            isinstance(intention, bool)
            or not isinstance(intention, int)
            or not 0 <= intention < NUM_INTENTIONS
        ):
            raise AgorpInputError(f"{source}: {where}: intention must be an integer in [0, {NUM_INTENTIONS})")
        area = float(_field(ann, "area", where, source))
        if not area > 0:
            raise AgorpInputError(f"{source}: {where}: area must be > 0 (amodal mask area), got {area}")
        img_where = f"image {image_id}"
        images[image_id] = ImageTruth(
            image_id=int(image_id),
            width=int(_field(img, "width", img_where, source)),
            height=int(_field(img, "height", img_where, source)),
            sequence_id=int(_field(img, "sequence_id", img_where, source)),
            frame_index=int(_field(img, "frame_index", img_where, source)),
            stamp_s=float(_field(img, "stamp_s", img_where, source)),
            K=_matrix(_field(img, "K", img_where, source), (3, 3), "K", img_where, source),
            keypoints=kp,
            keypoints_camera_m=_matrix(
                _field(ann, "keypoints_camera_m", where, source),
                (NUM_KEYPOINTS, 3),
                "keypoints_camera_m",
                where,
                source,
            ),
            bbox=_matrix(_field(ann, "bbox", where, source), (4,), "bbox", where, source),
            area=area,
            head_box=_matrix(_field(ann, "head_box", where, source), (4,), "head_box", where, source),
            severity=severity,
            intention=intention,
            file_name=None if img.get("file_name") is None else str(img["file_name"]),
            depth_file=None if img.get("depth_file") is None else str(img["depth_file"]),
            T_world_camera=None
            if img.get("T_world_camera") is None
            else _matrix(img["T_world_camera"], (4, 4), "T_world_camera", img_where, source),
        )
    frames: dict[int, list[ImageTruth]] = {}
    for truth in images.values():
        frames.setdefault(truth.sequence_id, []).append(truth)
    sequences: dict[int, tuple[int, ...]] = {}
    for seq in sorted(frames):
        ordered = sorted(frames[seq], key=lambda t: t.frame_index)
        indices = [t.frame_index for t in ordered]
        if len(set(indices)) != len(indices):
            raise AgorpInputError(f"{source}: sequence {seq}: two images share a frame_index")
        stamps = np.array([t.stamp_s for t in ordered])
        if (np.diff(stamps) <= 0).any():
            raise AgorpInputError(f"{source}: sequence {seq}: stamp_s does not increase with frame_index")
        sequences[seq] = tuple(t.image_id for t in ordered)
    return EvalSplit(name, source, root, seed, _build_coco(data), images, sequences)


def load_split(root: str | Path, split: str) -> EvalSplit:
    """Read and check ``root``'s ``split`` annotations; the seed comes from ``root/dataset.json``."""
    root = Path(root)
    if not root.is_dir():
        raise AgorpInputError(f"{root}: dataset directory not found")
    meta_path = root / "dataset.json"
    seed = None
    if meta_path.is_file():
        try:
            meta = json.loads(meta_path.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise AgorpInputError(f"{meta_path}: cannot read dataset metadata ({e})") from e
        splits = meta.get("splits") if isinstance(meta, dict) else None
        if isinstance(splits, dict) and split not in splits:
            raise AgorpInputError(f"{meta_path}: split {split!r} not in 'splits' {sorted(splits)}")
        seed = meta.get("seed") if isinstance(meta, dict) else None
    else:
        raise AgorpInputError(f"{meta_path}: not found (is {root} a dataset written by `agorp datagen`?)")
    path = annotation_path(root, split)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError as e:
        raise AgorpInputError(f"{path}: annotation file for split {split!r} not found") from e
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise AgorpInputError(f"{path}: cannot read annotations ({e})") from e
    return split_from_coco_dict(data, path, split, root=root, seed=seed)
