"""Training loop of ``agorp train``: seeded, logged, checkpointed, exactly resumable.

Stages:

- ``full``: the whole :class:`~agorp.model.AgorpModel` on :class:`SequenceDataset` windows with
  the multi-task loss ``1.0 L_kp + 0.5 L_occ + 0.8 L_temp + 0.3 L_int`` (``agorp.model.losses``).
  It can start from a temporal-stage checkpoint (``init_temporal``: OATT + TCN weights).
- ``crop``: the whole model's single-frame half on person crops, ``1.0 L_kp + 0.5 L_occ``
  (``agorp.training.crop_stage``); OATT + TCN come from ``init_temporal`` and stay as they are.
- ``detector``: the top-down model's person detector alone (``agorp.training.detector_stage``).
- ``temporal``: :class:`~agorp.model.TemporalModel` (OATT + TCN) alone on
  :class:`KeypointSequenceDataset` windows, its inputs from the emulated single-frame detector
  (``agorp.training.emulated_detector``), loss ``0.8 L_temp + 0.3 L_int``.

Optimisation (Sec. III-F): Adam, lr 1e-4, x0.1 after round(0.625 E) and round(0.875 E) epochs
(``agorp.training.schedule``). Each epoch visits the training windows in the order
``numpy.random.default_rng([seed, 0, epoch]).permutation(n)`` in batches of ``batch_size`` (the
last may be smaller); the emulator of batch i of epoch e draws from ``default_rng([seed, 1, e, i])``
and validation batch i from ``default_rng([seed, 2, i])`` (the same every epoch). Torch's global
generator (dropout) is seeded with ``seed`` before the model is built.

Outputs in ``out_dir``: ``last.pt`` after every epoch, ``best.pt`` whenever the validation loss is
the lowest so far (the training loss when the validation split is empty), ``metrics.jsonl``
(``agorp.training.metrics_log``) and ``run.json`` (the config and options). A resumed run loads
``last.pt`` (model, optimizer, schedule, epoch, step, RNG states) and continues with the next epoch;
its weights are bit-identical to an uninterrupted run's on the same device and thread count.
"""

from __future__ import annotations

import dataclasses
import json
import math
import random
import shutil
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Self

import numpy as np
import torch
from pydantic import model_validator
from torch.utils.data import DataLoader, Dataset
from torch.utils.data import default_collate as collate
from tqdm import tqdm

from agorp.errors import AgorpInputError, invalid_input
from agorp.model.agorp_model import AgorpModel, temporal_half
from agorp.model.camera_window import camera_window
from agorp.model.checkpoint import (
    STAGES,
    Checkpoint,
    build_stage_model,
    load_checkpoint,
    load_state,
    save_checkpoint,
)
from agorp.model.config import AgorpConfig
from agorp.model.losses import LossTerms, agorp_loss, temporal_loss
from agorp.training.crop_stage import crop_batch, crop_stage_loss
from agorp.training.depth_corruption import DepthCorruption, corrupt_depth
from agorp.training.detector_stage import detector_stage_loss
from agorp.training.emulated_detector import EmulatedDetector, EmulatedDetectorConfig
from agorp.training.file_detections import FileDetections
from agorp.training.metrics_log import MetricsLog
from agorp.training.rng_state import get_rng_state, set_rng_state
from agorp.training.schedule import make_scheduler
from robots.config_model import (
    FieldError,
    NonNegativeInt,
    PathValue,
    PositiveFloat,
    PositiveInt,
    config_model,
)

__all__ = [
    "DEFAULT_BATCH_SIZE",
    "TEMPORAL_CONFIG_FIELDS",
    "TrainOptions",
    "TrainResult",
    "load_temporal_init",
    "train",
]

LAST = "last.pt"
BEST = "best.pt"
METRICS = "metrics.jsonl"
RUN_INFO = "run.json"
ORDER_STREAM, TRAIN_EMULATOR_STREAM, VAL_EMULATOR_STREAM = 0, 1, 2
DEFAULT_BATCH_SIZE = {
    "full": 2,
    "temporal": 32,
    "crop": 16,
    "detector": 16,
}  # windows per step; the temporal stage is cheap per window
TERM_KEYS = ("loss", "l_kp", "l_occ", "l_temp", "l_int")
Stage = Literal[STAGES]  # TrainOptions.stage
# config fields a temporal-stage checkpoint must share with the full model it initialises
TEMPORAL_CONFIG_FIELDS = ("sequence_length", "oatt", "intention", "no_oatt", "zero_mask", "rgb_only")


