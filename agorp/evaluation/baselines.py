"""Non-learned temporal baselines: fill a track's low-confidence joints from its own past frames.

A joint is *confident* in a frame when its detector confidence is >= the threshold (chosen on the
validation split, :mod:`agorp.evaluation.tuning`); its depth is confident when, in addition, the
measured depth is valid (> 0). Every filler is causal (frame t uses frames <= t only, as the robot
would run it) and leaves confident joints, scores, boxes and intention untouched, so rows differ
only in how the unconfident joints are filled:

- :class:`SingleFrame`: no filling (the detector alone).
- :class:`HoldLast`: the joint's last confident position.
- :class:`ConstantVelocity`: extrapolation from the joint's last two confident positions
  ``p1`` at ``t1`` and ``p2`` at ``t2``: ``p2 + (p2 - p1) (t - t2) / (t2 - t1)``; with only one, hold it.
- :class:`~agorp.evaluation.kalman.KalmanFiller` (its own module).

A joint never seen confidently keeps the detector's value. The same rules apply to the depth
channel (pixel and depth channels are filled independently).

:class:`FilledPredictor` makes any filler over any :class:`DetectionSource` a predictor of the
runner's protocol.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from agorp.errors import invalid_input
from agorp.evaluation.predictions import KeypointPrediction, read_predictions
from agorp.evaluation.tracks import TrackDetections, tracks_from_predictions
from robots.config_model import PositiveFraction, config_model

if TYPE_CHECKING:
    from agorp.evaluation.split import EvalSplit

__all__ = [
    "CachedSource",
    "ConstantVelocity",
    "DetectionSource",
    "FilledPredictor",
    "Filler",
    "HoldLast",
    "PredictionFileSource",
    "SingleFrame",
    "confident_masks",
]


def confident_masks(track: TrackDetections, threshold: float) -> tuple[np.ndarray, np.ndarray | None]:
    """(T, 17) confident pixel joints and (T, 17) confident depths (None without depth)."""
    confident = track.keypoint_scores >= threshold
    if track.depth_m is None:
        return confident, None
    return confident, confident & (track.depth_m > 0)


class Filler(Protocol):
    """Fills a track's low-confidence joints; ``name`` labels the results row."""

    name: str

    def fill(self, track: TrackDetections) -> TrackDetections: ...


class DetectionSource(Protocol):
    """Single-frame detections of a split, one track per sequence (sequence id -> track)."""

    name: str

    def detect(self, split: EvalSplit) -> dict[int, TrackDetections]: ...


def _hold_last(values: np.ndarray, confident: np.ndarray) -> np.ndarray:
    # values (T, 17, D), confident (T, 17) -> filled copy.
    out = values.copy()
    last = np.zeros(values.shape[1:])
    seen = np.zeros(values.shape[1], dtype=bool)
    for t in range(values.shape[0]):
        c = confident[t]
        last[c] = values[t, c]
        seen |= c
        fill = ~c & seen
        out[t, fill] = last[fill]
    return out


def _constant_velocity(values: np.ndarray, confident: np.ndarray, stamps_s: np.ndarray) -> np.ndarray:
    # values (T, 17, D), confident (T, 17), stamps_s (T,) -> filled copy.
    out = values.copy()
    j, d = values.shape[1:]
    p1, p2 = np.zeros((j, d)), np.zeros((j, d))
    t1, t2 = np.zeros(j), np.zeros(j)
    count = np.zeros(j, dtype=np.int64)
    for t in range(values.shape[0]):
        c = confident[t]
        p1[c], t1[c] = p2[c], t2[c]
        p2[c], t2[c] = values[t, c], stamps_s[t]
        count[c] += 1
        hold = ~c & (count == 1)
        out[t, hold] = p2[hold]
        extra = ~c & (count >= 2)
        if extra.any():
            rate = (p2[extra] - p1[extra]) / (t2[extra] - t1[extra])[:, None]
            out[t, extra] = p2[extra] + rate * (stamps_s[t] - t2[extra])[:, None]
    return out


@dataclass(frozen=True)
class SingleFrame:
    """The detector alone: no filling."""

    name: str = "single-frame"

    def fill(self, track: TrackDetections) -> TrackDetections:
        return track


@config_model(invalid_input)
class HoldLast:
    """Unconfident joints take their last confident position (and depth); ``threshold`` in (0, 1]."""

    threshold: PositiveFraction
    name: str = "hold-last"

    def fill(self, track: TrackDetections) -> TrackDetections:
        conf_px, conf_depth = confident_masks(track, self.threshold)
        keypoints = _hold_last(track.keypoints_2d, conf_px)
        depth = None
        if track.depth_m is not None:
            depth = _hold_last(track.depth_m[..., None], conf_depth)[..., 0]
        return track.with_keypoints(keypoints, depth)


@config_model(invalid_input)
class ConstantVelocity:
    """Unconfident joints extrapolated from their last two confident positions (and depths);
    ``threshold`` in (0, 1]."""

    threshold: PositiveFraction
    name: str = "constant-velocity"

    def fill(self, track: TrackDetections) -> TrackDetections:
        conf_px, conf_depth = confident_masks(track, self.threshold)
        keypoints = _constant_velocity(track.keypoints_2d, conf_px, track.stamps_s)
        depth = None
        if track.depth_m is not None:
            depth = _constant_velocity(track.depth_m[..., None], conf_depth, track.stamps_s)[..., 0]
        return track.with_keypoints(keypoints, depth)


class CachedSource:
    """A :class:`DetectionSource` that runs the wrapped one once per split and reuses its tracks
    (so a filler grid, or several baseline rows, run the detector once)."""

    def __init__(self, source: DetectionSource) -> None:
        self.source = source
        self.name = source.name
        self._tracks: dict[tuple[str, str], dict[int, TrackDetections]] = {}

    def detect(self, split: EvalSplit) -> dict[int, TrackDetections]:
        key = (str(split.annotation_file), split.name)
        if key not in self._tracks:
            self._tracks[key] = self.source.detect(split)
        return self._tracks[key]


class FilledPredictor:
    """A predictor: a :class:`DetectionSource`'s tracks through a :class:`Filler`."""

    def __init__(self, source: DetectionSource, filler: Filler, name: str | None = None) -> None:
        self.source = source
        self.filler = filler
        self.name = name or filler.name

    def predict(self, split: EvalSplit) -> list[KeypointPrediction]:
        out: list[KeypointPrediction] = []
        for track in self.source.detect(split).values():
            out.extend(self.filler.fill(track).to_predictions())
        return out


class PredictionFileSource:
    """Single-frame detections read from a predictions file (:mod:`agorp.evaluation.predictions`)
    for one split, grouped into one track per sequence."""

    def __init__(self, path: str, name: str = "detections") -> None:
        self.path = path
        self.name = name

    def detect(self, split: EvalSplit) -> dict[int, TrackDetections]:
        return tracks_from_predictions(split, read_predictions(self.path, split.image_ids))
