"""Torch readers of the synthetic dataset (docs/dataset-format.md): image windows and keypoint windows.

``SequenceDataset(root, split, image_size=None, sequence_length=8, stride=None)``: each item is one
window of ``T = sequence_length`` consecutive frames of one sequence (windows never cross
sequences; they start every ``stride`` frames, default ``T``, i.e. non-overlapping), as a dict of
tensors:

=====================  ==================  =================================================
key                    shape, dtype        content
=====================  ==================  =================================================
``rgb``                (T, 3, H, W) f32    colour in [0, 1]
``depth``              (T, 1, H, W) f32    depth [m], 0 = invalid
``occlusion_mask``     (T, 1, H, W) f32    1 where the target is present but hidden
``keypoints_2d``       (T, 17, 2) f32      (u, v) [px] in the (resized) image; (0, 0) if v = 0
``visibility``         (T, 17) i64         COCO v: 2 visible, 1 occluded, 0 outside the image
``keypoints_camera_m`` (T, 17, 3) f32      camera frame (OpenCV) [m]
``K``                  (T, 3, 3) f32       intrinsics of the (resized) image [px]
``T_world_camera``     (T, 4, 4) f32       camera pose in the world (robot base) frame [m]
``intention``          (T,) i64            ``robots.human.motion.Intention`` value
``image_id``           (T,) i64            COCO image id
``bbox``               (T, 4) f32          target's amodal box ``[x, y, w, h]`` [px], native size
``other_bbox``         (T, 4) f32          the second person's amodal box, NaN where none
=====================  ==================  =================================================

plus ``visible_mask`` (T, 1, H, W) f32 when ``include_visible_mask=True``.

Resizing to ``image_size = (H, W)``: RGB bilinearly (antialiased when shrinking), depth and masks
by nearest neighbour at pixel centres (``nearest-exact``), so invalid zeros are never blended
into valid depth. Pixel centres sit at integer coordinates, so keypoints map as
``u' = (u + 0.5) W / w - 0.5`` and ``K`` as ``K' = S K`` with the same affine ``S``.

``KeypointSequenceDataset(root, split, sequence_length=8, stride=None)`` reads only the annotation
JSON (works on ``--keypoints-only`` datasets too) and returns ``keypoints_2d``, ``visibility``,
``keypoints_camera_m``, ``K``, ``T_world_camera``, ``intention``, ``image_id``, ``bbox`` and
``other_bbox`` with the same shapes.

A missing or malformed ``dataset.json``, annotation file or image raises ``AgorpInputError``
naming the file, the field and the reason.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image, UnidentifiedImageError
from torch.utils.data import Dataset

from agorp.errors import AgorpInputError

__all__ = [
    "DATASET_FORMAT",
    "DATASET_VERSION",
    "NUM_INTENTIONS",
    "NUM_KEYPOINTS",
    "SPLITS",
    "KeypointSequenceDataset",
    "SequenceDataset",
    "SplitAnnotations",
    "load_split",
    "resize_keypoints_and_K",
]

DATASET_FORMAT = "agorp-synthetic-rgbd"
DATASET_VERSION = 1
SPLITS = ("train", "val", "test")
NUM_KEYPOINTS = 17
NUM_INTENTIONS = 12
_FILE_KEYS = ("file_name", "depth_file", "occlusion_file", "visible_file")


def _bad(path: Path, field: str, reason: str) -> AgorpInputError:
    return AgorpInputError(f"{path}: {field}: {reason}")


def _read_json(path: Path, what: str) -> object:
    if not path.is_file():
        raise _bad(path, "(file)", f"{what} not found")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise _bad(path, "(file)", f"not valid JSON: {e}") from e


def _number_array(path: Path, field: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise _bad(path, field, f"expected numbers of shape {shape}, got {str(value)[:60]}") from e
    if arr.shape != shape:
        raise _bad(path, field, f"expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise _bad(path, field, "contains non-finite values")
    return arr


def _int(path: Path, field: str, value: object, lo: int | None = None, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _bad(path, field, f"expected an integer, got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise _bad(path, field, f"must be in [{lo}, {hi}], got {value}")
    return value


def _pose(path: Path, where: str, value: object) -> np.ndarray:
    """An image's ``T_world_camera`` (4, 4): a rigid transform (orthonormal rotation, last row 0 0 0 1)."""
    T = _number_array(path, f"{where}.T_world_camera", value, (4, 4))
    R = T[:3, :3]
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]) or not np.allclose(R @ R.T, np.eye(3), atol=1e-5):
        raise _bad(path, f"{where}.T_world_camera", "not a rigid transform (rotation and translation)")
    return T