@config_model(invalid_input)
class TrainOptions:
    """What to train and how.

    Attributes:
        config: the model configuration.
        out_dir: run directory (checkpoints, metrics log).
        epochs: E, epochs in the whole run.
        stage: one of ``agorp.model.checkpoint.STAGES`` (``"full"``, ``"crop"``, ``"detector"``,
            ``"temporal"``).
        seed: seeds the model initialisation, data order, dropout and emulator.
        batch_size: sequences (windows of T frames) per optimizer step.
        learning_rate: Adam's initial learning rate.
        resume: continue the run in ``out_dir`` from its ``last.pt``.
        init_temporal: a temporal-stage checkpoint whose OATT + TCN initialise a full-stage run.
        init_model: a checkpoint whose model initialises the run (its state must fit this stage's
            model: e.g. the detector stage starts from the crop stage's weights, a temporal run from
            the shipped temporal half).
        detections: temporal stage: a detections file (``agorp.training.file_detections``) whose
            stored detector outputs replace the emulator's.
        device: torch device string (``"cpu"``, ``"cuda"``).
        workers: DataLoader worker processes (0: load in the main process).
        progress: show a tqdm progress bar.
        val_max_batches: validate on at most this many batches (None: the whole split).
        emulator: error model of the emulated detector (temporal stage).
        depth_corruption: temporal stage: corrupt the measured depths of training windows
            (``agorp.training.depth_corruption``); None: as detected.
    """

    config: AgorpConfig
    out_dir: PathValue
    epochs: PositiveInt
    stage: Stage = "full"
    seed: NonNegativeInt = 0
    batch_size: PositiveInt = 2
    learning_rate: PositiveFloat = 1e-4
    resume: bool = False
    init_temporal: PathValue | None = None
    init_model: PathValue | None = None
    detections: PathValue | None = None
    device: str = "cpu"
    workers: NonNegativeInt = 0
    progress: bool = True
    val_max_batches: PositiveInt | None = None
    emulator: EmulatedDetectorConfig = field(default_factory=EmulatedDetectorConfig)
    depth_corruption: DepthCorruption | None = None

    @model_validator(mode="after")
    def _stage_rules(self) -> Self:
        if self.init_temporal is not None and self.stage == "temporal":
            raise FieldError(
                "init_temporal", "only a full- or crop-stage run starts from a temporal checkpoint"
            )
        if self.init_model is not None and (self.resume or self.init_temporal is not None):
            raise FieldError("init_model", "only for a new run (not with resume or init_temporal)")
        if self.detections is not None and self.stage != "temporal":
            raise FieldError("detections", "only the temporal stage reads detections")
        if self.depth_corruption is not None and self.stage != "temporal":
            raise FieldError("depth_corruption", "only for the temporal stage")
        if self.init_temporal is not None and self.resume:
            raise FieldError("init_temporal", "not with resume (the run's own checkpoint has the weights)")
        return self


@dataclass(frozen=True)
class TrainResult:
    """What a finished run left behind.

    Attributes:
        out_dir: the run directory.
        last_checkpoint, best_checkpoint: paths of ``last.pt`` and ``best.pt``.
        epochs_completed: epochs done (== options.epochs).
        steps: optimizer steps taken in the whole run.
        last_val_loss: validation loss after the last epoch (train loss if no validation split).
        best_val_loss, best_epoch: the lowest validation loss and its 1-based epoch.
    """

    out_dir: Path
    last_checkpoint: Path
    best_checkpoint: Path
    epochs_completed: int
    steps: int
    last_val_loss: float
    best_val_loss: float
    best_epoch: int


