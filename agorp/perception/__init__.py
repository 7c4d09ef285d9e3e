"""Perception sources for the closed loop; each yields `agorp.estimate.HumanEstimate`."""

from agorp.perception.ground_truth import GroundTruthSource, TrueHuman

__all__ = ["GroundTruthSource", "TrueHuman"]
