"""The synthetic occluded RGB-D dataset generator behind ``agorp datagen`` (docs/dataset-format.md).

One concept per module: ``config`` (what a dataset contains), ``streams`` (per-sequence seeds),
``template`` (the reusable MuJoCo cell), ``appearance`` (lighting, colour and texture
randomisation), ``camera_pose`` and ``robot_motion`` (sampling), ``placement`` (floor-plan
geometry), ``scene`` (one sequence's scene with severity control), ``projection`` (pinhole
projection, exact capsule silhouettes), ``depth_sensor`` (the depth model), ``render`` (one frame),
``annotations`` (COCO records), ``splits``, ``writer`` (layout, resume, merge) and ``driver`` (worker
processes, progress, throughput).

Importing the package (or ``agorp.datagen.severity``) stays light: the generator and the driver,
which import MuJoCo and the cell, load on first use.
"""

import importlib

from agorp.datagen.config import GenerationConfig
from agorp.datagen.depth_sensor import DepthSensorModel
from agorp.datagen.severity import SEVERITY_BUCKETS, occluded_fraction, severity_bucket

__all__ = [
    "SEVERITY_BUCKETS",
    "DatagenReport",
    "DepthSensorModel",
    "FrameResult",
    "GenerationConfig",
    "SequenceGenerator",
    "default_workers",
    "generate_dataset",
    "occluded_fraction",
    "severity_bucket",
]

_LAZY = {
    "DatagenReport": "agorp.datagen.driver",
    "default_workers": "agorp.datagen.driver",
    "generate_dataset": "agorp.datagen.driver",
    "FrameResult": "agorp.datagen.sequence",
    "SequenceGenerator": "agorp.datagen.sequence",
}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'agorp.datagen' has no attribute {name!r}")
