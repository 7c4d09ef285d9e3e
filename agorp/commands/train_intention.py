"""``agorp train-intention``: train the intention TCN on the top-down pipeline's own skeletons.

    agorp train-intention --checkpoint agorp/weights/agorp_cpu_topdown.pt --data data/img_wide2 \\
        --out runs/intention
    agorp train-intention ... --out runs/intention --resume
    python -m agorp.training.release agorp/weights/agorp_cpu_topdown.pt OUT.pt \\
        --intention-from runs/intention/best.pt

Writes ``pipeline_train.npz`` / ``pipeline_val.npz`` (the pipeline's skeletons, cached),
``last.pt`` (every epoch), ``best.pt`` (best validation accuracy) and ``metrics.jsonl`` in
``--out`` (see ``agorp.training.intention_stage``). Torch is imported inside the command.
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    import torch

    from agorp.training.intention_stage import IntentionStageOptions, train_intention

    torch.set_num_threads(args.threads)
    options = IntentionStageOptions(
        checkpoint=Path(args.checkpoint),
        data=Path(args.data),
        out=Path(args.out),
        epochs=args.epochs,
        seed=args.seed,
        synthetic=args.synthetic,
        resume=args.resume,
    )
    best = train_intention(options, log=lambda line: print(line, flush=True))
    print(
        f"done: best validation accuracy {best['accuracy']:.1f} %, macro-F1 {best['macro_f1']:.1f} %; "
        f"wrote {options.out / 'best.pt'}"
    )
    return 0


def register(subparsers) -> None:
    """Add ``agorp train-intention`` to an argparse subparsers action."""
    p = subparsers.add_parser(
        "train-intention",
        help="train the intention TCN on the top-down pipeline's skeletons",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--checkpoint", required=True, help="top-down checkpoint whose pipeline recovers the skeletons"
    )
    p.add_argument(
        "--data", required=True, help="dataset directory (agorp datagen) with train and val splits"
    )
    p.add_argument("--out", required=True, help="run folder")
    p.add_argument("--epochs", type=int, default=20, help="epochs (default 20)")
    p.add_argument("--synthetic", type=int, default=10000, help="synthetic motion sequences (default 10000)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (default 1)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last.pt")
    p.set_defaults(func=_run)
