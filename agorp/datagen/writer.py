"""The dataset directory: layout, resumable per-sequence writes, and the final merge.

Layout (docs/dataset-format.md): ``sequences/seq_<id:06d>/<frame:03d>_{rgb,depth,occlusion,visible}.png``,
``annotations/person_keypoints_<split>.json``, ``dataset.json``, plus two bookkeeping entries:
``datagen_state.json`` (the generation config, written first) and ``records/seq_<id:06d>.json``
(one sequence's COCO records, written last for that sequence).

A sequence is complete when its record exists (and, with images, its directory holds every
frame's four PNGs). Its images are written into ``seq_<id>.partial`` and renamed into place
before the record is written, so an interruption leaves either a complete sequence or one that
is regenerated from scratch. Re-running the same command skips complete sequences; the merge
reads the records in sequence order, so the annotation files are byte-identical to those of an
uninterrupted run (every sequence depends only on the seed and its id). A directory that holds
a dataset made with other options is refused with ``AgorpInputError``.
"""

from __future__ import annotations

import json
import shutil
from collections import Counter
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from PIL import Image

from agorp.datagen.annotations import split_document, write_json
from agorp.datagen.config import GENERATOR_NAME, GENERATOR_VERSION, GenerationConfig
from agorp.datagen.severity import SEVERITY_BUCKETS
from agorp.datagen.splits import SPLITS, assign_splits
from agorp.errors import AgorpInputError

__all__ = [
    "DATASET_FORMAT",
    "DATASET_VERSION",
    "FRAME_SUFFIXES",
    "STATE_FILE",
    "DatasetWriter",
    "save_png",
]

DATASET_FORMAT = "agorp-synthetic-rgbd"
DATASET_VERSION = 1
STATE_FILE = "datagen_state.json"
STATE_FORMAT = "agorp-datagen-state"
RECORDS_DIR = "records"
FRAME_SUFFIXES = ("rgb", "depth", "occlusion", "visible")
PNG_COMPRESS_LEVEL = 1  # fast zlib level: ~3x faster than the default 6, files ~15 % larger


def save_png(path: Path, array: np.ndarray) -> None:
    """Save (H, W, 3) uint8 RGB, (H, W) uint16 (16-bit grey) or (H, W) uint8 as PNG."""
    a = np.ascontiguousarray(array)
    if a.dtype == np.uint16:
        image = Image.fromarray(a) if a.ndim == 2 else None  # mode I;16: 16-bit grey PNG
    elif a.dtype == np.uint8 and a.ndim in (2, 3):
        image = Image.fromarray(a)
    else:
        image = None
    if image is None:
        raise ValueError(f"cannot save an array of dtype {a.dtype} and shape {a.shape} as PNG")
    image.save(path, format="PNG", compress_level=PNG_COMPRESS_LEVEL)


