"""A detector's stored single-frame outputs as the temporal stage's inputs (instead of the emulator).

The temporal half (OATT + TCN) was first trained on emulated detections. To fit it to the
detector it runs on in the loop, ``agorp train --stage temporal --detections FILE`` reads that
detector's per-frame outputs from a file written by :func:`dump_detections` (``python -m
agorp.training.file_detections``): for every frame of the dataset's train and val splits, the
top-down model's joint peaks [px], confidences, occlusion probabilities and measured depths at
the peaks, from the crop of the person it detected (as ``agorp eval`` and the loop run it:
``agorp.evaluation.model_predictor.TopDownDetectionSource``). :class:`FileDetections` has the
emulator's call signature, so the trainer uses either; a window's frames are looked up by image id.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch

from agorp.errors import AgorpInputError
from agorp.model.oatt import JointObservations

__all__ = ["FileDetections", "dump_detections"]

_KEYS = ("image_id", "uv_px", "confidence", "occlusion", "depth_m")


class FileDetections:
    """Per-image observations from an ``.npz`` written by :func:`dump_detections`."""

    def __init__(self, path: Path | str) -> None:
        path = Path(path)
        try:
            with np.load(path) as data:
                arrays = {k: data[k] for k in _KEYS}
        except (OSError, KeyError, ValueError) as e:
            raise AgorpInputError(f"{path}: not a detections file written by dump_detections ({e})") from e
        self.path = path
        self._row = {int(i): r for r, i in enumerate(arrays["image_id"])}
        self._uv = arrays["uv_px"].astype(np.float64)
        self._conf = arrays["confidence"].astype(np.float32)
        self._occ = arrays["occlusion"].astype(np.float32)
        self._depth = arrays["depth_m"].astype(np.float32)

    def __call__(
        self, batch: Mapping[str, torch.Tensor], image_size: tuple[int, int], rng: np.random.Generator
    ) -> JointObservations:
        """Observations (batch's leading shape, normalised coordinates) of ``batch["image_id"]``."""
        ids = batch["image_id"].cpu().numpy()
        try:
            rows = np.vectorize(self._row.__getitem__)(ids)
        except KeyError as e:
            raise AgorpInputError(f"{self.path}: no detections of image {e.args[0]}") from e
        h, w = image_size
        uv = (self._uv[rows] + 0.5) / np.array([w, h], dtype=np.float64)
        return JointObservations(
            torch.from_numpy(uv.astype(np.float32)),
            torch.from_numpy(self._conf[rows]),
            torch.from_numpy(self._occ[rows]),
            torch.from_numpy(self._depth[rows]),
        )


def dump_detections(
    checkpoint: Path | str, data: Path | str, out: Path | str, splits=("train", "val")
) -> int:
    """Run the top-down ``checkpoint`` on every frame of ``splits`` of ``data``; returns frames written."""
    from agorp.evaluation.model_predictor import TopDownDetectionSource
    from agorp.evaluation.split import load_split
    from agorp.model.inference import load_model

    source = TopDownDetectionSource(load_model(checkpoint))
    parts: dict[str, list[np.ndarray]] = {k: [] for k in _KEYS}
    for name in splits:
        for track in source.detect(load_split(data, name)).values():
            parts["image_id"].append(track.image_ids)
            parts["uv_px"].append(track.keypoints_2d)
            parts["confidence"].append(track.keypoint_scores)
            parts["occlusion"].append(track.occlusion)
            parts["depth_m"].append(track.depth_m)
    arrays = {k: np.concatenate(v) for k, v in parts.items()}
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, **arrays)
    return len(arrays["image_id"])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Store a top-down checkpoint's detections of a dataset's frames.")
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--out", required=True, help=".npz file to write")
    p.add_argument("--splits", nargs="+", default=["train", "val"])
    p.add_argument("--threads", type=int, default=None)
    args = p.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    try:
        n = dump_detections(args.checkpoint, args.data, args.out, tuple(args.splits))
    except AgorpInputError as e:
        print(f"file_detections: error: {e}")
        return 2
    print(f"wrote {args.out} ({n} frames)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
