"""What bounds the intention TCN on the pipeline's skeletons: the same TCN, trained and tested on
the pipeline's joints with one part of their error removed at a time.

The intention stage (``agorp.training.intention_stage``) reaches about a third of what the same
TCN reaches on the true joints. This measures where the rest goes. Each *condition* replaces the
recovered joints of every split (train, val, test alike) before the TCN sees them:

- ``pipeline``: the recovered joints as delivered (what the stage trains on);
- ``unsure joints' errors only``: the true joint wherever the crop's confidence is at least
  ``confident`` on a detected frame, the recovered one elsewhere;
- ``confident joints' errors only``: the recovered joint only there, the true one elsewhere;
- ``no range error``: each recovered joint moved along its camera ray to the true joint's range
  (what is left: the error across the ray, the image's 2-D error);
- ``no direction error``: the true joint's ray at the recovered joint's range (what is left: the
  error in depth);
- ``true joints``: the ground truth (the reference of the issue: 75 % with the robot's position).

Every condition trains a fresh TCN of the stage's architecture and features, exactly as the stage
does (``intention_stage.train_epoch``: the split's own training sequences plus ``synthetic``
motions carrying the condition's own error sequences), keeps the epoch of the best validation
accuracy, and reports the test split's accuracy and macro-F1 at that epoch (8-frame windows, the
newest frame's label). Results go to ``OUT/results.json`` as each condition finishes (a rerun
skips the finished ones) and ``OUT/table.md``.

    python -m agorp.training.intention_bound --checkpoint agorp/weights/agorp_cpu_topdown.pt \\
        --data data/img16k --out runs/intention_bound [--epochs 12 --synthetic 6000]

(the stage's other settings, ``IntentionStageOptions``, as the stage's defaults).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from agorp.errors import AgorpInputError
from agorp.estimate import NUM_INTENTIONS
from agorp.training.intention_stage import IntentionStageOptions

__all__ = ["CONDITIONS", "condition_joints", "intention_bound"]

CONDITIONS = (
    "pipeline",
    "unsure joints' errors only",
    "confident joints' errors only",
    "no range error",
    "no direction error",
    "true joints",
)


def condition_joints(name: str, split: dict[str, np.ndarray], confident: float) -> np.ndarray:
    """The joints (S, L, 17, 3) [m, robot base frame] the TCN reads under condition ``name``, from
    a split's pipeline sequences (``intention_stage.pipeline_sequences``)."""
    recovered, true = split["recovered"], split["true"]
    if name == "pipeline":
        return recovered
    if name == "true joints":
        return true
    if name in ("unsure joints' errors only", "confident joints' errors only"):
        sure = (split["confidence"] >= confident) & split["detected"][..., None]
        keep = ~sure if name.startswith("unsure") else sure
        return np.where(keep[..., None], recovered, true)
    if name in ("no range error", "no direction error"):
        camera = split["camera_m"][:, :, None]  # (S, L, 1, 3)
        ray, true_ray = recovered - camera, true - camera
        length, true_length = np.linalg.norm(ray, axis=-1), np.linalg.norm(true_ray, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            if name == "no range error":
                moved = camera + ray * (true_length / length)[..., None]
            else:
                moved = camera + true_ray * (length / true_length)[..., None]
        return np.where(np.isfinite(moved), moved, recovered).astype(recovered.dtype)
    raise ValueError(f"unknown condition {name!r}; known: {', '.join(CONDITIONS)}")


def _measure(
    name: str,
    splits: dict,
    synthetic,
    options: IntentionStageOptions,
    test_split: str,
    confident: float,
    loaded,
) -> dict:
    """Train one condition's TCN (the kernel, dilations and window of the ``loaded`` checkpoint) on
    the split's and the ``synthetic`` (joints, labels) sequences; its test accuracy and macro-F1 [%]
    at the best validation epoch."""
    from agorp.evaluation.intention_metrics import intention_metrics
    from agorp.training.intention_stage import new_tcn, train_epoch, windowed_probabilities

    train, val, test = (splits[k] for k in ("train", "val", test_split))
    window = loaded.config.sequence_length
    joints = {k: torch.from_numpy(condition_joints(name, s, confident)) for k, s in splits.items()}
    real = (
        joints["train"].repeat(options.real_weight, 1, 1, 1),
        torch.from_numpy(train["labels"]).repeat(options.real_weight, 1),
    )
    residuals = joints["train"] - torch.from_numpy(train["true"])
    _, tcn, optimizer, scheduler = new_tcn(options, loaded.config.intention)

    def scores(split_name: str, labels: np.ndarray):
        probs = windowed_probabilities(tcn, joints[split_name], window).reshape(-1, NUM_INTENTIONS)
        return intention_metrics(labels.reshape(-1), probs.numpy())

    best = {"val_accuracy": -1.0}
    t0 = time.perf_counter()
    for epoch in range(options.epochs):
        g = torch.Generator().manual_seed(options.seed * 1_000_003 + epoch)
        train_epoch(tcn, optimizer, real, synthetic, residuals, g, options.batch_size)
        scheduler.step()
        v = scores("val", val["labels"])
        if 100 * v.accuracy > best["val_accuracy"]:
            t = scores(test_split, test["labels"])
            best = {
                "val_accuracy": 100 * v.accuracy,
                "epoch": epoch + 1,
                "test_accuracy": 100 * t.accuracy,
                "test_macro_f1": 100 * t.macro_f1,
            }
    return {**best, "wall_s": time.perf_counter() - t0}


def intention_bound(
    options: IntentionStageOptions, test_split: str = "test", confident: float = 0.5, log=print
) -> dict[str, dict]:
    """Measure every condition not yet in ``OUT/results.json`` (``options``: the intention stage's
    training, ``out`` the results folder; ``test_split`` the split reported; ``confident`` the
    confidence from which a joint counts as confident); returns all results by condition."""
    from agorp.training.intention_stage import cached_pipeline_splits, stage_synthetic

    out = Path(options.out)
    out.mkdir(parents=True, exist_ok=True)
    names = tuple(dict.fromkeys(("train", "val", test_split)))  # the test split may be val
    loaded, splits = cached_pipeline_splits(options.checkpoint, options.data, out, names, log)
    results_path = out / "results.json"
    results = json.loads(results_path.read_text()) if results_path.is_file() else {}
    synthetic = None
    for name in CONDITIONS:
        if name in results:
            continue
        if synthetic is None:  # the same motions for every condition
            synthetic = stage_synthetic(options, splits["train"])
        results[name] = _measure(name, splits, synthetic, options, test_split, confident, loaded)
        r = results[name]
        log(
            f"{name}: test accuracy {r['test_accuracy']:.1f} %, macro-F1 {r['test_macro_f1']:.1f} % "
            f"(val {r['val_accuracy']:.1f} % at epoch {r['epoch']}, {r['wall_s']:.0f} s)"
        )
        tmp = results_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(results, indent=1))
        tmp.replace(results_path)
    lines = [
        f"| condition ({test_split} split, {len(splits[test_split]['labels'])} sequences) "
        "| accuracy [%] | macro-F1 [%] | val accuracy [%] (epoch) |",
        "|---|---:|---:|---:|",
    ]
    for name in CONDITIONS:
        r = results[name]
        accuracy, f1, val = r["test_accuracy"], r["test_macro_f1"], r["val_accuracy"]
        lines.append(f"| {name} | {accuracy:.1f} | {f1:.1f} | {val:.1f} ({r['epoch']}) |")
    (out / "table.md").write_text("\n".join(lines) + "\n")
    log("\n".join(lines))
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", required=True)
    parser.add_argument("--data", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--test-split", default="test")
    parser.add_argument("--epochs", type=int, default=12)
    parser.add_argument("--synthetic", type=int, default=6000)
    parser.add_argument("--confident", type=float, default=0.5)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    try:
        options = IntentionStageOptions(
            checkpoint=args.checkpoint,
            data=args.data,
            out=args.out,
            epochs=args.epochs,
            synthetic=args.synthetic,
        )
        intention_bound(options, args.test_split, args.confident)
    except AgorpInputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
