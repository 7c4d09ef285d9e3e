"""Choose the temporal baselines' parameters on the validation split.

Objective: mean OKS (:func:`~agorp.evaluation.coco_metrics.object_keypoint_similarity`, the
pycocotools formula) over the validation images with a prediction. It is continuous in the
filled joint positions, unlike AP, whose 10 thresholds make small validation sets noisy. The grid
(:class:`TuningGrid`) covers the confidence threshold of every filler and, for the Kalman filter,
its pixel process and measurement noise; the first best point in grid order wins. The Kalman depth
noise is not tuned (OKS is 2-D); it keeps :class:`~agorp.evaluation.kalman.KalmanConfig`'s values.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Annotated, Any

import numpy as np
from pydantic import BeforeValidator, Field

from agorp.errors import invalid_input
from agorp.evaluation.baselines import ConstantVelocity, DetectionSource, Filler, HoldLast
from agorp.evaluation.coco_metrics import object_keypoint_similarity
from agorp.evaluation.kalman import KalmanConfig, KalmanFiller
from agorp.evaluation.split import EvalSplit
from robots.config_model import NonNegativeFloat, PositiveFloat, PositiveFraction, as_tuple, config_model

__all__ = ["TunedFiller", "TuningGrid", "baseline_fillers", "mean_oks", "tune_baselines"]


def _values(entry: object) -> object:
    """The type of a non-empty tuple of ``entry`` values (a list is taken too)."""
    return Annotated[tuple[entry, ...], BeforeValidator(as_tuple), Field(min_length=1)]


_Thresholds = _values(PositiveFraction)
_AccelStds = _values(NonNegativeFloat)
_MeasStds = _values(PositiveFloat)


@config_model(invalid_input)
class TuningGrid:
    """Candidate values, at least one each: confidence thresholds (in (0, 1]), Kalman
    white-acceleration std [px/s^2] (>= 0) and measurement std at confidence 1 [px] (> 0)."""

    thresholds: _Thresholds = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95)
    accel_std_px: _AccelStds = (300.0, 1000.0, 3000.0)
    meas_std_px: _MeasStds = (1.0, 3.0, 10.0)


_DEFAULT_GRID = TuningGrid()


@dataclass(frozen=True)
class TunedFiller:
    """The chosen filler, its parameters, its validation mean OKS and every grid point's score."""

    filler: Filler
    params: dict[str, float]
    objective: float
    grid: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"params": self.params, "val_oks_mean": self.objective, "grid": self.grid}


def mean_oks(split: EvalSplit, predictions: Sequence) -> float:
    """Mean OKS of ``predictions`` over their images of ``split`` (0 without any)."""
    values = []
    for p in predictions:
        truth = split.images[p.image_id]
        if (truth.keypoints[:, 2] > 0).any():
            values.append(object_keypoint_similarity(p.keypoints_2d, truth.keypoints, truth.area))
    return float(np.mean(values)) if values else 0.0


def _search(
    split: EvalSplit,
    source: DetectionSource,
    candidates: list[tuple[dict[str, float], Filler]],
) -> TunedFiller:
    tracks = source.detect(split)
    best: tuple[float, dict[str, float], Filler] | None = None
    grid = []
    for params, filler in candidates:
        preds = [p for track in tracks.values() for p in filler.fill(track).to_predictions()]
        score = mean_oks(split, preds)
        grid.append({**params, "val_oks_mean": score})
        if best is None or score > best[0]:
            best = (score, params, filler)
    return TunedFiller(best[2], best[1], best[0], grid)


def baseline_fillers(threshold: float, kalman: KalmanConfig | None = None) -> list[Filler]:
    """Hold-last, constant-velocity and Kalman fillers at one threshold (untuned)."""
    kalman = dataclasses.replace(kalman or KalmanConfig(), threshold=threshold)
    return [HoldLast(threshold), ConstantVelocity(threshold), KalmanFiller(kalman)]


def tune_baselines(
    split: EvalSplit,
    source: DetectionSource,
    grid: TuningGrid = _DEFAULT_GRID,
    kalman_base: KalmanConfig | None = None,
) -> dict[str, TunedFiller]:
    """Filler name -> its best configuration on ``split`` (pass a cached source: it is asked for
    the split's tracks once per filler). ``kalman_base`` gives the untuned Kalman fields (depth
    noise, velocity prior; default :class:`KalmanConfig`)."""
    kalman_base = kalman_base or KalmanConfig()
    makers: dict[str, Callable[[float], Filler]] = {
        "hold-last": HoldLast,
        "constant-velocity": ConstantVelocity,
    }
    out = {}
    for name, make in makers.items():
        out[name] = _search(split, source, [({"threshold": t}, make(t)) for t in grid.thresholds])
    kalman_candidates = []
    for t, a, m in itertools.product(grid.thresholds, grid.accel_std_px, grid.meas_std_px):
        config = dataclasses.replace(kalman_base, threshold=t, accel_std_px=a, meas_std_px=m)
        kalman_candidates.append(
            ({"threshold": t, "accel_std_px": a, "meas_std_px": m}, KalmanFiller(config))
        )
    out["kalman-cv"] = _search(split, source, kalman_candidates)
    return out
