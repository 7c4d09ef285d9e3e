"""The ``intention`` training stage: the TCN on the skeletons the shipped pipeline delivers.

The temporal stage trains the TCN jointly with the OATT on emulated detections; on the top-down
pipeline's own output it then reaches 22 % on 12 classes (README, "The loop on AGORP"). This
stage trains a TCN alone on what it is given at run time (``IntentionConfig(frame="robot_base",
depth="fused")``): the joints after the depth fusion, in the robot base frame, relative to the
person's mid-hip and heading, with the robot base seen from the person. Two kinds of sequence,
each L frames with a label per frame:

- **pipeline sequences**: a dataset split through the checkpoint's own detector, crops, OATT and
  depth fusion (``TopDownDetectionSource`` and ``recover_sequence``, the newest frame of each
  T-frame window, as ``agorp eval`` runs it), back-projected with each frame's calibration;
  cached in the run folder (``pipeline_<split>.npz``);
- **synthetic sequences**: target motions drawn exactly as ``agorp datagen`` draws them
  (``agorp.datagen.scene.sample_target_motion``; no rendering, so thousands per minute), each
  plus the error sequence (recovered minus true joints) of a pipeline training sequence drawn
  anew every epoch. The TCN thus learns the pipeline's own errors, gross ones and their time
  structure included, on far more motions than were rendered.

Loss: cross-entropy on every frame's label (the TCN is causal). AdamW with a cosine schedule.
Validation: accuracy and macro-F1 on the val split's pipeline sequences with T-frame windows,
the newest frame's prediction, as the loop sees it; ``best.pt`` keeps the TCN of the best val
accuracy. ``last.pt`` after every epoch holds the TCN, optimizer, scheduler and RNG states, so an
interrupted run resumes exactly (``resume=True``). Apply the result with
``python -m agorp.training.release SRC DST --intention-from RUN/best.pt``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from agorp.errors import AgorpInputError, invalid_input
from agorp.estimate import NUM_INTENTIONS
from agorp.model.checkpoint import read_torch_file, write_torch_file
from agorp.model.config import IntentionConfig
from agorp.model.intention_tcn import IntentionTCN
from agorp.training.metrics_log import MetricsLog
from agorp.training.rng_state import get_rng_state, set_rng_state
from robots.config_model import (
    NonNegativeFloat,
    NonNegativeInt,
    PathValue,
    PositiveInt,
    Probability,
    config_model,
)

__all__ = [
    "INTENTION_FORMAT",
    "cached_pipeline_splits",
    "IntentionStageOptions",
    "load_intention",
    "new_tcn",
    "pipeline_sequences",
    "stage_synthetic",
    "synthetic_sequences",
    "train_epoch",
    "train_intention",
    "windowed_probabilities",
]

INTENTION_FORMAT = "agorp-intention-tcn"
LAST, BEST, METRICS = "last.pt", "best.pt", "metrics.jsonl"
_PIPELINE_FIELDS = ("recovered", "true", "labels", "detected", "stamps_s", "confidence", "camera_m")


@config_model(invalid_input)
class IntentionStageOptions:
    """What the stage trains on and how (see the module docstring).

    Attributes:
        checkpoint: the top-down checkpoint whose pipeline recovers the skeletons.
        data: a dataset folder (``agorp datagen``) with ``train`` and ``val`` splits.
        out: the run folder.
        epochs, batch_size, lr, weight_decay, seed: the optimisation (epochs and batch size > 0,
            the rest >= 0).
        synthetic: synthetic sequences (0: pipeline sequences only).
        real_weight: each pipeline training sequence appears this many times per epoch (>= 1).
        channels, dropout: the TCN's width (> 0) and dropout (in [0, 1]; its dilations are the
            checkpoint's).
        resume: continue the run in ``out`` from its ``last.pt``.
    """

    checkpoint: PathValue
    data: PathValue
    out: PathValue
    epochs: PositiveInt = 20
    batch_size: PositiveInt = 64
    lr: NonNegativeFloat = 2e-3
    weight_decay: NonNegativeFloat = 1e-3
    seed: NonNegativeInt = 0
    synthetic: NonNegativeInt = 10000
    real_weight: PositiveInt = 4
    channels: PositiveInt = 128
    dropout: Probability = 0.2
    resume: bool = False


def _to_base(points_camera_m: np.ndarray, T_world_camera: np.ndarray) -> np.ndarray:
    """(..., 17, 3) camera-frame points and (..., 4, 4) poses -> robot-base-frame points [m]."""
    R, t = T_world_camera[..., :3, :3], T_world_camera[..., :3, 3]
    return np.einsum("...ij,...kj->...ki", R, points_camera_m) + t[..., None, :]


def pipeline_sequences(loaded, split) -> dict[str, np.ndarray]:
    """The pipeline's recovered and the true joints of every sequence of ``split`` (an
    ``EvalSplit``), robot base frame: ``recovered``, ``true`` (S, L, 17, 3) [m], ``labels`` (S, L),
    ``detected`` (S, L) (whether the detector boxed the person; otherwise the crop stayed at the
    track's last box), ``stamps_s`` (S, L) [s], ``confidence`` (S, L, 17) each joint's crop
    confidence and ``camera_m`` (S, L, 3) the camera's position [m]."""
    from agorp.evaluation.model_predictor import TopDownDetectionSource
    from agorp.model.inference import recover_sequence

    T = loaded.config.sequence_length
    tracks = TopDownDetectionSource(loaded, second_look=False).detect(split)  # the targets' tracks only
    out = {k: [] for k in _PIPELINE_FIELDS}
    lengths = set()
    for seq in sorted(tracks):
        track = tracks[seq]
        truths = [split.images[int(i)] for i in track.image_ids]
        if any(t.T_world_camera is None for t in truths):
            raise AgorpInputError(f"{split.source}: sequence {seq} has images without T_world_camera")
        poses = np.stack([t.T_world_camera for t in truths])
        size = (truths[0].height, truths[0].width)
        recovered = []
        for k in range(len(truths)):
            s = slice(max(0, k - T + 1), k + 1)
            window = recover_sequence(
                loaded,
                track.keypoints_2d[s],
                track.keypoint_scores[s],
                track.occlusion[s],
                track.depth_m[s],
                size,
                K=track.K[s],
                T_world_camera=poses[s],
            )
            recovered.append(window.keypoints_camera_m[-1])
        out["recovered"].append(_to_base(np.stack(recovered), poses))
        out["true"].append(_to_base(np.stack([t.keypoints_camera_m for t in truths]), poses))
        out["labels"].append([t.intention for t in truths])
        out["detected"].append(np.isfinite(track.boxes).all(axis=1))
        out["stamps_s"].append([t.stamp_s for t in truths])
        out["confidence"].append(track.keypoint_scores)
        out["camera_m"].append(poses[:, :3, 3])
        lengths.add(len(truths))
    if len(lengths) != 1:
        raise AgorpInputError(f"{split.source}: sequences of different lengths {sorted(lengths)}")
    return {
        "recovered": np.asarray(out["recovered"], dtype=np.float32),
        "true": np.asarray(out["true"], dtype=np.float32),
        "labels": np.asarray(out["labels"], dtype=np.int64),
        "detected": np.asarray(out["detected"], dtype=bool),
        "stamps_s": np.asarray(out["stamps_s"], dtype=np.float64),
        "confidence": np.asarray(out["confidence"], dtype=np.float32),
        "camera_m": np.asarray(out["camera_m"], dtype=np.float32),
    }


def synthetic_sequences(count: int, seed: int, length: int, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """``count`` target motions as the dataset draws them: world joints (count, L, 17, 3) [m]
    (robot base frame) and labels (count, L); sequence i from the generator ``[seed, i]``."""
    from agorp.datagen.scene import sample_target_motion

    joints, labels = [], []
    for i in range(count):
        _, _, keypoints, intentions = sample_target_motion(np.random.default_rng([seed, i]), length, rate_hz)
        joints.append(keypoints)
        labels.append(intentions)
    return np.asarray(joints, dtype=np.float32), np.asarray(labels, dtype=np.int64)


def _cached(path: Path, key: str, make) -> dict[str, np.ndarray]:
    """``make()`` saved as ``path`` (npz) with ``key``; read back while the key matches."""
    if path.is_file():
        with np.load(path) as z:
            if str(z["key"]) == key:
                return {k: z[k] for k in z.files if k != "key"}
    data = make()
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, key=np.array(key), **data)
    tmp.replace(path)
    return data


def _features(joints_base_m: torch.Tensor) -> torch.Tensor:
    """(B, L, 17, 3) -> (B, L, 55) the TCN's person-frame features (NaN joints as 0)."""
    return torch.nan_to_num(IntentionTCN.base_features(joints_base_m))


def _logits(tcn: IntentionTCN, features: torch.Tensor) -> torch.Tensor:
    return tcn.classifier(tcn.layers(tcn.lift(features.transpose(1, 2))).transpose(1, 2))


def windowed_probabilities(tcn: IntentionTCN, joints_base_m: torch.Tensor, window: int) -> torch.Tensor:
    """(S, L, 12) per-frame probabilities, frame k seeing only frames k - window + 1 .. k."""
    features = _features(joints_base_m)
    tcn.eval()
    with torch.no_grad():
        probs = [
            torch.softmax(_logits(tcn, features[:, max(0, k - window + 1) : k + 1]), -1)[:, -1]
            for k in range(features.shape[1])
        ]
    return torch.stack(probs, dim=1)


def load_intention(path: Path | str) -> tuple[IntentionConfig, dict[str, torch.Tensor]]:
    """The TCN config and state of an intention-stage ``best.pt`` / ``last.pt``.

    Raises:
        AgorpInputError: missing or unreadable file, or not an intention-stage checkpoint.
    """
    path = Path(path)
    data = read_torch_file(path)
    if not isinstance(data, dict) or data.get("format") != INTENTION_FORMAT:
        raise AgorpInputError(f"{path}: not an intention-stage checkpoint (format {INTENTION_FORMAT!r})")
    return IntentionConfig(**{**data["intention"], "dilations": tuple(data["intention"]["dilations"])}), data[
        "tcn"
    ]


def _save(path: Path, payload: dict) -> None:
    write_torch_file(path, {"format": INTENTION_FORMAT, **payload})


def cached_pipeline_splits(checkpoint, data, out: Path, names, log=print):
    """The top-down ``checkpoint`` and its :func:`pipeline_sequences` of each split in ``names``
    of ``data``, cached in ``out`` (``pipeline_<split>.npz``, recomputed when the checkpoint file
    or the dataset folder changes)."""
    from agorp.evaluation.split import load_split
    from agorp.model.inference import load_model

    loaded = load_model(checkpoint)
    if loaded.config.detector is None:
        raise AgorpInputError(f"{checkpoint}: not a top-down checkpoint (config 'crop')")
    stat = Path(checkpoint).stat()
    splits = {}
    for name in names:
        key = hashlib.sha1(
            f"{Path(checkpoint).resolve()}|{stat.st_size}|{stat.st_mtime_ns}|{Path(data).resolve()}|{name}|"
            f"{sorted(_PIPELINE_FIELDS)}".encode()
        ).hexdigest()

        def make(name=name):
            t0 = time.perf_counter()
            sequences = pipeline_sequences(loaded, load_split(data, name))
            seconds = time.perf_counter() - t0
            log(f"pipeline on {name}: {sequences['labels'].shape[0]} sequences in {seconds:.0f} s")
            return sequences

        splits[name] = _cached(out / f"pipeline_{name}.npz", key, make)
    return loaded, splits


def stage_synthetic(options: IntentionStageOptions, train: dict[str, np.ndarray]):
    """The stage's ``options.synthetic`` motions (joints, labels tensors), as long as the training
    split's pipeline sequences ``train`` and at their frame rate."""
    rate_hz = 1.0 / float(np.median(np.diff(train["stamps_s"], axis=1)))
    joints, labels = synthetic_sequences(options.synthetic, options.seed, train["labels"].shape[1], rate_hz)
    return torch.from_numpy(joints), torch.from_numpy(labels)


def new_tcn(options: IntentionStageOptions, source: IntentionConfig):
    """The stage's TCN, seeded by ``options.seed`` (width and dropout from ``options``, kernel and
    dilations from the checkpoint's ``source``), its AdamW and cosine schedule: (config, tcn,
    optimizer, scheduler)."""
    torch.manual_seed(options.seed)
    config = IntentionConfig(
        channels=options.channels,
        kernel_size=source.kernel_size,
        dilations=source.dilations,
        dropout=options.dropout,
        frame="robot_base",
        depth="fused",
    )
    tcn = IntentionTCN(config)
    optimizer = torch.optim.AdamW(tcn.parameters(), lr=options.lr, weight_decay=options.weight_decay)
    scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, options.epochs)
    return config, tcn, optimizer, scheduler


