"""Release a trained checkpoint for shipping: model weights only, stored as float16.

`release_checkpoint(src, dst)` keeps what inference needs (config, stage, image size, the model's
state dict cast to float16, the training bookkeeping for provenance) and drops the optimizer,
scheduler and RNG states, so the `cpu` model ships at about 12 MB instead of 70 MB. Loading casts
the weights back to float32 (`load_state_dict` copies into the model's parameters); the
evaluation quoted in the README is of the released file, not of the training checkpoint.
``--detector-threshold`` stores the person detector's score threshold (top-down configs);
``--detector-from`` takes the person detector (weights and config) of another top-down checkpoint;
``--image-from`` the single-frame image half (both streams, the gates, the occlusion and heatmap
heads) of another checkpoint of the same image config, such as a crop stage fine-tuned further.
``--kept-joints`` stores an inference choice of the OATT (``OattConfig.kept_joints``, made on the
validation split) in the released config, so the shipped file runs as it was evaluated;
``--flip-test`` likewise the image stage's mirrored second look (``AgorpConfig.flip_test``).
``--oatt-from`` takes the OATT alone (weights and config) of a temporal-stage checkpoint, keeping
the model's intention TCN (``--temporal-from`` replaces both).

    python -m agorp.training.release runs/full/best.pt agorp/weights/agorp_cpu.pt
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import torch

from agorp.errors import AgorpInputError
from agorp.model.checkpoint import load_checkpoint, save_checkpoint
from agorp.model.config import KEPT_JOINTS, AgorpConfig, with_oatt

__all__ = ["release_checkpoint"]


def release_checkpoint(
    src: Path | str,
    dst: Path | str,
    *,
    note: str = "",
    kept_joints: str | None = None,
    detector_threshold: float | None = None,
    temporal_from: Path | str | None = None,
    oatt_from: Path | str | None = None,
    canonical_focal: float | None = None,
    intention_from: Path | str | None = None,
    detector_from: Path | str | None = None,
    image_from: Path | str | None = None,
    flip_test: bool | None = None,
) -> int:
    """Write the inference-only float16 copy of checkpoint `src` to `dst`; returns its size [bytes].

    `kept_joints` ("refine" / "pass"), when given, replaces the config's OATT inference choice;
    `detector_threshold` the person detector's score threshold (top-down configs);
    `temporal_from` a temporal-stage checkpoint whose OATT + TCN replace the model's;
    `oatt_from` a temporal-stage checkpoint whose OATT (weights and config) replaces the model's,
    the TCN kept;
    `canonical_focal` the OATT's canonical camera (``OattConfig.canonical_focal``);
    `intention_from` an intention-stage checkpoint (``agorp.training.intention_stage``) whose
    TCN and its config replace the model's;
    `detector_from` a top-down checkpoint whose person detector (weights and config, its
    threshold unless `detector_threshold` is given) replaces the model's;
    `image_from` a checkpoint whose image half (every weight outside the person detector and
    the temporal half) replaces the model's; its image config must be the model's;
    `flip_test`, when given, the config's ``flip_test``.
    """
    checkpoint = load_checkpoint(src)
    payload = dict(checkpoint.payload)
    config = checkpoint.config
    state = dict(checkpoint.payload["model"])
    if detector_from is not None:
        config, state = _with_detector_of(detector_from, src, config, state)
        payload["detector_from"] = str(detector_from)
    if image_from is not None:
        state = _with_image_half_of(image_from, src, config, state)
        payload["image_from"] = str(image_from)
    if detector_threshold is not None:
        if config.detector is None:
            raise AgorpInputError(
                f"{src}: config {config.name!r} has no person detector to set a threshold of"
            )
        config = dataclasses.replace(
            config, detector=dataclasses.replace(config.detector, threshold=detector_threshold)
        )
    if temporal_from is not None:
        temporal = load_checkpoint(temporal_from, expected_stage="temporal")
        _require_same_fields(temporal_from, temporal.config, src, config, _TEMPORAL_CONFIG)
        # the temporal half comes whole: its OATT settings and TCN input with its weights
        config = dataclasses.replace(config, oatt=temporal.config.oatt, intention=temporal.config.intention)
        state = _replaced(
            state, "temporal.", {f"temporal.{k}": v for k, v in temporal.payload["model"].items()}
        )
        payload["temporal_from"] = str(temporal_from)
    if oatt_from is not None:
        temporal = load_checkpoint(oatt_from, expected_stage="temporal")
        _require_same_fields(oatt_from, temporal.config, src, config, _TEMPORAL_CONFIG)
        config = dataclasses.replace(config, oatt=temporal.config.oatt)
        oatt = {f"temporal.{k}": v for k, v in temporal.payload["model"].items() if k.startswith("oatt.")}
        state = _replaced(state, "temporal.oatt.", oatt)
        payload["oatt_from"] = str(oatt_from)
    if intention_from is not None:
        from agorp.training.intention_stage import load_intention

        intention, tcn = load_intention(intention_from)
        prefix = "temporal.tcn." if any(k.startswith("temporal.") for k in state) else "tcn."
        state = _replaced(state, prefix, {prefix + k: v for k, v in tcn.items()})
        config = dataclasses.replace(config, intention=intention)
        payload["intention_from"] = str(intention_from)
    if kept_joints is not None:
        config = with_oatt(config, kept_joints=kept_joints)
    if canonical_focal is not None:
        config = with_oatt(config, canonical_focal=canonical_focal)
    if flip_test is not None:
        config = dataclasses.replace(config, flip_test=flip_test)
    payload["config"] = config.to_dict()
    payload.update(
        model={k: v.half() if torch.is_floating_point(v) else v for k, v in state.items()},
        optimizer={},
        scheduler={},
        rng={},
        released_from={  # a re-release keeps the provenance of the release it came from
            "checkpoint": str(src),
            "dtype": "float16",
            "note": note,
            "previous": checkpoint.payload.get("released_from"),
        },
    )
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint(dst, payload)
    return dst.stat().st_size


def _replaced(
    state: dict[str, torch.Tensor], prefix: str, weights: dict[str, torch.Tensor]
) -> dict[str, torch.Tensor]:
    """`state` without its entries under `prefix`, then `weights` (full state names)."""
    return {k: v for k, v in state.items() if not k.startswith(prefix)} | weights


def _with_detector_of(
    detector_from: Path | str, src: Path | str, config: AgorpConfig, state: dict[str, torch.Tensor]
) -> tuple[AgorpConfig, dict[str, torch.Tensor]]:
    """`config` and `state` with the person detector of checkpoint `detector_from`: its
    weights and its whole detector config (width, threshold), which go together."""
    donor = load_checkpoint(detector_from)
    if config.detector is None or donor.config.detector is None:
        which = src if config.detector is None else detector_from
        raise AgorpInputError(f"{which}: its config has no person detector (a top-down config is needed)")
    prefix = "person_detector."
    weights = {k: v for k, v in donor.payload["model"].items() if k.startswith(prefix)}
    if donor.stage not in ("full", "detector") or not weights:  # a crop stage's detector is untrained
        raise AgorpInputError(
            f"{detector_from}: a {donor.stage!r}-stage checkpoint without person-detector weights "
            "(one written by `agorp train --stage detector` or a released top-down model is needed)"
        )
    return dataclasses.replace(config, detector=donor.config.detector), _replaced(state, prefix, weights)


_NOT_IMAGE = ("person_detector.", "temporal.")  # state prefixes outside the image half
# config fields a donor of the image half / of the temporal half must share with the model
_IMAGE_CONFIG = ("image_height", "image_width", "rgb_backbone", "depth", "heads", "rgb_only")
_TEMPORAL_CONFIG = ("sequence_length", "no_oatt", "zero_mask", "rgb_only")


def _require_same_fields(donor_path, donor_config: AgorpConfig, src, config: AgorpConfig, names) -> None:
    """Raise AgorpInputError naming the first of the config fields `names` where the donor's
    config differs from the model's."""
    for name in names:
        if getattr(donor_config, name) != getattr(config, name):
            raise AgorpInputError(
                f"{donor_path}: its config field {name!r} differs from {src}'s "
                f"({getattr(donor_config, name)!r} against {getattr(config, name)!r})"
            )


