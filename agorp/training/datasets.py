"""Open a dataset directory (written by ``agorp datagen``) for a training stage.

- ``full``: :class:`agorp.data.dataset.SequenceDataset` for the ``train`` and ``val`` splits, frames
  resized to the config's input size; pixel labels refer to that size.
- ``temporal``: :class:`agorp.data.dataset.KeypointSequenceDataset` (annotations only); pixel
  labels refer to the annotated images, whose size is ``width`` x ``height`` in ``dataset.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

from torch.utils.data import ConcatDataset, Dataset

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
    root: Path | str | list[Path | str],
    stage: str,
    config: AgorpConfig,
    window_stride: int | None = None,
) -> tuple[Dataset, Dataset, tuple[int, int]]:
    """(train, val, image_size) for ``stage``; ``image_size`` = (H, W) the pixel labels refer to.

    ``root`` may be several dataset directories of one image size: their splits are concatenated
    in the order given. ``window_stride`` (frames between window starts) is passed to the dataset
    when given.
    """
    if isinstance(root, list | tuple):
        if not root:
            raise AgorpInputError("--data: no dataset directory given")
        opened = [open_datasets(r, stage, config, window_stride) for r in root]
        sizes = {o[2] for o in opened}
        if len(sizes) != 1:
            raise AgorpInputError(f"--data: the datasets' image sizes differ ({sorted(sizes)}); use one size")
        if len(opened) == 1:
            return opened[0]
        return ConcatDataset([o[0] for o in opened]), ConcatDataset([o[1] for o in opened]), opened[0][2]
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
    if stage in ("crop", "detector"):  # single native-size frames; the stage crops them
        sets = [
            SequenceDataset(root, split, image_size=None, sequence_length=1, stride=1)
            for split in ("train", "val")
        ]
        return sets[0], sets[1], annotated
    if stage == "temporal":
        sets = [
            KeypointSequenceDataset(root, split, sequence_length=config.sequence_length, **extra)
            for split in ("train", "val")
        ]
        return sets[0], sets[1], annotated
    raise AgorpInputError(f"stage {stage!r}: must be 'full', 'crop' or 'temporal'")