def _optional_box(path: Path, value: object) -> np.ndarray:
    """An image's ``other_bbox`` (absent in datasets written before it existed): (4,), NaN if none."""
    if value is None:
        return np.full(4, np.nan)
    return _number_array(path, "images[].other_bbox", value, (4,))


@dataclass(frozen=True, eq=False)
class SplitAnnotations:
    """One split's annotations, validated, as arrays ordered by (sequence, frame); N frames.

    Attributes:
        root: the dataset directory; split: its name; width, height: native image size [px].
        has_images: whether image files exist (False for ``--keypoints-only`` datasets).
        sequence_id, frame_index, image_id: (N,) int64.
        keypoints_2d: (N, 17, 2) float32 [px]; visibility: (N, 17) int64 COCO v.
        keypoints_camera_m: (N, 17, 3) float32 [m]; K: (N, 3, 3) float32 [px].
        T_world_camera: (N, 4, 4) float32 camera poses in the world (robot base) frame [m].
        intention: (N,) int64.
        bbox: (N, 4) float32 ``[x, y, w, h]`` [px] of the target's amodal mask.
        other_bbox: (N, 4) float32 the second person's amodal box, NaN where there is none.
        files: (N, 4) paths relative to ``root`` (rgb, depth, occlusion, visible), or None.
        sequence_starts: (S + 1,) row offsets of each sequence (rows ``starts[s] .. starts[s+1]``).
    """

    root: Path
    split: str
    width: int
    height: int
    has_images: bool
    sequence_id: np.ndarray
    frame_index: np.ndarray
    image_id: np.ndarray
    keypoints_2d: np.ndarray
    visibility: np.ndarray
    keypoints_camera_m: np.ndarray
    K: np.ndarray
    T_world_camera: np.ndarray
    intention: np.ndarray
    bbox: np.ndarray
    other_bbox: np.ndarray
    files: list[tuple[str, str, str, str]] | None
    sequence_starts: np.ndarray

    def windows(self, length: int, stride: int) -> np.ndarray:
        """(M,) first rows of every window of ``length`` frames inside one sequence, every ``stride``."""
        starts = []
        for s in range(len(self.sequence_starts) - 1):
            first, end = int(self.sequence_starts[s]), int(self.sequence_starts[s + 1])
            starts.extend(range(first, end - length + 1, stride))
        return np.asarray(starts, dtype=np.int64)


