"""Inference-time ablations: a trained checkpoint with one component switched off, no retraining.

`ablate_checkpoint(src, dst, ablations)` builds the model of `with_ablations(config, ablations)`,
copies every parameter of the trained model that the ablated model still has (same name and
shape), and writes it as a full-stage checkpoint that `agorp eval --ablation NAME=dst` reads.
`no_spatial_attention`, `no_channel_attention` (the CMAG masks or channel weights are 1),
`no_oatt` (the single-frame peaks are the output) and `zero_mask` (masked OATT tokens carry zeros
instead of the learned [MASK] embedding) keep the shapes of every remaining layer; `rgb_only`
reshapes the CMAG layers and needs retraining (`agorp train --ablate SWITCH`), which is an
`AgorpInputError` here. What this measures is how much the *trained* model relies on
the component, not how well a model trained without it would do (the paper's Table III).

    python -m agorp.training.inference_ablation runs/full/best.pt runs/ablate/zero_mask.pt --ablate zero_mask
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agorp.errors import AgorpInputError
from agorp.model.checkpoint import build_stage_model, load_checkpoint, save_checkpoint
from agorp.model.config import ABLATIONS, with_ablations

__all__ = ["ablate_checkpoint"]


def ablate_checkpoint(src: Path | str, dst: Path | str, ablations: tuple[str, ...]) -> list[str]:
    """Write `dst`: the full-stage checkpoint `src` with `ablations` switched on; returns the names
    of the trained parameters the ablated model dropped."""
    checkpoint = load_checkpoint(src, expected_stage="full")
    unknown = [a for a in ablations if a not in ABLATIONS]
    if unknown or not ablations:
        raise AgorpInputError(f"ablations: expected one or more of {list(ABLATIONS)}, got {list(ablations)}")
    config = with_ablations(checkpoint.config, ablations)
    model = build_stage_model(config, "full")
    trained = checkpoint.payload["model"]
    target = model.state_dict()
    dropped = [k for k in trained if k not in target]
    for name, value in target.items():
        if name not in trained or tuple(trained[name].shape) != tuple(value.shape):
            raise AgorpInputError(
                f"{src}: the ablated model's parameter {name!r} has no trained counterpart of shape "
                f"{tuple(value.shape)}; this switch needs retraining (agorp train --ablate)"
            )
        target[name] = trained[name]
    model.load_state_dict(target)
    payload = dict(checkpoint.payload)
    payload.update(
        config=config.to_dict(),
        model=model.state_dict(),
        optimizer={},
        scheduler={},
        derived_from={"checkpoint": str(src), "inference_ablation": list(ablations), "dropped": dropped},
    )
    save_checkpoint(Path(dst), payload)
    return dropped


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("src", help="trained full-stage checkpoint")
    parser.add_argument("dst", help="ablated checkpoint to write")
    parser.add_argument("--ablate", action="append", required=True, choices=ABLATIONS)
    args = parser.parse_args(argv)
    Path(args.dst).parent.mkdir(parents=True, exist_ok=True)
    dropped = ablate_checkpoint(args.src, args.dst, tuple(args.ablate))
    print(f"wrote {args.dst} ({'+'.join(args.ablate)}; dropped {len(dropped)} trained tensors)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
