"""``agorp budget``: parameters, FLOPs, bytes, CPU latency and Jetson AGX Orin estimate per stage.

    agorp budget --config paper --threads 1 --out agorp/budget/orin_paper_budget.json
    agorp budget --config cpu --checkpoint runs/cpu/best.pt --threads 2 --out budget_cpu.json

Writes the budget JSON (``agorp.budget.budget`` documents every field; ``agorp.budget.load_budget``
reads it back): per stage ``params``, ``flops``, ``bytes``, ``cpu_latency_s`` (median and p90
over ``--repeats`` calls after ``--warmup`` untimed ones, ``--threads`` torch threads) and
``orin_estimate_s`` (roofline, an estimate), and the top-level ``perception_latency_s`` for the
control loop: the Orin estimate of one frame end to end (image model + temporal model + pre/post
allowance) rounded up to ``--granularity-s``, plus the camera allowance; ``"estimate": true``.
The weights do not change the counts: without ``--checkpoint`` the model is randomly initialised.
"""

from __future__ import annotations

import argparse
import shlex

from agorp.files import write_text_atomically

__all__ = ["register"]


# the options written into the budget's command only where they differ from these, their defaults
OPTION_DEFAULTS = {
    "compute_efficiency": 0.15,
    "bandwidth_efficiency": 0.6,
    "prepost_allowance_s": 0.010,
    "camera_allowance_s": 0.070,
    "granularity_s": 0.005,
    "seed": 0,
    "people": 1,
    "camera_size": (480, 640),
}


def _command(args: argparse.Namespace, config_name: str) -> str:
    parts = ["agorp", "budget", "--config", config_name]
    for ablation in args.ablate or []:
        parts += ["--ablate", ablation]
    if args.checkpoint:
        parts += ["--checkpoint", args.checkpoint]
    parts += ["--threads", str(args.threads), "--repeats", str(args.repeats), "--warmup", str(args.warmup)]
    if args.no_timing:
        parts.append("--no-timing")
    for name, default in OPTION_DEFAULTS.items():
        value = getattr(args, name)
        value = tuple(value) if isinstance(value, list) else value  # nargs options parse to lists
        if value != default:
            values = value if isinstance(value, tuple) else (value,)
            parts += ["--" + name.replace("_", "-"), *(str(v) for v in values)]
    return shlex.join([*parts, "--out", args.out])


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value * 1e3:.2f}"


def _print_table(doc: dict) -> None:
    rows = doc["stages"]
    print(
        f"{'stage':15s} {'params':>10s} {'GFLOPs':>9s} {'MB (FP16)':>10s} {'CPU med ms':>11s} "
        f"{'CPU p90 ms':>11s} {'Orin est ms':>12s}  bound"
    )
    for r in rows:
        cpu = r["cpu_latency_s"] or {}
        print(
            f"{r['name']:15s} {r['params']:10d} {r['flops'] / 1e9:9.3f} {r['bytes']['total'] / 1e6:10.2f} "
            f"{_ms(cpu.get('median_s')):>11s} {_ms(cpu.get('p90_s')):>11s} "
            f"{r['orin_estimate_s'] * 1e3:12.3f}  {r['orin_bound']}"
        )
    lat = doc["latency"]
    print(
        f"Orin estimate: image {lat['image_model_orin_s'] * 1e3:.2f} ms + temporal "
        f"{lat['temporal_model_orin_s'] * 1e3:.2f} ms + pre/post {lat['prepost_allowance_s'] * 1e3:.1f} ms = "
        f"{lat['compute_s'] * 1e3:.2f} ms ({lat['compute_fps']:.1f} FPS; paper: "
        f"{doc['paper']['fps']:.0f} FPS = {doc['paper']['frame_time_s'] * 1e3:.1f} ms); "
        f"rounded {lat['compute_rounded_s'] * 1e3:.0f} ms "
        f"+ camera {lat['camera_allowance_s'] * 1e3:.0f} ms -> perception_latency_s = "
        f"{doc['perception_latency_s']} (estimate)"
    )
    for key, value in lat["at_compute_efficiency"].items():
        print(
            f"  at compute efficiency {key}: {value['compute_s'] * 1e3:.2f} ms -> "
            f"{value['perception_latency_s']} s"
        )
    frame = doc["parts"]["frame_cpu_latency_s"]
    if frame is not None:
        print(
            f"CPU, one frame end to end (image + temporal), {frame['threads']} thread(s): median "
            f"{_ms(frame['median_s'])} ms, p90 {_ms(frame['p90_s'])} ms"
        )


