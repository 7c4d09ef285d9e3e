"""The emulated source's error model, fitted to the AGORP model as measured on a test split.

Per severity bucket (the fraction of a person's 17 joints hidden: unoccluded, light, moderate,
severe; ``agorp.datagen.severity``), from the model's predictions on the test split
(``agorp eval`` writes them) against the ground truth:

- ``visible_noise_m`` / ``occluded_noise_m``: per-axis standard deviation of the 3-D error of
  visible (v = 2) / occluded (v = 1) joints in the camera frame [m], as ``median(|e|) / 0.6745``
  per axis averaged over the axes (the Gaussian equivalent, robust to the few joints placed on the
  wrong person or the background), over the images where the person was detected; a bucket
  without occluded joints (unoccluded) takes the other buckets' median; joints outside the image
  (v = 0) count as hidden when the bucket is decided;
- ``visible_confidence`` / ``occluded_confidence``: the 10th and 90th percentiles of the model's
  joint confidences, the uniform range the emulator draws from;
- ``miss_rate``: the share of images where the model did not detect the person (no box, or a
  box with IoU < 0.5 to the true one);

and over all images, the intention confusion matrix (row: true class, column: the model's most
probable class, rows normalised; a row with no sample is the identity) and the mean probability
the model gives its most probable class (``intention_confidence``).

``python -m agorp.perception.emulated_calibration --data DIR --split test --predictions FILE
--out agorp/perception/emulated_calibration.json`` regenerates the shipped file;
:func:`load_calibration` reads it back, validated.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from agorp.datagen.severity import SEVERITY_BUCKETS, severity_bucket
from agorp.errors import AgorpInputError

__all__ = [
    "AGORP_CALIBRATION",
    "BUCKETS",
    "BucketErrors",
    "EmulatedCalibration",
    "bucket_of",
    "fit_calibration",
    "load_calibration",
]

AGORP_CALIBRATION = Path(__file__).with_name("emulated_calibration.json")
BUCKETS = SEVERITY_BUCKETS
FORMAT = "agorp-emulated-calibration/1"
_MAD_TO_STD = 1.0 / 0.6745


def bucket_of(hidden_joints: int) -> str:
    """Severity bucket of a person with ``hidden_joints`` of 17 not visible (``agorp.datagen.severity``)."""
    return severity_bucket(hidden_joints / 17.0)


@dataclass(frozen=True)
class BucketErrors:
    """The model's errors in one bucket (see the module docstring; [m] and confidences in [0, 1])."""

    visible_noise_m: float
    occluded_noise_m: float
    visible_confidence: tuple[float, float]
    occluded_confidence: tuple[float, float]
    miss_rate: float
    images: int


@dataclass(frozen=True)
class EmulatedCalibration:
    """Per-bucket errors, the intention confusion (12, 12) and the model's intention confidence."""

    buckets: dict[str, BucketErrors]
    intention_confusion: np.ndarray
    intention_confidence: float
    source: str

    def to_dict(self) -> dict:
        return {
            "format": FORMAT,
            "source": self.source,
            "buckets": {k: asdict(v) for k, v in self.buckets.items()},  # tuples become lists
            "intention_confusion": np.round(self.intention_confusion, 6).tolist(),
            "intention_confidence": round(self.intention_confidence, 6),
        }


def _robust_std(errors: np.ndarray) -> float:
    if len(errors) == 0:
        return float("nan")
    return float(np.mean(np.median(np.abs(errors), axis=0)) * _MAD_TO_STD)


def _percentiles(values: np.ndarray) -> tuple[float, float]:
    if len(values) == 0:
        return (0.0, 0.0)
    lo, hi = np.percentile(values, [10, 90])
    return (round(float(lo), 6), round(float(hi), 6))