def load_temporal_init(model: AgorpModel, path: Path) -> Checkpoint:
    """Load a temporal-stage checkpoint's OATT + TCN weights into a full model.

    Raises:
        AgorpInputError: the file is not a valid temporal checkpoint or its OATT/TCN config differs.
    """
    ckpt = load_checkpoint(path, expected_stage="temporal")
    for name in TEMPORAL_CONFIG_FIELDS:
        theirs, ours = getattr(ckpt.config, name), getattr(model.config, name)
        if theirs != ours:
            raise AgorpInputError(
                f"{path}: temporal checkpoint's config field {name!r} is {theirs!r}, the model's {ours!r}"
            )
    load_state(model.temporal, ckpt.payload["model"], path)
    return ckpt


def _seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed)  # noqa: NPY002 (the legacy global state, for third-party code that uses it)
    torch.manual_seed(seed)


def _epoch_batches(seed: int, epoch: int, n: int, batch_size: int) -> list[list[int]]:
    order = np.random.default_rng([seed, ORDER_STREAM, epoch]).permutation(n)
    return [order[i : i + batch_size].tolist() for i in range(0, n, batch_size)]


def _to_device(batch: Mapping[str, torch.Tensor], device: torch.device) -> dict[str, torch.Tensor]:
    return {k: (v.to(device) if isinstance(v, torch.Tensor) else v) for k, v in batch.items()}


class _StageStep:
    """Forward + loss for one batch of a stage."""

    def __init__(
        self, model: torch.nn.Module, options: TrainOptions, image_size: tuple[int, int], device: torch.device
    ) -> None:
        self.model, self.options, self.image_size, self.device = model, options, image_size, device
        self.emulator = (
            EmulatedDetector(options.emulator)
            if options.detections is None
            else FileDetections(options.detections)
        )

    def __call__(self, batch: Mapping[str, torch.Tensor], rng: np.random.Generator) -> LossTerms:
        config = self.options.config
        if self.options.stage == "crop":
            crop_hw = (config.image_height, config.image_width)
            crops = crop_batch(batch, crop_hw, rng if self.model.training else None)
            return crop_stage_loss(self.model, _to_device(crops, self.device), config)
        if self.options.stage == "detector":
            return detector_stage_loss(
                self.model, _to_device(batch, self.device), rng if self.model.training else None
            )
        camera = None
        if temporal_half(self.model).needs_camera:  # robot-base TCN or canonical zoom
            camera = camera_window(batch["K"], batch["T_world_camera"], self.image_size).to(self.device)
        if self.options.stage == "full":
            batch = _to_device(batch, self.device)
            output = self.model(batch["rgb"], None if config.rgb_only else batch["depth"], camera)
            return agorp_loss(output, batch, config)
        obs = self.emulator(batch, self.image_size, rng)
        if self.options.depth_corruption is not None and self.model.training:
            obs = corrupt_depth(obs, batch, rng, self.options.depth_corruption)
        obs = type(obs)(*(x.to(self.device) for x in obs))
        output = self.model(obs, camera)
        return temporal_loss(output, _to_device(batch, self.device), self.image_size, config)


def _mean_terms(totals: dict[str, float], count: int) -> dict[str, float]:
    return {k: totals[k] / max(count, 1) for k in TERM_KEYS}


def _check_image_size(batch: Mapping[str, torch.Tensor], config: AgorpConfig) -> None:
    size = tuple(batch["rgb"].shape[-2:])
    if size != (config.image_height, config.image_width):
        raise AgorpInputError(
            f"dataset images are {size[0]}x{size[1]} but config {config.name!r} takes "
            f"{config.image_height}x{config.image_width}; open the dataset with the config's image_size"
        )


def _validate(step_fn: _StageStep, val_set: Dataset, options: TrainOptions) -> dict[str, float] | None:
    if val_set is None or len(val_set) == 0:
        return None
    batches = [
        list(range(i, min(i + options.batch_size, len(val_set))))
        for i in range(0, len(val_set), options.batch_size)
    ]
    if options.val_max_batches is not None:
        batches = batches[: options.val_max_batches]
    loader = DataLoader(val_set, batch_sampler=batches, num_workers=options.workers, collate_fn=collate)
    totals = dict.fromkeys(TERM_KEYS, 0.0)
    count = 0
    step_fn.model.eval()
    with torch.no_grad():
        for i, batch in enumerate(loader):
            n = len(batches[i])
            terms = step_fn(batch, np.random.default_rng([options.seed, VAL_EMULATOR_STREAM, i])).as_floats()
            for k in TERM_KEYS:
                totals[k] += terms[k] * n
            count += n
    return _mean_terms(totals, count)


