"""Perception sources for the closed loop; each yields `agorp.estimate.HumanEstimate`."""

from agorp.perception.emulated import EmulatedSource
from agorp.perception.ground_truth import GroundTruthSource, TrueHuman

__all__ = ["EmulatedSource", "GroundTruthSource", "TrueHuman"]
