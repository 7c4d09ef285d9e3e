"""Training of the AGORP model: the loop, the LR schedule, the metrics log, and the emulated
single-frame detector that feeds the temporal stage. Checkpoint files are the model's
(``agorp.model.checkpoint``, re-exported here); the generators' states are ``rng_state``.

Modules: ``trainer`` (:func:`train`, :class:`TrainOptions`), ``schedule`` (Adam step decay at
50/80 and 70/80 of the epochs), ``metrics_log`` (JSON lines), ``emulated_detector`` (labels ->
plausible single-frame detections), ``datasets`` (opens a dataset directory for a stage).
"""

from agorp.model.checkpoint import Checkpoint, load_checkpoint, save_checkpoint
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