def fit_calibration(split, predictions, source: str) -> EmulatedCalibration:
    """Fit the calibration to ``predictions`` (``KeypointPrediction``s) on an ``EvalSplit``."""
    from agorp.evaluation.detection import box_iou

    by_image = {p.image_id: p for p in predictions}
    groups: dict[str, dict[str, list]] = {
        b: {"vis_e": [], "occ_e": [], "vis_c": [], "occ_c": [], "miss": []} for b in BUCKETS
    }
    confusion = np.zeros((12, 12))
    top_probs = []
    for image_id, truth in split.images.items():
        v = truth.visibility
        g = groups[bucket_of(int((v != 2).sum()))]
        p = by_image.get(image_id)
        detected = p is not None and p.box is not None and box_iou(truth.bbox, np.asarray(p.box)) >= 0.5
        g["miss"].append(not detected)
        if p is None:
            continue
        if detected and p.keypoints_camera_m is not None:
            err = p.keypoints_camera_m - truth.keypoints_camera_m
            ok = np.isfinite(err).all(axis=1)
            g["vis_e"].extend(err[(v == 2) & ok])
            g["occ_e"].extend(err[(v == 1) & ok])
        g["vis_c"].extend(p.keypoint_scores[v == 2])
        g["occ_c"].extend(p.keypoint_scores[v == 1])
        if p.intention_probs is not None:
            confusion[truth.intention, int(np.argmax(p.intention_probs))] += 1
            top_probs.append(float(np.max(p.intention_probs)))
    buckets = {}
    for b, g in groups.items():
        buckets[b] = BucketErrors(
            visible_noise_m=round(_robust_std(np.asarray(g["vis_e"]).reshape(-1, 3)), 6),
            occluded_noise_m=round(_robust_std(np.asarray(g["occ_e"]).reshape(-1, 3)), 6),
            visible_confidence=_percentiles(np.asarray(g["vis_c"])),
            occluded_confidence=_percentiles(np.asarray(g["occ_c"])),
            miss_rate=round(float(np.mean(g["miss"])) if g["miss"] else 0.0, 6),
            images=len(g["miss"]),
        )
    for name in ("visible_noise_m", "occluded_noise_m"):  # a bucket without such joints: the others' median
        known = [getattr(e, name) for e in buckets.values() if np.isfinite(getattr(e, name))]
        fill = round(float(np.median(known)), 6) if known else 0.0
        for k, e in buckets.items():
            if not np.isfinite(getattr(e, name)):
                buckets[k] = dataclasses.replace(e, **{name: fill})
    rows = confusion.sum(axis=1, keepdims=True)
    confusion = np.where(rows > 0, confusion / np.where(rows > 0, rows, 1.0), np.eye(12))
    confidence = float(np.mean(top_probs)) if top_probs else 1.0 / 12
    return EmulatedCalibration(buckets, confusion, confidence, source)


def load_calibration(path: Path | str = AGORP_CALIBRATION) -> EmulatedCalibration:
    """Read a calibration file; AgorpInputError naming the file and the field when it is invalid."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as e:
        raise AgorpInputError(f"{path}: cannot read the emulated-source calibration ({e})") from e
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise AgorpInputError(f"{path}: format: expected {FORMAT!r}")
    try:
        buckets = {}
        for b in BUCKETS:
            d = doc["buckets"][b]
            buckets[b] = BucketErrors(
                visible_noise_m=float(d["visible_noise_m"]),
                occluded_noise_m=float(d["occluded_noise_m"]),
                visible_confidence=tuple(float(x) for x in d["visible_confidence"]),
                occluded_confidence=tuple(float(x) for x in d["occluded_confidence"]),
                miss_rate=float(d["miss_rate"]),
                images=int(d["images"]),
            )
            for name in ("visible_noise_m", "occluded_noise_m"):
                value = getattr(buckets[b], name)
                if not 0.0 <= value <= 2.0:
                    raise ValueError(f"buckets.{b}.{name} = {value!r}: must be in [0, 2] m")
            if not 0.0 <= buckets[b].miss_rate < 1.0:
                raise ValueError(f"buckets.{b}.miss_rate = {buckets[b].miss_rate!r}: must be in [0, 1)")
        confusion = np.asarray(doc["intention_confusion"], dtype=np.float64)
        if confusion.shape != (12, 12) or not np.allclose(confusion.sum(axis=1), 1.0, atol=1e-4):
            raise ValueError("intention_confusion: must be 12 x 12 with rows summing to 1")
        confidence = float(doc["intention_confidence"])
    except (KeyError, TypeError, ValueError) as e:
        raise AgorpInputError(f"{path}: {e}") from e
    return EmulatedCalibration(
        buckets, confusion / confusion.sum(axis=1, keepdims=True), confidence, doc["source"]
    )


def main(argv: list[str] | None = None) -> int:
    from agorp.evaluation.predictions import read_predictions
    from agorp.evaluation.split import load_split

    p = argparse.ArgumentParser(
        description="Fit the emulated source's error model to AGORP's test predictions."
    )
    p.add_argument("--data", required=True, help="dataset directory")
    p.add_argument("--split", default="test")
    p.add_argument("--predictions", required=True, help="predictions file written by agorp eval")
    p.add_argument("--out", default=str(AGORP_CALIBRATION))
    args = p.parse_args(argv)
    try:
        split = load_split(args.data, args.split)
        preds = read_predictions(args.predictions, split.image_ids)
        calibration = fit_calibration(split, preds, source=f"{args.predictions} on {args.data} {args.split}")
    except AgorpInputError as e:
        print(f"emulated_calibration: error: {e}")
        return 2
    Path(args.out).write_text(json.dumps(calibration.to_dict(), indent=2) + "\n")
    for b, e in calibration.buckets.items():
        print(
            f"{b:<11} n={e.images:<5} visible {100 * e.visible_noise_m:5.1f} cm, occluded "
            f"{100 * e.occluded_noise_m:5.1f} cm, conf visible {e.visible_confidence}, occluded "
            f"{e.occluded_confidence}, miss {100 * e.miss_rate:.1f} %"
        )
    acc = float(np.trace(calibration.intention_confusion) / 12)
    print(
        f"intention: mean per-class recall {100 * acc:.1f} %, "
        f"confidence {calibration.intention_confidence:.3f}"
    )
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
