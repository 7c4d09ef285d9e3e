"""Readers of the synthetic AGORP dataset (``agorp datagen`` output) for torch training."""

from agorp.data.dataset import (
    KeypointSequenceDataset,
    SequenceDataset,
    SplitAnnotations,
    load_split,
    resize_keypoints_and_K,
)

__all__ = [
    "KeypointSequenceDataset",
    "SequenceDataset",
    "SplitAnnotations",
    "load_split",
    "resize_keypoints_and_K",
]