def train_epoch(tcn, optimizer, real, synthetic, residuals, generator, batch_size: int) -> float:
    """One epoch: the pipeline's sequences ``real`` (joints (R, L, 17, 3) [m], labels (R, L)) and
    the ``synthetic`` motions, each plus a pipeline error sequence drawn from ``residuals``
    (N, L, 17, 3) [m], shuffled by ``generator``; cross-entropy on every frame. Returns the mean
    loss."""
    syn_x, syn_y = synthetic
    noisy = syn_x + residuals[torch.randint(len(residuals), (len(syn_x),), generator=generator)]
    xs, ys = torch.cat([real[0], noisy]), torch.cat([real[1], syn_y])
    order = torch.randperm(len(xs), generator=generator)
    tcn.train()
    total = 0.0
    for b in range(0, len(order), batch_size):
        idx = order[b : b + batch_size]
        logits = _logits(tcn, _features(xs[idx]))
        loss = F.cross_entropy(logits.reshape(-1, NUM_INTENTIONS), ys[idx].reshape(-1))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        total += float(loss.detach()) * len(idx)
    return total / len(order)


def train_intention(options: IntentionStageOptions, log=print) -> dict[str, float]:
    """Run (or resume) the stage; returns the best validation accuracy and macro-F1 [%]."""
    from agorp.evaluation.intention_metrics import intention_metrics

    out = Path(options.out)
    if (out / LAST).exists() and not options.resume:
        raise AgorpInputError(f"{out}: a run is already there (resume it, or choose another folder)")
    if options.resume and not (out / LAST).is_file():
        raise AgorpInputError(f"{out}: no {LAST} to resume")
    out.mkdir(parents=True, exist_ok=True)
    loaded, splits = cached_pipeline_splits(options.checkpoint, options.data, out, ("train", "val"), log)
    train, val = splits["train"], splits["val"]
    real_x = torch.from_numpy(np.tile(train["recovered"], (options.real_weight, 1, 1, 1)))
    real_y = torch.from_numpy(np.tile(train["labels"], (options.real_weight, 1)))
    residuals = torch.from_numpy(train["recovered"] - train["true"])
    syn_x, syn_y = stage_synthetic(options, train)

    config, tcn, optimizer, scheduler = new_tcn(options, loaded.config.intention)
    start, step, best, wall = 0, 0, {"accuracy": -1.0, "macro_f1": -1.0}, 0.0
    metrics_log = MetricsLog(out / METRICS)
    if options.resume:
        state = read_torch_file(out / LAST)
        tcn.load_state_dict(state["tcn"])
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        set_rng_state(state["rng"])
        start, step = int(state["epoch"]), int(state["step"])
        best, wall = dict(state["best"]), float(state["wall_s"])
        log(f"resuming {out} after epoch {start}")
        metrics_log.truncate_after(start, step)  # records of an epoch after the checkpoint
    window = loaded.config.sequence_length
    val_x, val_y = torch.from_numpy(val["recovered"]), val["labels"].reshape(-1)
    for epoch in range(start, options.epochs):
        t0 = time.perf_counter()
        g = torch.Generator().manual_seed(options.seed * 1_000_003 + epoch)
        loss = train_epoch(tcn, optimizer, (real_x, real_y), (syn_x, syn_y), residuals, g, options.batch_size)
        step += -(-(len(real_x) + len(syn_x)) // options.batch_size)
        scheduler.step()
        probs = windowed_probabilities(tcn, val_x, window).reshape(-1, NUM_INTENTIONS).numpy()
        metrics = intention_metrics(val_y, probs)
        wall += time.perf_counter() - t0
        record = {
            "kind": "val",
            "epoch": epoch + 1,
            "step": step,
            "loss": loss,
            "val_accuracy": 100 * metrics.accuracy,
            "val_macro_f1": 100 * metrics.macro_f1,
            "wall_s": wall,
        }
        is_best = record["val_accuracy"] > best["accuracy"]
        if is_best:
            best = {"accuracy": record["val_accuracy"], "macro_f1": record["val_macro_f1"]}
            _save(
                out / BEST,
                {"intention": dataclasses.asdict(config), "tcn": tcn.state_dict(), "epoch": epoch + 1},
            )
        _save(
            out / LAST,
            {
                "intention": dataclasses.asdict(config),
                "tcn": tcn.state_dict(),
                "optimizer": optimizer.state_dict(),
                "scheduler": scheduler.state_dict(),
                "rng": get_rng_state(),
                "epoch": epoch + 1,
                "step": step,
                "best": best,
                "wall_s": wall,
            },
        )
        metrics_log.write({**record, "best": is_best})
        log(
            f"epoch {epoch + 1}/{options.epochs}: loss {record['loss']:.3f}, val accuracy "
            f"{record['val_accuracy']:.1f} %, macro-F1 {record['val_macro_f1']:.1f} %"
            + (" (best)" if is_best else "")
        )
    return best
