"""Evaluation of AGORP and its baselines: COCO keypoint metrics by occlusion severity, and reports.

One concept per module: ``predictions`` (the record every method produces, and its COCO results
file), ``split`` (a split's checked ground truth), ``buckets`` (severity buckets), ``coco_metrics``
(pycocotools AP and OKS), ``pckh``, ``detection`` (F1 at IoU 0.5), ``joint_errors`` (2-D / 3-D,
visible / occluded), ``intention_metrics``, ``tracks`` (a track of single-frame detections),
``baselines`` (hold-last, constant-velocity), ``kalman`` (constant-velocity Kalman filter per
joint), ``tuning`` (baseline parameters chosen on the validation split), ``emulated_source``
(detections emulated from labels), ``model_predictor`` (a checkpoint as a method), ``runner``
(every metric of one method on a split) and ``report`` (``metrics.json`` and ``table.md``).
Torch is imported only by ``model_predictor`` and ``emulated_source``, inside their functions.
"""

from agorp.evaluation.baselines import (
    CachedSource,
    ConstantVelocity,
    DetectionSource,
    FilledPredictor,
    Filler,
    HoldLast,
    PredictionFileSource,
    SingleFrame,
)
from agorp.evaluation.kalman import ConstantVelocityKalman, KalmanConfig, KalmanFiller
from agorp.evaluation.predictions import KeypointPrediction, read_predictions, write_predictions
from agorp.evaluation.report import build_report, render_markdown, write_report
from agorp.evaluation.runner import (
    EvalConfig,
    MethodResult,
    Predictor,
    evaluate_predictions,
    evaluate_predictor,
)
from agorp.evaluation.split import EvalSplit, ImageTruth, load_split
from agorp.evaluation.tracks import TrackDetections, tracks_from_predictions
from agorp.evaluation.tuning import TuningGrid, tune_baselines

__all__ = [
    "CachedSource",
    "ConstantVelocity",
    "ConstantVelocityKalman",
    "DetectionSource",
    "EvalConfig",
    "EvalSplit",
    "FilledPredictor",
    "Filler",
    "HoldLast",
    "ImageTruth",
    "KalmanConfig",
    "KalmanFiller",
    "KeypointPrediction",
    "MethodResult",
    "PredictionFileSource",
    "Predictor",
    "SingleFrame",
    "TrackDetections",
    "TuningGrid",
    "build_report",
    "evaluate_predictions",
    "evaluate_predictor",
    "load_split",
    "read_predictions",
    "render_markdown",
    "tracks_from_predictions",
    "tune_baselines",
    "write_predictions",
    "write_report",
]
