"""Perception sources for the closed loop; each yields `agorp.estimate.HumanEstimate`.

`agorp.perception.source` holds the protocol and the shared delayed-delivery buffer;
`agorp.perception.registry` the sources by name (`ground_truth`, `emulated`, `agorp`).
"""

from agorp.perception.emulated import EmulatedSource
from agorp.perception.ground_truth import GroundTruthSource, TrueHuman
from agorp.perception.registry import SOURCES, SourceOptions, build_source
from agorp.perception.source import DelayedDelivery, PerceptionSource, SceneView

__all__ = [
    "SOURCES",
    "DelayedDelivery",
    "EmulatedSource",
    "GroundTruthSource",
    "PerceptionSource",
    "SceneView",
    "SourceOptions",
    "TrueHuman",
    "build_source",
]
