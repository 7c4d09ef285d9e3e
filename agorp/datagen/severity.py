"""Occlusion severity buckets (DESIGN.md; the AGORP paper's four conditions).

``f`` is the fraction of the 17 COCO joints that are not visible (COCO v != 2: occluded or outside
the image): unoccluded ``f = 0``, light ``0 < f <= 0.25``, moderate ``0.25 < f <= 0.5``, severe
``f > 0.5``. With 17 joints: light is 1-4 joints, moderate 5-8, severe 9-17.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SEVERITY_BOUNDS", "SEVERITY_BUCKETS", "occluded_fraction", "severity_bucket"]

SEVERITY_BUCKETS: tuple[str, ...] = ("unoccluded", "light", "moderate", "severe")
# (lower exclusive, upper inclusive) bounds of f per bucket; unoccluded is exactly f = 0.
SEVERITY_BOUNDS: dict[str, tuple[float, float]] = {
    "unoccluded": (-1.0, 0.0),
    "light": (0.0, 0.25),
    "moderate": (0.25, 0.5),
    "severe": (0.5, 1.0),
}


def occluded_fraction(visibility: np.ndarray) -> float:
    """Fraction of joints whose COCO visibility (17,) is not 2."""
    v = np.asarray(visibility)
    return float(np.count_nonzero(v != 2)) / float(v.size)


def severity_bucket(fraction: float) -> str:
    """The bucket name of an occluded fraction ``f`` in [0, 1]."""
    f = float(fraction)
    if not 0.0 <= f <= 1.0:
        raise ValueError(f"occluded fraction must be in [0, 1], got {f}")
    if f == 0.0:
        return "unoccluded"
    if f <= 0.25:
        return "light"
    if f <= 0.5:
        return "moderate"
    return "severe"
