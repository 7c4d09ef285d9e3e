"""Open a dataset directory (written by ``agorp datagen``) for a training stage.

- ``full``: :class:`agorp.data.dataset.SequenceDataset` for the ``train`` and ``val`` splits, frames
  resized to the config's input size; pixel labels refer to that size.
- ``temporal``: :class:`agorp.data.dataset.KeypointSequenceDataset` (annotations only); pixel
  labels refer to the annotated images, whose size is ``width`` x ``height`` in ``dataset.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

from torch.utils.data import Dataset

from agorp.errors import AgorpInputError
from agorp.model.config import AgorpConfig

__all__ = ["open_datasets"]


def _image_size(root: Path) -> tuple[int, int]:
    path = root / "dataset.json"
    if not path.is_file():
        raise AgorpInputError(f"{path}: not found; is {root} a dataset written by agorp datagen?")
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise AgorpInputError(f"{path}: not readable JSON ({e})") from e
    if not isinstance(meta, dict):
        raise AgorpInputError(f"{path}: expected a JSON object")
    for key in ("width", "height"):
        value = meta.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
            raise AgorpInputError(f"{path}: field {key!r} is {value!r}, expected a positive integer [px]")
    return meta["height"], meta["width"]


def open_datasets(
    root: Path | str, stage: str, config: AgorpConfig, window_stride: int | None = None
) -> tuple[Dataset, Dataset, tuple[int, int]]:
    """(train, val, image_size) for ``stage``; ``image_size`` = (H, W) the pixel labels refer to.

    ``window_stride`` (frames between window starts) is passed to the dataset when given.
    """
    root = Path(root)
    annotated = _image_size(root)
    from agorp.data.dataset import KeypointSequenceDataset, SequenceDataset  # torch datasets, imported on use

    extra = {} if window_stride is None else {"stride": window_stride}
    if stage == "full":
        size = (config.image_height, config.image_width)
        sets = [
            SequenceDataset(root, split, image_size=size, sequence_length=config.sequence_length, **extra)
            for split in ("train", "val")
        ]
        return sets[0], sets[1], size
    if stage == "temporal":
        sets = [
            KeypointSequenceDataset(root, split, sequence_length=config.sequence_length, **extra)
            for split in ("train", "val")
        ]
        return sets[0], sets[1], annotated
    raise AgorpInputError(f"stage {stage!r}: must be 'full' or 'temporal'")
