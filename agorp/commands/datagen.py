"""``agorp datagen``: render the synthetic occluded RGB-D dataset (docs/dataset-format.md)."""

from __future__ import annotations

import argparse
import os

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    from agorp.datagen.config import GenerationConfig
    from agorp.datagen.driver import generate_dataset

    config = GenerationConfig.from_frames(
        args.frames,
        sequence_length=args.sequence_length,
        seed=args.seed,
        width=args.width,
        height=args.height,
        rate_hz=args.rate_hz,
        keypoints_only=args.keypoints_only,
        val_fraction=args.val_fraction,
        test_fraction=args.test_fraction,
        fovy_min_deg=args.fovy_deg[0],
        fovy_max_deg=args.fovy_deg[1],
        occlusion_profile=args.occlusion_profile,
    )
    _say_empty_splits(config)
    report = generate_dataset(args.out, config, workers=args.workers, progress=not args.no_progress)
    total = max(1, report.num_frames)
    mode = "keypoints only" if config.keypoints_only else f"{config.width}x{config.height} RGB-D"
    print(
        f"{report.out_dir}: {report.num_frames} frames ({config.num_sequences} sequences of "
        f"{config.sequence_length} at {config.rate_hz:g} Hz, {mode}); generated {report.frames_generated} "
        f"in {report.seconds:.1f} s: {report.frames_per_s:.1f} frames/s with {report.workers} worker(s)"
    )
    print(
        "severity: "
        + ", ".join(f"{b} {n} ({100.0 * n / total:.1f} %)" for b, n in report.severity_histogram.items())
    )
    print(f"disk: {report.disk_bytes / 1e6:.1f} MB ({report.disk_bytes / total / 1e3:.1f} kB per frame)")
    return 0


def _say_empty_splits(config) -> None:
    """One line on stderr when the frame count leaves a split empty, with the count that fills them."""
    import sys

    from agorp.datagen.splits import assign_splits

    def empty(num_sequences: int) -> list[str]:
        splits = assign_splits(config.seed, num_sequences, config.val_fraction, config.test_fraction)
        wanted = {"train": True, "val": config.val_fraction > 0.0, "test": config.test_fraction > 0.0}
        return [name for name, ids in splits.items() if wanted[name] and not ids]

    missing = empty(config.num_sequences)
    if not missing:
        return
    needed = config.num_sequences + 1
    while empty(needed):
        needed += 1
    frames = needed * config.sequence_length
    print(
        f"agorp datagen: note: {config.num_sequences} sequence(s) of {config.sequence_length} frames leave "
        f"the {' and '.join(missing)} split{'s' if len(missing) > 1 else ''} empty (agorp eval "
        f"refuses an empty split); --frames {frames} ({needed} sequences) gives every split at least one",
        file=sys.stderr,
    )


def register(subparsers) -> None:
    """Add the ``datagen`` subcommand."""
    p = subparsers.add_parser(
        "datagen",
        help="render the synthetic occluded RGB-D dataset (COCO keypoints, masks, intentions)",
        description=(
            "Render the mannequin performing the 12 intentions near the Panda, partly hidden by furniture, "
            "glass, the robot and a second person, as sequences of RGB, depth, occlusion and visible masks "
            "with COCO keypoint annotations. Re-running the same command resumes an interrupted run."
        ),
    )
    p.add_argument(
        "--out", required=True, help="dataset directory (created; resumed if it holds this dataset)"
    )
    p.add_argument(
        "--frames", type=int, required=True, help="frames to generate (rounded up to whole sequences)"
    )
    p.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    p.add_argument(
        "--fovy-deg",
        type=float,
        nargs=2,
        default=(42.0, 62.0),
        metavar=("MIN", "MAX"),
        help="range of the cameras' vertical field of view [deg] (default 42 62)",
    )
    p.add_argument("--width", type=int, default=640, help="image width [px] (default 640)")
    p.add_argument("--height", type=int, default=480, help="image height [px] (default 480)")
    p.add_argument("--sequence-length", type=int, default=16, help="frames per sequence, >= 8 (default 16)")
    p.add_argument("--rate-hz", type=float, default=15.0, help="frame rate in a sequence [Hz] (default 15)")
    p.add_argument(
        "--occlusion-profile",
        choices=("constant", "onset"),
        default="constant",
        help="constant: each sequence aims at one severity bucket throughout (default); onset: each "
        "starts with the target in view (8 frames) and ends with it hidden behind a person who walks "
        "onto the line of sight (needs --sequence-length >= 16)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=max(1, min(4, os.cpu_count() or 1)),
        help="worker processes (default min(4, cpu count))",
    )
    p.add_argument(
        "--keypoints-only",
        action="store_true",
        help="write only the annotation JSON (no images): fast, for training the temporal models",
    )
    p.add_argument("--val-fraction", type=float, default=0.1, help="share of sequences for val (default 0.1)")
    p.add_argument(
        "--test-fraction", type=float, default=0.1, help="share of sequences for test (default 0.1)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)