def load_split(root: Path | str, split: str) -> SplitAnnotations:
    """Read and validate ``root/dataset.json`` and ``root/annotations/person_keypoints_<split>.json``."""
    root = Path(root)
    meta_path = root / "dataset.json"
    if not root.is_dir():
        raise _bad(root, "(directory)", "dataset directory not found")
    meta = _read_json(meta_path, "dataset description")
    if not isinstance(meta, dict):
        raise _bad(meta_path, "(document)", "expected a JSON object")
    if meta.get("format") != DATASET_FORMAT:
        raise _bad(meta_path, "format", f"expected {DATASET_FORMAT!r}, got {meta.get('format')!r}")
    if meta.get("version") != DATASET_VERSION:
        raise _bad(
            meta_path, "version", f"this reader reads version {DATASET_VERSION}, got {meta.get('version')!r}"
        )
    if split not in SPLITS:
        raise AgorpInputError(f"split: must be one of {list(SPLITS)}, got {split!r}")
    splits = meta.get("splits")
    if not isinstance(splits, dict) or not isinstance(splits.get(split), list):
        raise _bad(meta_path, f"splits.{split}", "missing or not a list of sequence ids")
    width = _int(meta_path, "width", meta.get("width"), 1)
    height = _int(meta_path, "height", meta.get("height"), 1)
    generator = meta.get("generator") if isinstance(meta.get("generator"), dict) else {}
    has_images = bool(generator.get("images", True))
    expected_sequences = {_int(meta_path, f"splits.{split}[]", s, 0) for s in splits[split]}

    path = root / "annotations" / f"person_keypoints_{split}.json"
    doc = _read_json(path, "annotation file")
    if not isinstance(doc, dict):
        raise _bad(path, "(document)", "expected a COCO JSON object")
    for key in ("images", "annotations", "categories"):
        if not isinstance(doc.get(key), list):
            raise _bad(path, key, "missing or not a list")
    images: dict[int, dict] = {}
    for i, img in enumerate(doc["images"]):
        where = f"images[{i}]"
        if not isinstance(img, dict):
            raise _bad(path, where, "expected an object")
        image_id = _int(path, f"{where}.id", img.get("id"))
        if image_id in images:
            raise _bad(path, f"{where}.id", f"duplicate image id {image_id}")
        if img.get("width") != width or img.get("height") != height:
            raise _bad(path, f"{where}.width/height", f"expected {width}x{height} as in {meta_path.name}")
        _int(path, f"{where}.sequence_id", img.get("sequence_id"), 0)
        _int(path, f"{where}.frame_index", img.get("frame_index"), 0)
        _number_array(path, f"{where}.K", img.get("K"), (3, 3))
        _pose(path, where, img.get("T_world_camera"))
        if has_images:
            for key in _FILE_KEYS:
                if not isinstance(img.get(key), str) or not img[key]:
                    raise _bad(path, f"{where}.{key}", f"expected a file path, got {img.get(key)!r}")
        images[image_id] = img
    by_image: dict[int, dict] = {}
    for i, ann in enumerate(doc["annotations"]):
        where = f"annotations[{i}]"
        if not isinstance(ann, dict):
            raise _bad(path, where, "expected an object")
        image_id = _int(path, f"{where}.image_id", ann.get("image_id"))
        if image_id not in images:
            raise _bad(path, f"{where}.image_id", f"no image with id {image_id}")
        if image_id in by_image:
            raise _bad(path, f"{where}.image_id", f"image {image_id} has more than one annotation")
        kp = _number_array(path, f"{where}.keypoints", ann.get("keypoints"), (3 * NUM_KEYPOINTS,))
        v = kp[2::3]
        if not np.all(np.isin(v, (0, 1, 2))):
            raise _bad(path, f"{where}.keypoints", "visibility flags must be 0, 1 or 2")
        _number_array(path, f"{where}.keypoints_camera_m", ann.get("keypoints_camera_m"), (NUM_KEYPOINTS, 3))
        _int(path, f"{where}.intention", ann.get("intention"), 0, NUM_INTENTIONS - 1)
        by_image[image_id] = ann
    missing = sorted(set(images) - set(by_image))
    if missing:
        raise _bad(
            path, "annotations", f"{len(missing)} image(s) without an annotation, e.g. image {missing[0]}"
        )

    order = sorted(images, key=lambda i: (images[i]["sequence_id"], images[i]["frame_index"]))
    seq = np.array([images[i]["sequence_id"] for i in order], dtype=np.int64)
    frame = np.array([images[i]["frame_index"] for i in order], dtype=np.int64)
    found = set(seq.tolist())
    if found != expected_sequences:
        extra = sorted(found ^ expected_sequences)[:3]
        raise _bad(
            path,
            "images[].sequence_id",
            f"sequences differ from {meta_path.name} splits.{split} (e.g. {extra})",
        )
    starts = np.flatnonzero(np.r_[True, seq[1:] != seq[:-1], True]).astype(np.int64)
    if seq.size == 0:  # an empty split has no sequences (not one empty sequence)
        starts = np.zeros(1, dtype=np.int64)
    for s in range(len(starts) - 1):
        frames = frame[starts[s] : starts[s + 1]]
        if not np.array_equal(frames, np.arange(len(frames))):
            raise _bad(
                path, "images[].frame_index", f"sequence {seq[starts[s]]} is not frames 0..{len(frames) - 1}"
            )
    anns = [by_image[i] for i in order]
    kp = np.array([a["keypoints"] for a in anns], dtype=np.float64).reshape(-1, NUM_KEYPOINTS, 3)
    files = [tuple(images[i][k] for k in _FILE_KEYS) for i in order] if has_images else None
    return SplitAnnotations(
        root=root,
        split=split,
        width=width,
        height=height,
        has_images=has_images,
        sequence_id=seq,
        frame_index=frame,
        image_id=np.array(order, dtype=np.int64),
        keypoints_2d=kp[..., :2].astype(np.float32),
        visibility=kp[..., 2].astype(np.int64),
        keypoints_camera_m=np.array([a["keypoints_camera_m"] for a in anns], dtype=np.float32).reshape(
            -1, 17, 3
        ),
        K=np.array([images[i]["K"] for i in order], dtype=np.float32).reshape(-1, 3, 3),
        T_world_camera=np.array([images[i]["T_world_camera"] for i in order], dtype=np.float32).reshape(
            -1, 4, 4
        ),
        intention=np.array([a["intention"] for a in anns], dtype=np.int64),
        bbox=np.array([_number_array(path, "annotations[].bbox", a.get("bbox"), (4,)) for a in anns])
        .astype(np.float32)
        .reshape(-1, 4),
        other_bbox=np.array(
            [_optional_box(path, images[i].get("other_bbox")) for i in order], dtype=np.float32
        ).reshape(-1, 4),
        files=files,
        sequence_starts=starts,
    )


