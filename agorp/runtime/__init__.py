"""Runtime perception: :class:`Perceiver` (RGB-D frames -> :class:`~agorp.estimate.HumanEstimate`
with the AGORP model), :class:`DetectionPerceiver` (2-D detections -> estimate with its temporal
half), and the camera calibration they share."""

from agorp.runtime.calibration import CameraCalibration
from agorp.runtime.perceiver import (
    DetectionPerceiver,
    FrameObservation,
    Perceiver,
    WindowResult,
    estimate_from_window,
)

__all__ = [
    "CameraCalibration",
    "DetectionPerceiver",
    "FrameObservation",
    "Perceiver",
    "WindowResult",
    "estimate_from_window",
]