def _initial_weights(state: dict, model: torch.nn.Module, prefix: str) -> dict:
    """``state`` with every entry under ``prefix`` replaced by ``model``'s (its initial weights)."""
    state = {k: v for k, v in state.items() if not k.startswith(prefix)}
    state.update({k: v for k, v in model.state_dict().items() if k.startswith(prefix)})
    return state


def train(
    options: TrainOptions,
    train_set: Dataset,
    val_set: Dataset | None,
    image_size: tuple[int, int],
    on_epoch: Callable[[int, dict[str, float]], None] | None = None,
) -> TrainResult:
    """Run (or resume) a training run; see the module docstring.

    Args:
        options: what to train.
        train_set, val_set: map-style datasets of window dicts (``SequenceDataset`` for the full
            stage, ``KeypointSequenceDataset`` for the temporal stage); ``val_set`` may be None.
        image_size: (H, W) of the images the pixel labels refer to (the config's input size for
            the full stage, the annotated image size for the temporal stage).
        on_epoch: called after each epoch with its 1-based index and validation terms.

    Raises:
        AgorpInputError: an empty training split, a run directory that already holds a run (without
            ``resume``), a missing, corrupt or mismatched checkpoint.
    """
    config = options.config
    out = options.out_dir
    if len(train_set) == 0:
        raise AgorpInputError("training split: no windows (is the dataset's train split empty?)")
    out.mkdir(parents=True, exist_ok=True)
    last_path, best_path = out / LAST, out / BEST
    log = MetricsLog(out / METRICS)
    device = torch.device(options.device)

    _seed_everything(options.seed)
    model = build_stage_model(config, options.stage).to(device)
    optimizer = torch.optim.Adam(model.parameters(), lr=options.learning_rate)
    scheduler = make_scheduler(optimizer, options.epochs)
    start_epoch, step, wall_s = 0, 0, 0.0
    best_val, best_epoch = math.inf, 0

    if options.resume:
        ckpt = load_checkpoint(last_path, expected_config=config, expected_stage=options.stage)
        for name in ("epochs", "seed", "batch_size"):
            if ckpt.payload[name] != getattr(options, name):
                raise AgorpInputError(
                    f"{last_path}: the run was started with {name} = {ckpt.payload[name]!r}, "
                    f"resumed with {getattr(options, name)!r}"
                )
        load_state(model, ckpt.payload["model"], last_path)
        load_state(optimizer, ckpt.payload["optimizer"], last_path, "optimizer")
        load_state(scheduler, ckpt.payload["scheduler"], last_path, "scheduler")
        set_rng_state(ckpt.payload["rng"])
        start_epoch, step, wall_s = ckpt.epoch, ckpt.step, float(ckpt.payload["wall_s"])
        best_val = float(ckpt.payload["best_val_loss"])
        best_epoch = int(ckpt.payload["best_epoch"])
        log.truncate_after(start_epoch, step)
    else:
        if last_path.exists():
            raise AgorpInputError(
                f"{out}: already holds a run ({LAST}); pass --resume to continue it or choose another --out"
            )
        if options.init_temporal is not None:
            load_temporal_init(model, options.init_temporal)
        if options.init_model is not None:
            init = load_checkpoint(options.init_model)
            state = init.payload["model"]
            if options.stage == "temporal" and init.stage != "temporal":  # the temporal half of a full model
                state = {k[len("temporal.") :]: v for k, v in state.items() if k.startswith("temporal.")}
            state = {k: v.float() if v.is_floating_point() else v for k, v in state.items()}
            half = "" if options.stage == "temporal" else "temporal."  # the temporal half's key prefix
            if init.config.oatt.masked_joints != config.oatt.masked_joints:
                # another way of placing masked joints: the observation gate, which only "gated" has,
                # starts from its initial weights (or is left out)
                state = _initial_weights(state, model, f"{half}oatt.observation_gate.")
                print(
                    f"{options.init_model}: its OATT places masked joints "
                    f"{init.config.oatt.masked_joints!r}, this run {config.oatt.masked_joints!r}"
                )
            threshold = f"{half}oatt.embedding.threshold_logit"
            if init.config.oatt.threshold_init != config.oatt.threshold_init and threshold in state:
                # the run asks for another starting threshold than the initial model was trained from
                state = _initial_weights(state, model, threshold)
                theta = config.oatt.threshold_init
                print(f"{options.init_model}: the OATT's masking threshold starts at {theta:g}")
            if init.config.intention != config.intention:  # another TCN input: the TCN starts afresh
                state = _initial_weights(state, model, f"{half}tcn.")
                print(
                    f"{options.init_model}: its intention TCN differs ({init.config.intention}); "
                    "the TCN starts from its initial weights"
                )
            load_state(model, state, options.init_model)
        log.clear()
    info = {
        "config": config.to_dict(),
        "options": {
            k: (str(v) if isinstance(v, Path) else v)
            for k, v in dataclasses.asdict(options).items()
            if k != "config"
        },
        "image_size": list(image_size),
    }
    (out / RUN_INFO).write_text(json.dumps(info, indent=2), encoding="utf-8")

    step_fn = _StageStep(model, options, image_size, device)
    last_val = best_val
    for epoch in range(start_epoch, options.epochs):
        model.train()
        batches = _epoch_batches(options.seed, epoch, len(train_set), options.batch_size)
        loader = DataLoader(train_set, batch_sampler=batches, num_workers=options.workers, collate_fn=collate)
        lr = optimizer.param_groups[0]["lr"]
        totals, count = dict.fromkeys(TERM_KEYS, 0.0), 0
        bar = tqdm(
            loader, desc=f"epoch {epoch + 1}/{options.epochs}", disable=not options.progress, leave=False
        )
        for i, batch in enumerate(bar):
            started = time.perf_counter()
            if options.stage == "full" and i == 0:
                _check_image_size(batch, config)
            terms = step_fn(batch, np.random.default_rng([options.seed, TRAIN_EMULATOR_STREAM, epoch, i]))
            if not torch.isfinite(terms.total):
                raise FloatingPointError(
                    f"non-finite loss at epoch {epoch + 1}, step {step + 1}: {terms.as_floats()}"
                )
            optimizer.zero_grad(set_to_none=True)
            terms.total.backward()
            optimizer.step()
            step += 1
            wall_s += time.perf_counter() - started
            values = terms.as_floats()
            n = len(batches[i])
            for k in TERM_KEYS:
                totals[k] += values[k] * n
            count += n
            log.write(
                {"kind": "train", "epoch": epoch + 1, "step": step, **values, "lr": lr, "wall_s": wall_s}
            )
            bar.set_postfix(loss=f"{values['loss']:.4f}")
        bar.close()
        scheduler.step()
        started = time.perf_counter()
        val = _validate(step_fn, val_set, options)
        wall_s += time.perf_counter() - started
        metric = val if val is not None else _mean_terms(totals, count)
        last_val = metric["loss"]
        is_best = last_val < best_val
        if is_best:
            best_val, best_epoch = last_val, epoch + 1
        log.write(
            {
                "kind": "val" if val is not None else "train_epoch",
                "epoch": epoch + 1,
                "step": step,
                **metric,
                "lr": lr,
                "wall_s": wall_s,
                "best": is_best,
            }
        )
        payload = {
            "stage": options.stage,
            "config": config.to_dict(),
            "image_size": [int(image_size[0]), int(image_size[1])],
            "model": model.state_dict(),
            "optimizer": optimizer.state_dict(),
            "scheduler": scheduler.state_dict(),
            "epoch": epoch + 1,
            "step": step,
            "epochs": options.epochs,
            "seed": options.seed,
            "batch_size": options.batch_size,
            "wall_s": wall_s,
            "val_loss": last_val,
            "best_val_loss": best_val,
            "best_epoch": best_epoch,
            "rng": get_rng_state(),
        }
        save_checkpoint(last_path, payload)
        if is_best:
            tmp = best_path.with_name(BEST + ".tmp")
            shutil.copyfile(last_path, tmp)
            tmp.replace(best_path)
        if on_epoch is not None:
            on_epoch(epoch + 1, metric)
    return TrainResult(out, last_path, best_path, options.epochs, step, last_val, best_val, best_epoch)
