"""Training of the AGORP model: the loop, checkpoints, the LR schedule, the metrics log, and the
emulated single-frame detector that feeds the temporal stage.

Modules: ``trainer`` (:func:`train`, :class:`TrainOptions`), ``checkpoint`` (save / validated
load), ``schedule`` (Adam step decay at 50/80 and 70/80 of the epochs), ``metrics_log`` (JSON
lines), ``emulated_detector`` (labels -> plausible single-frame detections), ``datasets`` (opens
a dataset directory for a stage).
"""

from agorp.training.checkpoint import Checkpoint, load_checkpoint, save_checkpoint
from agorp.training.emulated_detector import EmulatedDetector, EmulatedDetectorConfig
from agorp.training.schedule import make_scheduler, milestones
from agorp.training.trainer import TrainOptions, TrainResult, train

__all__ = [
    "Checkpoint",
    "EmulatedDetector",
    "EmulatedDetectorConfig",
    "TrainOptions",
    "TrainResult",
    "load_checkpoint",
    "make_scheduler",
    "milestones",
    "save_checkpoint",
    "train",
]
