"""``agorp train``: train the AGORP model (full stage) or its OATT + TCN alone (temporal stage).

    agorp train --data DIR --config cpu --epochs 80 --out runs/temporal --stage temporal
    agorp train --data DIR --config cpu --epochs 80 --out runs/full --init-temporal runs/temporal/best.pt
    agorp train --data DIR --config cpu --epochs 80 --out runs/full --resume

Writes ``last.pt`` (every epoch), ``best.pt`` (lowest validation loss), ``metrics.jsonl`` and
``run.json`` in ``--out`` (see ``agorp.training.trainer``). Torch is imported inside the command.
"""

from __future__ import annotations

import argparse
import dataclasses

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    import torch

    from agorp.model.config import get_config, with_oatt
    from agorp.training.datasets import open_datasets
    from agorp.training.depth_corruption import DepthCorruption
    from agorp.training.trainer import DEFAULT_BATCH_SIZE, TrainOptions, train

    if args.threads is not None:
        torch.set_num_threads(args.threads)
    config = get_config(args.config, tuple(args.ablate or ()))
    if args.masked_joints is not None:
        config = with_oatt(config, masked_joints=args.masked_joints)
    if args.canonical_focal is not None:
        config = with_oatt(config, canonical_focal=args.canonical_focal)
    if args.mask_threshold is not None:
        config = with_oatt(config, threshold_init=args.mask_threshold)
    if args.intention_frame is not None:
        config = dataclasses.replace(
            config, intention=dataclasses.replace(config.intention, frame=args.intention_frame)
        )
    batch_size = args.batch_size if args.batch_size is not None else DEFAULT_BATCH_SIZE[args.stage]
    options = TrainOptions(
        config=config,
        out_dir=args.out,
        epochs=args.epochs,
        stage=args.stage,
        seed=args.seed,
        batch_size=batch_size,
        learning_rate=args.lr,
        resume=args.resume,
        init_temporal=args.init_temporal,
        init_model=args.init_model,
        detections=args.detections,
        depth_corruption=DepthCorruption() if args.depth_corruption else None,
        device=args.device,
        workers=args.workers,
        progress=not args.no_progress,
        val_max_batches=args.val_max_batches,
    )
    train_set, val_set, image_size = open_datasets(args.data, args.stage, config, args.window_stride)
    print(
        f"training {args.stage} stage of config {config.name!r}: {len(train_set)} train / "
        f"{len(val_set)} val windows, {args.epochs} epochs, batch {batch_size}, seed {args.seed}, "
        f"{torch.get_num_threads()} threads, device {args.device}"
    )

    def report(epoch: int, terms: dict[str, float]) -> None:
        print(
            f"epoch {epoch}/{args.epochs}: loss {terms['loss']:.4f} (kp {terms['l_kp']:.4f}, "
            f"occ {terms['l_occ']:.4f}, temp {terms['l_temp']:.4f}, int {terms['l_int']:.4f})",
            flush=True,
        )

    result = train(options, train_set, val_set, image_size, on_epoch=report)
    print(
        f"done: {result.steps} steps; best validation loss {result.best_val_loss:.4f} at epoch "
        f"{result.best_epoch}; wrote {result.last_checkpoint} and {result.best_checkpoint}"
    )
    return 0


def register(subparsers) -> None:
    """Add ``agorp train`` to an argparse subparsers action."""
    from agorp.model.config import ABLATIONS, CONFIGS, INTENTION_FRAMES, MASKED_JOINTS

    p = subparsers.add_parser(
        "train",
        help="train the AGORP perception model",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--data",
        required=True,
        nargs="+",
        help="dataset directory written by agorp datagen (several: their splits are concatenated)",
    )
    p.add_argument(
        "--config", default="cpu", choices=sorted(CONFIGS), help="model configuration (default cpu)"
    )
    p.add_argument(
        "--ablate",
        action="append",
        choices=ABLATIONS,
        metavar="SWITCH",
        help=f"turn an ablation switch on (repeatable): {', '.join(ABLATIONS)}",
    )
    p.add_argument(
        "--masked-joints",
        choices=MASKED_JOINTS,
        default=None,
        help="how the OATT places masked joints: absolute regression (the config's default), "
        "from_last_kept (the joint's newest kept observation in the window plus a learned displacement) "
        "or gated (a learned blend of the masked observation and the absolute regression)",
    )
    p.add_argument(
        "--mask-threshold",
        type=float,
        default=None,
        help="the OATT's initial confidence threshold theta below which a joint is masked "
        "(OattConfig.threshold_init, default 0.3; learned in training); with --init-model it "
        "replaces the initial model's learned one",
    )
    p.add_argument(
        "--canonical-focal",
        type=float,
        default=None,
        help="the temporal half sees every camera zoomed to this focal length / image height "
        "(OattConfig.canonical_focal; needs each window's K)",
    )
    p.add_argument(
        "--intention-frame",
        choices=INTENTION_FRAMES,
        default=None,
        help="what the intention TCN reads: camera (image coordinates and depth, the config's default) "
        "or robot_base (the joints in the robot base frame relative to the person's hip and heading, "
        "with the base's position seen from the person; needs each frame's calibration)",
    )
    p.add_argument(
        "--depth-corruption",
        action="store_true",
        help="temporal stage: corrupt measured joint depths in training windows (occluders in front, "
        "background behind, dropouts; agorp.training.depth_corruption)",
    )
    p.add_argument("--epochs", type=int, required=True, help="epochs in the whole run")
    p.add_argument("--out", required=True, help="run directory (checkpoints, metrics.jsonl)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last.pt")
    p.add_argument(
        "--stage",
        choices=("full", "crop", "detector", "temporal"),
        default="full",
        help="full: the whole model on images; crop: its single-frame half on person crops "
        "(top-down, with --config crop); detector: its person detector; "
        "temporal: OATT + TCN on emulated detections",
    )
    p.add_argument(
        "--init-temporal",
        default=None,
        metavar="PATH",
        help="full or crop stage: start OATT + TCN from a temporal-stage checkpoint",
    )
    p.add_argument(
        "--init-model",
        default=None,
        metavar="PATH",
        help="start the model from this checkpoint's weights (a temporal run: its temporal half)",
    )
    p.add_argument(
        "--detections",
        default=None,
        metavar="FILE",
        help="temporal stage: train on a detector's stored outputs "
        "(python -m agorp.training.file_detections) instead of the emulator",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seed of initialisation, data order, dropout, emulator"
    )
    p.add_argument(
        "--batch-size",
        type=int,
        default=None,
        help="windows of T frames per step (default: 2 full, 32 temporal)",
    )
    p.add_argument("--lr", type=float, default=1e-4, help="Adam's initial learning rate (default 1e-4)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's choice)")
    p.add_argument("--device", default="cpu", help="torch device (default cpu)")
    p.add_argument("--workers", type=int, default=0, help="data-loading worker processes (default 0)")
    p.add_argument(
        "--window-stride", type=int, default=None, help="frames between window starts (dataset default)"
    )
    p.add_argument("--val-max-batches", type=int, default=None, help="validate on at most this many batches")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)
