"""Synthetic COCO keypoint splits for the evaluation tests, and checks of the synthetic data itself.

Each sequence is a standing person translating at constant velocity in the camera frame (so the
temporal baselines can recover hidden joints exactly up to detector noise), projected with a
pinhole K. A fixed schedule hides a growing, nested set of joints (v = 1), so every severity
bucket occurs and each hidden joint stays hidden to the end of the sequence. The ground truth box
is the box the evaluation derives from the true keypoints, so perfect keypoints give IoU 1.
Other test modules import the builders from here.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from agorp.datagen.severity import occluded_fraction, severity_bucket
from agorp.evaluation.predictions import KeypointPrediction, box_from_keypoints
from agorp.evaluation.split import EvalSplit, split_from_coco_dict
from agorp.perception.emulated import NEUTRAL_POSE_M

WIDTH, HEIGHT = 320, 240
RATE_HZ = 15.0
FX = FY = 250.0
K = np.array([[FX, 0.0, (WIDTH - 1) / 2], [0.0, FY, (HEIGHT - 1) / 2], [0.0, 0.0, 1.0]])
# Hidden from frame HIDE_FROM[j] on (never when absent): ankles, knees, wrists, hips, elbows,
# shoulders. Frames 0-3 unoccluded, 4-5 light (4 joints), 6-7 moderate (8), 8+ severe (12).
HIDE_FROM = {15: 4, 16: 4, 13: 4, 14: 4, 9: 6, 10: 6, 11: 6, 12: 6, 7: 8, 8: 8, 5: 8, 6: 8}
CATEGORY = {
    "id": 1,
    "name": "person",
    "supercategory": "person",
    "keypoints": [f"k{i}" for i in range(17)],
    "skeleton": [[16, 14], [14, 12], [17, 15], [15, 13]],
}


def template_camera_m() -> np.ndarray:
    """(17, 3) neutral pose in camera axes [m] (x right, y down, z forward), centred at the mid-hip."""
    p = NEUTRAL_POSE_M  # world: x forward (facing), y left, z up; origin at the mid-hip
    return np.stack([p[:, 1], -p[:, 2], -p[:, 0]], axis=1)


def project(points_m: np.ndarray) -> np.ndarray:
    """(17, 3) camera points [m] -> (17, 2) pixels, u = fx X / Z + cx."""
    return points_m[:, :2] / points_m[:, 2:3] * np.array([FX, FY]) + K[:2, 2]


def coco_dict(num_sequences: int = 4, frames: int = 12, seed: int = 0, first_id: int = 1) -> dict:
    """A COCO keypoint dict of ``num_sequences`` constant-velocity sequences of ``frames`` frames."""
    rng = np.random.default_rng(seed)
    images, annotations = [], []
    image_id = first_id
    for seq in range(num_sequences):
        start = np.array([rng.uniform(-0.6, 0.6), rng.uniform(-0.1, 0.1), rng.uniform(2.8, 3.6)])
        velocity = np.array([rng.uniform(-0.8, 0.8), 0.0, rng.uniform(-0.3, 0.3)])
        for k in range(frames):
            t = k / RATE_HZ
            cam = template_camera_m() + start + velocity * t
            uv = project(cam)
            vis = np.full(17, 2)
            for j, first in HIDE_FROM.items():
                if k >= first:
                    vis[j] = 1
            inside = (
                (uv[:, 0] >= -0.5)
                & (uv[:, 0] <= WIDTH - 0.5)
                & (uv[:, 1] >= -0.5)
                & (uv[:, 1] <= HEIGHT - 0.5)
            )
            vis[~inside] = 0
            kp = np.concatenate([uv, vis[:, None]], axis=1)
            kp[vis == 0, :2] = 0.0
            box = box_from_keypoints(uv, WIDTH, HEIGHT)
            head = uv[:5]
            head_size = 0.22 * FX / cam[0, 2]
            centre = head.mean(axis=0)
            images.append(
                {
                    "id": image_id,
                    "file_name": f"sequences/seq_{seq:06d}/{k:03d}_rgb.png",
                    "depth_file": f"sequences/seq_{seq:06d}/{k:03d}_depth.png",
                    "width": WIDTH,
                    "height": HEIGHT,
                    "sequence_id": seq,
                    "frame_index": k,
                    "stamp_s": t,
                    "K": K.tolist(),
                }
            )
            annotations.append(
                {
                    "id": image_id,
                    "image_id": image_id,
                    "category_id": 1,
                    "iscrowd": 0,
                    "keypoints": kp.reshape(-1).tolist(),
                    "num_keypoints": int(np.count_nonzero(vis > 0)),
                    "bbox": list(box),
                    "area": 0.55 * box[2] * box[3],
                    "keypoints_camera_m": cam.tolist(),
                    "severity": severity_bucket(occluded_fraction(vis)),
                    "intention": seq % 12,
                    "head_box": [*(centre - head_size / 2), head_size, head_size],
                    "track_id": seq,
                }
            )
            image_id += 1
    return {"images": images, "annotations": annotations, "categories": [CATEGORY]}


def make_split(num_sequences: int = 4, frames: int = 12, seed: int = 0, name: str = "test") -> EvalSplit:
    """An in-memory :class:`EvalSplit` of :func:`coco_dict`."""
    return split_from_coco_dict(coco_dict(num_sequences, frames, seed), Path(f"synthetic_{name}.json"), name)


def write_dataset(root: Path, splits: dict[str, dict], seed: int = 7) -> Path:
    """``root/dataset.json`` and ``root/annotations/person_keypoints_<split>.json``."""
    (root / "annotations").mkdir(parents=True, exist_ok=True)
    meta = {"format": "agorp-synthetic-rgbd", "version": 1, "seed": seed, "splits": {s: [] for s in splits}}
    (root / "dataset.json").write_text(json.dumps(meta))
    for name, data in splits.items():
        (root / "annotations" / f"person_keypoints_{name}.json").write_text(json.dumps(data))
    return root


def one_hot(c: int) -> np.ndarray:
    p = np.zeros(12)
    p[c] = 1.0
    return p


def perfect_predictions(split: EvalSplit) -> list[KeypointPrediction]:
    """The ground truth as predictions (v = 0 joints at (0, 0), as COCO writes them)."""
    return [
        KeypointPrediction(
            image_id=t.image_id,
            keypoints_2d=t.keypoints[:, :2],
            keypoint_scores=np.ones(17),
            score=1.0,
            keypoints_camera_m=t.keypoints_camera_m,
            box=tuple(t.bbox),
            intention_probs=one_hot(t.intention),
        )
        for t in split.images.values()
    ]


def noisy_detections(split: EvalSplit, seed: int = 1, noise_px: float = 1.0, hidden_error_px: float = 30.0):
    """Single-frame detections: visible joints truth + N(0, noise_px) with confidence in [0.7, 1];
    hidden joints displaced by ``hidden_error_px`` in a random direction with confidence in
    [0.05, 0.25]; depth: visible z + N(0, 1 cm), hidden the occluder's 0.5 m in front."""
    rng = np.random.default_rng(seed)
    out = []
    for t in split.images.values():
        vis = t.visibility
        truth_uv = project(t.keypoints_camera_m)
        angle = rng.uniform(0, 2 * np.pi, 17)
        offset = hidden_error_px * np.stack([np.cos(angle), np.sin(angle)], axis=1)
        uv = truth_uv + rng.normal(0.0, noise_px, (17, 2))
        uv[vis != 2] = truth_uv[vis != 2] + offset[vis != 2]
        conf = np.where(vis == 2, rng.uniform(0.7, 1.0, 17), rng.uniform(0.05, 0.25, 17))
        z = t.keypoints_camera_m[:, 2] + np.where(vis == 2, rng.normal(0.0, 0.01, 17), -0.5)
        cam = np.stack([(uv[:, 0] - K[0, 2]) * z / FX, (uv[:, 1] - K[1, 2]) * z / FY, z], axis=1)
        out.append(KeypointPrediction(t.image_id, uv, conf, float(conf.mean()), keypoints_camera_m=cam))
    return out


def test_synthetic_split_has_every_bucket_and_consistent_projection():
    split = make_split()
    severities = {t.severity for t in split.images.values()}
    assert severities == {"unoccluded", "light", "moderate", "severe"}
    for t in split.images.values():
        labelled = t.visibility > 0
        np.testing.assert_allclose(
            project(t.keypoints_camera_m)[labelled], t.keypoints[labelled, :2], atol=1e-9
        )
    assert len(split.sequences) == 4 and all(len(ids) == 12 for ids in split.sequences.values())