def resize_keypoints_and_K(
    keypoints_2d: np.ndarray, visibility: np.ndarray, K: np.ndarray, scale_xy: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """Keypoints (..., 17, 2) [px] and K (..., 3, 3) for an image scaled by ``(sx, sy) = (W'/W, H'/H)``.

    Pixel centres at integer coordinates: ``u' = (u + 0.5) sx - 0.5``; keypoints with v = 0 stay (0, 0).
    """
    sx, sy = float(scale_xy[0]), float(scale_xy[1])
    S = np.array([[sx, 0.0, 0.5 * sx - 0.5], [0.0, sy, 0.5 * sy - 0.5], [0.0, 0.0, 1.0]], dtype=np.float64)
    uv = np.asarray(keypoints_2d, dtype=np.float64)
    scaled = np.stack([(uv[..., 0] + 0.5) * sx - 0.5, (uv[..., 1] + 0.5) * sy - 0.5], axis=-1)
    scaled = np.where((np.asarray(visibility) > 0)[..., None], scaled, 0.0)
    return scaled.astype(np.float32), (S @ np.asarray(K, dtype=np.float64)).astype(np.float32)


def _check_lengths(sequence_length: int, stride: int | None) -> tuple[int, int]:
    if isinstance(sequence_length, bool) or not isinstance(sequence_length, int) or sequence_length < 1:
        raise AgorpInputError(f"sequence_length: must be an integer >= 1, got {sequence_length!r}")
    stride = sequence_length if stride is None else stride
    if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
        raise AgorpInputError(f"stride: must be an integer >= 1, got {stride!r}")
    return sequence_length, stride


def _windows(annotations: SplitAnnotations, length: int, stride: int) -> np.ndarray:
    windows = annotations.windows(length, stride)
    if windows.size == 0 and len(annotations.sequence_id):
        longest = int(np.diff(annotations.sequence_starts).max())
        raise AgorpInputError(
            f"sequence_length: {length} exceeds the longest sequence ({longest} frames) of split "
            f"{annotations.split!r} in {annotations.root}"
        )
    return windows


class KeypointSequenceDataset(Dataset):
    """Windows of keypoint annotations only (no images); see the module docstring.

    Args:
        root: dataset directory; split: ``"train"``, ``"val"`` or ``"test"``.
        sequence_length: frames per window (T); stride: first-frame spacing of windows (default T).
    """

    def __init__(
        self, root: Path | str, split: str, sequence_length: int = 8, stride: int | None = None
    ) -> None:
        self.sequence_length, self.stride = _check_lengths(sequence_length, stride)
        self.annotations = load_split(root, split)
        self._starts = _windows(self.annotations, self.sequence_length, self.stride)

    def __len__(self) -> int:
        return int(self._starts.size)

    def rows(self, index: int) -> np.ndarray:
        """(T,) annotation rows of window ``index``."""
        if not 0 <= index < len(self):
            raise IndexError(f"window {index} out of range [0, {len(self)})")
        return self._starts[index] + np.arange(self.sequence_length)

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        a, rows = self.annotations, self.rows(index)
        return {
            "keypoints_2d": torch.from_numpy(a.keypoints_2d[rows].copy()),
            "visibility": torch.from_numpy(a.visibility[rows].copy()),
            "keypoints_camera_m": torch.from_numpy(a.keypoints_camera_m[rows].copy()),
            "K": torch.from_numpy(a.K[rows].copy()),
            "T_world_camera": torch.from_numpy(a.T_world_camera[rows].copy()),
            "intention": torch.from_numpy(a.intention[rows].copy()),
            "image_id": torch.from_numpy(a.image_id[rows].copy()),
            "bbox": torch.from_numpy(a.bbox[rows].copy()),
            "other_bbox": torch.from_numpy(a.other_bbox[rows].copy()),
        }


class SequenceDataset(KeypointSequenceDataset):
    """Windows of RGB-D frames with their annotations; see the module docstring.

    Args:
        root: dataset directory; split: ``"train"``, ``"val"`` or ``"test"``.
        image_size: ``(H, W)`` [px] to resize to, or None for the native size.
        sequence_length: frames per window (T); stride: first-frame spacing of windows (default T).
        include_visible_mask: also return ``visible_mask`` (T, 1, H, W).
    """

    def __init__(
        self,
        root: Path | str,
        split: str,
        image_size: Sequence[int] | None = None,
        sequence_length: int = 8,
        stride: int | None = None,
        *,
        include_visible_mask: bool = False,
    ) -> None:
        super().__init__(root, split, sequence_length, stride)
        a = self.annotations
        if not a.has_images:
            raise AgorpInputError(
                f"{a.root / 'dataset.json'}: generator.images: false: this dataset was generated with "
                "--keypoints-only and has no images; use KeypointSequenceDataset"
            )
        if image_size is None:
            self.image_size = (a.height, a.width)
        else:
            size = tuple(image_size)
            if len(size) != 2 or not all(
                isinstance(s, int) and not isinstance(s, bool) and s > 0 for s in size
            ):
                raise AgorpInputError(
                    f"image_size: expected (H, W) positive integers or None, got {image_size!r}"
                )
            self.image_size = (int(size[0]), int(size[1]))
        self.include_visible_mask = bool(include_visible_mask)

    def _open(self, relative: str, mode: str, dtype: type) -> np.ndarray:
        a = self.annotations
        path = a.root / relative
        try:
            with Image.open(path) as image:
                if image.mode != mode:
                    raise _bad(path, "(image)", f"expected PNG mode {mode!r}, got {image.mode!r}")
                arr = np.asarray(image, dtype=dtype)
        except FileNotFoundError as e:
            raise _bad(path, "(file)", "image file not found") from e
        except (UnidentifiedImageError, OSError, SyntaxError) as e:
            raise _bad(path, "(image)", f"unreadable image: {e}") from e
        if arr.shape[:2] != (a.height, a.width):
            raise _bad(
                path, "(image)", f"expected {a.width}x{a.height} px, got {arr.shape[1]}x{arr.shape[0]}"
            )
        return arr

    def __getitem__(self, index: int) -> dict[str, torch.Tensor]:
        item = super().__getitem__(index)
        a, rows = self.annotations, self.rows(index)
        rgb, depth, occlusion, visible = [], [], [], []
        for row in rows:
            rgb_file, depth_file, occlusion_file, visible_file = a.files[row]
            rgb.append(self._open(rgb_file, "RGB", np.uint8))
            depth.append(self._open(depth_file, "I;16", np.uint16))
            occlusion.append(self._open(occlusion_file, "L", np.uint8))
            if self.include_visible_mask:
                visible.append(self._open(visible_file, "L", np.uint8))
        rgb_t = torch.from_numpy(np.stack(rgb)).permute(0, 3, 1, 2).float().div_(255.0)  # (T, 3, h, w)
        depth_t = torch.from_numpy(np.stack(depth).astype(np.float32) / 1000.0)[:, None]  # (T, 1, h, w) [m]
        occlusion_t = torch.from_numpy(np.stack(occlusion) > 127).float()[:, None]
        masks = {"occlusion_mask": occlusion_t}
        if self.include_visible_mask:
            masks["visible_mask"] = torch.from_numpy(np.stack(visible) > 127).float()[:, None]
        H, W = self.image_size
        if (H, W) != (a.height, a.width):
            shrink = H < a.height or W < a.width
            rgb_t = F.interpolate(rgb_t, size=(H, W), mode="bilinear", align_corners=False, antialias=shrink)
            rgb_t = rgb_t.clamp_(0.0, 1.0)
            depth_t = F.interpolate(depth_t, size=(H, W), mode="nearest-exact")
            masks = {k: F.interpolate(m, size=(H, W), mode="nearest-exact") for k, m in masks.items()}
            kp, K = resize_keypoints_and_K(
                a.keypoints_2d[rows], a.visibility[rows], a.K[rows], (W / a.width, H / a.height)
            )
            item["keypoints_2d"], item["K"] = torch.from_numpy(kp), torch.from_numpy(K)
        return {"rgb": rgb_t, "depth": depth_t, **masks, **item}
