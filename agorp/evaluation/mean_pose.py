"""The constant-mean-pose predictor: what a model scores without looking at the image.

Every image gets the same skeleton: per joint, the mean over a reference split (train) of the
labelled (v >= 1) pixel positions and camera-frame positions, person score 1, joint scores 1,
and the reference split's intention frequencies as its intention distribution. A model that
does not beat this row has not learned to see.
"""

from __future__ import annotations

import numpy as np

from agorp.estimate import NUM_INTENTIONS, NUM_KEYPOINTS
from agorp.evaluation.predictions import KeypointPrediction
from agorp.evaluation.split import EvalSplit

__all__ = ["MeanPosePredictor"]


class MeanPosePredictor:
    """Predictor: the mean pose of ``reference`` for every image (see the module docstring)."""

    def __init__(self, reference: EvalSplit, name: str = "constant mean pose") -> None:
        self.name = name
        truths = list(reference.images.values())
        labelled = np.stack([t.keypoints[:, 2] >= 1 for t in truths])  # (N, 17)
        uv = np.stack([t.keypoints[:, :2] for t in truths])
        xyz = np.stack([t.keypoints_camera_m for t in truths])
        count = np.maximum(labelled.sum(axis=0), 1)[:, None]
        self.keypoints_2d = (uv * labelled[..., None]).sum(axis=0) / count  # (17, 2)
        self.keypoints_camera_m = xyz.mean(axis=0)  # (17, 3)
        freq = np.bincount([t.intention for t in truths], minlength=NUM_INTENTIONS).astype(float)
        self.intention_probs = freq / freq.sum()

    def predict(self, split: EvalSplit) -> list[KeypointPrediction]:
        return [
            KeypointPrediction(
                image_id=image_id,
                keypoints_2d=self.keypoints_2d,
                keypoint_scores=np.ones(NUM_KEYPOINTS),
                score=1.0,
                keypoints_camera_m=self.keypoints_camera_m,
                intention_probs=self.intention_probs,
            )
            for image_id in split.image_ids
        ]