def _run(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    import torch

    from agorp.budget import BudgetOptions, OrinRoofline, compute_budget
    from agorp.errors import AgorpInputError
    from agorp.model import AgorpModel
    from agorp.model.config import get_config

    if args.config is None and args.checkpoint is None:
        raise AgorpInputError("agorp budget: give --config or --checkpoint")
    checkpoint = None
    if args.checkpoint:
        from agorp.model.checkpoint import build_stage_model, load_checkpoint, load_state

        expected = get_config(args.config, tuple(args.ablate or ())) if args.config else None
        ckpt = load_checkpoint(args.checkpoint, expected_config=expected)
        if ckpt.stage == "temporal":
            raise AgorpInputError(f"{ckpt.path}: a temporal-stage checkpoint has no image model to budget")
        config = ckpt.config
        model = build_stage_model(config, "full")
        load_state(model, ckpt.payload["model"], ckpt.path)
        checkpoint = str(ckpt.path)
    else:
        config = get_config(args.config, tuple(args.ablate or ()))
        torch.manual_seed(args.seed)
        model = AgorpModel(config)
    options = BudgetOptions(
        roofline=OrinRoofline(
            compute_efficiency=args.compute_efficiency, bandwidth_efficiency=args.bandwidth_efficiency
        ),
        prepost_allowance_s=args.prepost_allowance_s,
        camera_allowance_s=args.camera_allowance_s,
        granularity_s=args.granularity_s,
        timing=not args.no_timing,
        repeats=args.repeats,
        warmup=args.warmup,
        threads=args.threads,
        camera_size=tuple(args.camera_size),
        people=args.people,
        seed=args.seed,
    )
    doc = compute_budget(model, options, checkpoint=checkpoint, command=_command(args, config.name))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomically(out, json.dumps(doc, indent=2) + "\n")
    _print_table(doc)
    print(f"wrote {out}")
    return 0


def register(subparsers) -> None:
    """Add ``agorp budget`` to an argparse subparsers action."""
    from agorp.model.config import ABLATIONS, CONFIGS

    p = subparsers.add_parser(
        "budget",
        help="per-stage FLOPs, bytes, CPU latency and Jetson AGX Orin latency estimate of the AGORP model",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--config", choices=sorted(CONFIGS), help="model configuration (or take it from --checkpoint)"
    )
    p.add_argument(
        "--ablate", action="append", choices=ABLATIONS, metavar="SWITCH", help="ablation switch (repeatable)"
    )
    p.add_argument(
        "--checkpoint", help="full-stage checkpoint (default: random weights; counts do not change)"
    )
    p.add_argument("--out", required=True, help="budget JSON file to write")
    p.add_argument(
        "--threads", type=int, default=1, help="torch threads for the CPU measurements (default 1)"
    )
    p.add_argument("--repeats", type=int, default=20, help="timed calls per measurement (default 20)")
    p.add_argument("--warmup", type=int, default=3, help="untimed calls before timing (default 3)")
    p.add_argument("--no-timing", action="store_true", help="count and estimate only, no CPU measurement")
    p.add_argument(
        "--compute-efficiency",
        type=float,
        default=OPTION_DEFAULTS["compute_efficiency"],
        help="fraction of the Orin's FP16 peak (default 0.15)",
    )
    p.add_argument(
        "--bandwidth-efficiency",
        type=float,
        default=OPTION_DEFAULTS["bandwidth_efficiency"],
        help="fraction of the Orin's DRAM bandwidth (default 0.6)",
    )
    p.add_argument(
        "--prepost-allowance-s",
        type=float,
        default=OPTION_DEFAULTS["prepost_allowance_s"],
        help="Orin pre/post-processing allowance [s] (default 0.010)",
    )
    p.add_argument(
        "--camera-allowance-s",
        type=float,
        default=OPTION_DEFAULTS["camera_allowance_s"],
        help="camera exposure-to-host allowance [s] (default 0.070)",
    )
    p.add_argument(
        "--granularity-s",
        type=float,
        default=OPTION_DEFAULTS["granularity_s"],
        help="round the compute estimate up to this [s] (default 0.005)",
    )
    p.add_argument(
        "--people",
        type=int,
        default=OPTION_DEFAULTS["people"],
        help="people per frame for a top-down model (config crop): crops and windows per frame (default 1)",
    )
    p.add_argument(
        "--camera-size",
        type=int,
        nargs=2,
        default=OPTION_DEFAULTS["camera_size"],
        metavar=("H", "W"),
        help="camera frame size for the host pre-processing measurement [px] (default 480 640)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=OPTION_DEFAULTS["seed"],
        help="seed of the random weights and inputs (default 0)",
    )
    p.set_defaults(func=_run)