def _with_image_half_of(
    image_from: Path | str, src: Path | str, config: AgorpConfig, state: dict[str, torch.Tensor]
) -> dict[str, torch.Tensor]:
    """`state` with the image half (every weight outside `_NOT_IMAGE`) of checkpoint `image_from`,
    whose image config (`_IMAGE_CONFIG`) must be `config`'s."""
    donor = load_checkpoint(image_from)
    if donor.stage == "temporal":
        raise AgorpInputError(f"{image_from}: a temporal-stage checkpoint has no image half")
    _require_same_fields(image_from, donor.config, src, config, _IMAGE_CONFIG)
    image = {k: v for k, v in donor.payload["model"].items() if not k.startswith(_NOT_IMAGE)}
    ours = {k for k in state if not k.startswith(_NOT_IMAGE)}
    if set(image) != ours:
        raise AgorpInputError(
            f"{image_from}: its image half has other weights than {src}'s "
            f"(missing {sorted(ours - set(image))[:3]}, extra {sorted(set(image) - ours)[:3]})"
        )
    return {k: v for k, v in state.items() if k.startswith(_NOT_IMAGE)} | image


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("src", help="checkpoint written by agorp train")
    parser.add_argument("dst", help="released checkpoint to write")
    parser.add_argument("--note", default="", help="free text stored with the weights (e.g. the command)")
    parser.add_argument(
        "--kept-joints",
        choices=KEPT_JOINTS,
        default=None,
        help="store this OATT kept_joints choice in the config",
    )
    parser.add_argument(
        "--detector-threshold",
        type=float,
        default=None,
        help="store this person-detector score threshold in the config (chosen on val for F1)",
    )
    parser.add_argument(
        "--temporal-from",
        default=None,
        help="a temporal-stage checkpoint whose OATT + TCN replace the model's",
    )
    parser.add_argument(
        "--oatt-from",
        default=None,
        help="a temporal-stage checkpoint whose OATT (weights and config) replaces the model's, "
        "its intention TCN kept",
    )
    parser.add_argument(
        "--canonical-focal",
        type=float,
        default=None,
        help="the temporal half sees every camera zoomed to this focal length / image height "
        "(OattConfig.canonical_focal; e.g. the training cameras' median)",
    )
    parser.add_argument(
        "--intention-from",
        default=None,
        help="an intention-stage checkpoint (agorp train-intention) whose TCN replaces the model's",
    )
    parser.add_argument(
        "--detector-from",
        default=None,
        help="a top-down checkpoint whose person detector (weights and config) replaces the model's",
    )
    parser.add_argument(
        "--image-from",
        default=None,
        help="a checkpoint whose image half (streams, gates, heads) replaces the model's",
    )
    parser.add_argument(
        "--flip-test",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="store whether the image stage averages with its mirrored input (AgorpConfig.flip_test)",
    )
    args = parser.parse_args(argv)
    try:
        size = release_checkpoint(
            args.src,
            args.dst,
            note=args.note,
            kept_joints=args.kept_joints,
            detector_threshold=args.detector_threshold,
            temporal_from=args.temporal_from,
            oatt_from=args.oatt_from,
            canonical_focal=args.canonical_focal,
            intention_from=args.intention_from,
            detector_from=args.detector_from,
            image_from=args.image_from,
            flip_test=args.flip_test,
        )
    except AgorpInputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {args.dst} ({size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
