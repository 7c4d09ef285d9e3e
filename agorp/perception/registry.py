"""The perception sources the loop can run, registered in one place: name -> builder.

Every builder takes the same keyword arguments (:class:`SourceOptions`) and returns a
:class:`~agorp.perception.source.PerceptionSource`; each uses the options that apply to it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from agorp.perception.source import PerceptionSource

__all__ = ["SOURCES", "SourceOptions", "build_source"]


@dataclass(frozen=True)
class SourceOptions:
    """What a scenario says about its perception (see ``control.scenario.schema.PerceptionSpec``).

    Attributes:
        humans: the people's true motions (``TrueHuman``), in track-id order (ground truth only).
        rate_hz, latency_s: frame rate [Hz] and sense-to-delivery delay [s].
        seed: the run's seed.
        keypoint_noise_m: std per axis of visible joints [m] (None: the source's default).
        occluded_noise_m: emulated: std per axis of an occluded joint's guess [m].
        dropout_rate: probability a frame is lost (oracle sources).
        weights: agorp: the checkpoint (None: the shipped top-down weights).
        calibration: emulated: an error model fitted to the AGORP model (None: the defaults).
    """

    humans: tuple = ()
    rate_hz: float = 30.0
    latency_s: float = 0.1
    seed: int = 0
    keypoint_noise_m: float | None = None
    occluded_noise_m: float = 0.15
    dropout_rate: float = 0.0
    weights: Path | None = None
    calibration: Path | None = None


def _ground_truth(o: SourceOptions) -> PerceptionSource:
    from agorp.perception.ground_truth import GroundTruthSource

    return GroundTruthSource(
        list(o.humans),
        rate_hz=o.rate_hz,
        latency_s=o.latency_s,
        keypoint_noise_m=o.keypoint_noise_m or 0.0,
        dropout_rate=o.dropout_rate,
        seed=o.seed,
    )


def _emulated(o: SourceOptions) -> PerceptionSource:
    from agorp.perception.emulated import EmulatedSource
    from agorp.perception.emulated_calibration import load_calibration

    return EmulatedSource(
        calibration=None if o.calibration is None else load_calibration(o.calibration),
        rate_hz=o.rate_hz,
        latency_s=o.latency_s,
        keypoint_noise_m=0.02 if o.keypoint_noise_m is None else o.keypoint_noise_m,
        occluded_noise_m=o.occluded_noise_m,
        dropout_rate=o.dropout_rate,
        seed=o.seed,
    )


def _agorp(o: SourceOptions) -> PerceptionSource:
    from agorp.perception.agorp_source import AgorpSource
    from agorp.weights import CPU_TOPDOWN_WEIGHTS

    return AgorpSource(
        CPU_TOPDOWN_WEIGHTS if o.weights is None else o.weights,
        rate_hz=o.rate_hz,
        latency_s=o.latency_s,
        seed=o.seed,
    )


SOURCES: dict[str, Callable[[SourceOptions], PerceptionSource]] = {
    "ground_truth": _ground_truth,
    "emulated": _emulated,
    "agorp": _agorp,
}


def build_source(name: str, options: SourceOptions) -> PerceptionSource:
    """The source registered as ``name``, built from ``options``."""
    if name not in SOURCES:
        raise ValueError(f"perception source {name!r}: unknown; choose one of {sorted(SOURCES)}")
    return SOURCES[name](options)
