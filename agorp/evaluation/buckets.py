"""Occlusion severity buckets of an evaluated split, from each annotation's ``severity`` field.

The buckets are DESIGN.md's (``agorp.datagen.severity``): by the fraction f of the 17 joints not
visible, unoccluded f = 0, light 0 < f <= 0.25, moderate 0.25 < f <= 0.5, severe f > 0.5.

Scoring one bucket restricts COCOeval's ``params.imgIds`` to the bucket's images. With one
annotated person per image this is exact: COCOeval matches predictions to ground truth only within
an image, and the bucket's images carry exactly the bucket's annotations, so the result equals
evaluating a COCO file that holds only those images. COCO's other way, marking out-of-bucket
ground truth ``num_keypoints = 0`` (ignored), is *not* equivalent here: a prediction on an image
whose ground truth is ignored is discarded only when its OKS reaches the threshold; a worse one
stays as an unmatched false positive and lowers the bucket's precision.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

from agorp.datagen.severity import SEVERITY_BUCKETS


class _Annotated(Protocol):
    severity: str


class _Split(Protocol):
    """What bucketing reads of a split (`agorp.evaluation.split.EvalSplit`): its images' truth."""

    @property
    def images(self) -> Mapping[int, _Annotated]: ...


__all__ = ["SEVERITY_BUCKETS", "bucket_image_ids"]


def bucket_image_ids(split: _Split) -> dict[str, tuple[int, ...]]:
    """Bucket name -> the split's image ids in it (every bucket, in severity order, possibly empty)."""
    out: dict[str, list[int]] = {name: [] for name in SEVERITY_BUCKETS}
    for image_id, truth in split.images.items():
        out[truth.severity].append(image_id)
    return {name: tuple(ids) for name, ids in out.items()}