class DatasetWriter:
    """Writes one dataset directory for ``config`` (see the module docstring).

    Args:
        root: the dataset directory (``--out``); created if missing.
        config: what to generate.
    """

    def __init__(self, root: Path, config: GenerationConfig) -> None:
        self.root = Path(root)
        self.config = config
        self.with_images = not config.keypoints_only

    # --- paths -------------------------------------------------------------------------------
    @property
    def state_path(self) -> Path:
        """``datagen_state.json``."""
        return self.root / STATE_FILE

    def record_path(self, sequence_id: int) -> Path:
        """The sequence's record file."""
        return self.root / RECORDS_DIR / f"seq_{int(sequence_id):06d}.json"

    def sequence_dir(self, sequence_id: int) -> Path:
        """The sequence's image directory."""
        return self.root / "sequences" / f"seq_{int(sequence_id):06d}"

    def _partial_dir(self, sequence_id: int) -> Path:
        return self.root / "sequences" / f"seq_{int(sequence_id):06d}.partial"

    # --- start and resume --------------------------------------------------------------------
    def prepare(self) -> list[int]:
        """Check or create the directory and return the ids of the sequences still to generate.

        Raises ``AgorpInputError`` if ``root`` is a file, is a non-empty directory that is not a
        dataset of this generator, or holds a dataset generated with different options.
        """
        root = self.root
        if root.exists() and not root.is_dir():
            raise AgorpInputError(f"{root}: --out must be a directory, this is a file")
        wanted = self.config.to_json()
        if self.state_path.exists():
            self._check_state(wanted)
        elif root.exists() and any(root.iterdir()):
            raise AgorpInputError(
                f"{root}: not empty and holds no {STATE_FILE}: not a dataset of `agorp datagen`; "
                "choose a new or empty --out"
            )
        else:
            root.mkdir(parents=True, exist_ok=True)
            write_json(self.state_path, {"format": STATE_FORMAT, "config": wanted}, indent=2)
        (root / RECORDS_DIR).mkdir(exist_ok=True)
        if self.with_images:
            (root / "sequences").mkdir(exist_ok=True)
        return [s for s in range(self.config.num_sequences) if not self.is_complete(s)]

    def _check_state(self, wanted: Mapping[str, object]) -> None:
        path = self.state_path
        try:
            state = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise AgorpInputError(
                f"{path}: unreadable generation state ({e}); delete the directory to start over"
            ) from e
        if (
            not isinstance(state, dict)
            or state.get("format") != STATE_FORMAT
            or not isinstance(state.get("config"), dict)
        ):
            raise AgorpInputError(f"{path}: field 'format': not a generation state of `agorp datagen`")
        existing = state["config"]
        for key, value in wanted.items():
            if existing.get(key, GenerationConfig.field_default(key)) != value:
                raise AgorpInputError(
                    f"{path}: field '{key}' is {existing.get(key)!r} in the existing dataset but "
                    f"{value!r} was requested: this directory holds a different dataset; resume with the "
                    "same options or choose another --out"
                )

    def is_complete(self, sequence_id: int) -> bool:
        """Whether the sequence's record (and, with images, all its PNGs) exist."""
        if not self.record_path(sequence_id).is_file():
            return False
        if not self.with_images:
            return True
        directory = self.sequence_dir(sequence_id)
        return all(
            (directory / f"{k:03d}_{suffix}.png").is_file()
            for k in range(self.config.sequence_length)
            for suffix in FRAME_SUFFIXES
        )

    # --- one sequence ------------------------------------------------------------------------
    def begin_sequence(self, sequence_id: int) -> Path | None:
        """An empty directory for the sequence's images (None without images)."""
        self.record_path(sequence_id).unlink(missing_ok=True)
        if not self.with_images:
            return None
        partial = self._partial_dir(sequence_id)
        if partial.exists():
            shutil.rmtree(partial)
        partial.mkdir(parents=True)
        return partial

    def write_frame(
        self,
        directory: Path,
        frame_index: int,
        rgb: np.ndarray,
        depth_mm: np.ndarray,
        occlusion: np.ndarray,
        visible: np.ndarray,
    ) -> None:
        """Write one frame's four PNGs (masks as uint8 0/255) into ``directory``."""
        stem = f"{int(frame_index):03d}"
        save_png(directory / f"{stem}_rgb.png", rgb)
        save_png(directory / f"{stem}_depth.png", depth_mm)
        save_png(directory / f"{stem}_occlusion.png", np.where(occlusion, 255, 0).astype(np.uint8))
        save_png(directory / f"{stem}_visible.png", np.where(visible, 255, 0).astype(np.uint8))

    def commit_sequence(self, sequence_id: int, record: Mapping[str, object]) -> None:
        """Move the sequence's images into place, then write its record (which marks it complete)."""
        if self.with_images:
            final = self.sequence_dir(sequence_id)
            if final.exists():
                shutil.rmtree(final)
            self._partial_dir(sequence_id).replace(final)
        write_json(self.record_path(sequence_id), record)

    # --- the end -----------------------------------------------------------------------------
    def read_record(self, sequence_id: int) -> dict:
        """A sequence's record; ``AgorpInputError`` naming the file if it is missing or corrupt."""
        path = self.record_path(sequence_id)
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise AgorpInputError(
                f"{path}: unreadable sequence record ({e}); delete it and re-run to regenerate"
            ) from e
        if not isinstance(record, dict) or record.get("sequence_id") != sequence_id:
            raise AgorpInputError(f"{path}: field 'sequence_id': expected {sequence_id}")
        length = self.config.sequence_length
        for field in ("images", "annotations"):
            if not isinstance(record.get(field), list) or len(record[field]) != length:
                raise AgorpInputError(f"{path}: field '{field}': expected a list of {length} records")
        if not isinstance(record.get("meta"), dict) or "camera_family" not in record["meta"]:
            raise AgorpInputError(f"{path}: field 'meta': missing or without 'camera_family'")
        return record

    def finalize(self, generator_info: Mapping[str, object]) -> dict[str, object]:
        """Merge the records into the split annotation files and write ``dataset.json`` (last).

        Returns the ``dataset.json`` document.
        """
        config = self.config
        splits = assign_splits(config.seed, config.num_sequences, config.val_fraction, config.test_fraction)
        (self.root / "annotations").mkdir(exist_ok=True)
        info = {
            "description": "AGORP synthetic occluded RGB-D humans (MuJoCo)",
            "version": DATASET_VERSION,
            "generator": GENERATOR_NAME,
            "generator_version": GENERATOR_VERSION,
            "seed": config.seed,
        }
        severity: dict[str, dict[str, int]] = {}
        intentions: dict[str, dict[str, int]] = {}
        cameras: Counter = Counter()
        for split in SPLITS:
            images, annotations = [], []
            for sequence_id in splits[split]:
                record = self.read_record(sequence_id)
                images.extend(record["images"])
                annotations.extend(record["annotations"])
                cameras[record["meta"]["camera_family"]] += 1
            write_json(
                self.root / "annotations" / f"person_keypoints_{split}.json",
                split_document(split, images, annotations, info),
            )
            counts = Counter(a["severity"] for a in annotations)
            severity[split] = {b: int(counts.get(b, 0)) for b in SEVERITY_BUCKETS}
            names = Counter(a["intention_name"] for a in annotations)
            intentions[split] = {k: int(names[k]) for k in sorted(names)}
        document = {
            "format": DATASET_FORMAT,
            "version": DATASET_VERSION,
            "seed": config.seed,
            "width": config.width,
            "height": config.height,
            "sequence_length": config.sequence_length,
            "num_sequences": config.num_sequences,
            "num_frames": config.num_frames,
            "splits": splits,
            "generator": {
                **generator_info,
                "config": config.to_json(),
                "images": self.with_images,
                "severity_histogram": severity,
                "intention_histogram": intentions,
                "camera_families": {k: int(cameras[k]) for k in sorted(cameras)},
            },
        }
        write_json(self.root / "dataset.json", document, indent=2)
        return document
