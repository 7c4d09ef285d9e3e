"""Single-frame detections emulated from a split's labels (no image model runs).

The error model is the training one, :class:`agorp.training.emulated_detector.EmulatedDetector`
(its docstring lists every assumption: pixel noise on visible joints, low confidence and swapped,
clutter or displaced positions on occluded ones, surface depth). Evaluating on these detections
measures the temporal stage (OATT + TCN) and the temporal baselines on the same inputs, without
the image model; the report labels such rows as emulated.

Randomness: sequence ``s`` draws from ``numpy.random.default_rng([seed, s])``, so a sequence's
detections do not depend on which other sequences are evaluated or in what order. The person
score of a frame is the mean joint confidence.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from agorp.errors import AgorpInputError
from agorp.evaluation.tracks import TrackDetections

if TYPE_CHECKING:
    from agorp.evaluation.split import EvalSplit

__all__ = ["EmulatedDetectionSource"]


class EmulatedDetectionSource:
    """A detection source: the training emulator applied to each sequence's labels."""

    def __init__(self, seed: int = 0, config=None, name: str = "emulated") -> None:
        from agorp.training.emulated_detector import EmulatedDetector

        self.seed = int(seed)
        self.detector = EmulatedDetector(config)
        self.name = name

    def detect(self, split: EvalSplit) -> dict[int, TrackDetections]:
        import torch

        tracks = {}
        for seq, image_ids in split.sequences.items():
            truths = [split.images[i] for i in image_ids]
            sizes = {(t.height, t.width) for t in truths}
            if len(sizes) != 1:
                raise AgorpInputError(f"{split.annotation_file}: sequence {seq}: images of different sizes")
            (h, w) = sizes.pop()
            batch = {
                "keypoints_2d": torch.from_numpy(np.stack([t.keypoints[:, :2] for t in truths])),
                "visibility": torch.from_numpy(np.stack([t.visibility for t in truths])),
                "keypoints_camera_m": torch.from_numpy(np.stack([t.keypoints_camera_m for t in truths])),
                "K": torch.from_numpy(np.stack([t.K for t in truths])),
            }
            obs = self.detector(batch, (h, w), np.random.default_rng([self.seed, seq]))
            uv = obs.uv_norm.double().numpy() * np.array([w, h]) - 0.5
            confidence = obs.confidence.double().numpy().clip(0.0, 1.0)
            tracks[seq] = TrackDetections(
                image_ids=np.array(image_ids),
                stamps_s=np.array([t.stamp_s for t in truths]),
                keypoints_2d=uv,
                keypoint_scores=confidence,
                scores=confidence.mean(axis=1),
                depth_m=obs.depth_m.double().numpy(),
                K=np.stack([t.K for t in truths]),
                occlusion=obs.occlusion.double().numpy(),
            )
        return tracks
