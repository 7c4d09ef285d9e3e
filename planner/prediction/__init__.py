"""Human motion prediction: worst-case reachable occupancy (safety) and intention (pre-emption)."""

from planner.prediction.errors import InvalidEstimate, InvalidOccupancyParameter, PredictionError
from planner.prediction.intention import (
    HAND_INTENTIONS,
    IntentionPrediction,
    IntentionPredictor,
    PredictionParameters,
)
from planner.prediction.occupancy import (
    OCCUPANCY_PARTS,
    OccupancyParameters,
    OccupancyPart,
    ReachableOccupancy,
)
from planner.prediction.swept_volumes import SweptVolumes

__all__ = [
    "HAND_INTENTIONS",
    "OCCUPANCY_PARTS",
    "IntentionPrediction",
    "IntentionPredictor",
    "InvalidEstimate",
    "InvalidOccupancyParameter",
    "OccupancyParameters",
    "OccupancyPart",
    "PredictionError",
    "PredictionParameters",
    "ReachableOccupancy",
    "SweptVolumes",
]
