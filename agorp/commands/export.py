"""``agorp export``: ONNX graphs of the image model and of the temporal model, checked against torch.

    agorp export --checkpoint runs/cpu/best.pt --out export/cpu
    agorp export --checkpoint runs/cpu/best.pt --data data/agorp --split test --out export/cpu
    agorp export --config paper --out export/paper            # random weights (graph and shapes only)

Writes ``agorp_image.onnx`` (per frame: RGB + depth -> heatmaps, occlusion map, single-frame peaks
and confidences; full-stage checkpoints), ``agorp_temporal.onnx`` (a window of T frames of joint
observations -> recovered joints, depths, keep flags, intention probabilities) and
``export.json`` (opset, dynamic axes, input and output shapes, and the onnxruntime-against-torch
check: max absolute difference per output on random inputs, and on dataset frames with
``--data``). ``agorp.export.graphs`` documents every input and output; ``agorp.export.onnx_export``
the exporter, opset and dynamic axes. Exits with 1 when an output differs beyond its tolerance.
"""

from __future__ import annotations

import argparse

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    import torch

    from agorp.commands._output_dir import check_output_dir
    from agorp.errors import AgorpInputError
    from agorp.export import export_and_check
    from agorp.export.report import IMAGE_FILE, REPORT_FILE, TEMPORAL_FILE
    from agorp.model import AgorpModel
    from agorp.model.config import get_config

    torch.set_num_threads(args.threads)
    check_output_dir(args.out, writes=(IMAGE_FILE, TEMPORAL_FILE, REPORT_FILE), overwrite=args.overwrite)
    if (args.checkpoint is None) == (args.config is None):
        raise AgorpInputError("agorp export: give exactly one of --checkpoint and --config")
    if args.checkpoint:
        from agorp.model.inference import load_model

        loaded = load_model(args.checkpoint)
        model, source = loaded.model, str(loaded.path)
    else:
        torch.manual_seed(args.seed)
        model = AgorpModel(get_config(args.config, tuple(args.ablate or ())))
        source = f"random initialisation (seed {args.seed})"
    report = export_and_check(
        model,
        args.out,
        source=source,
        opset=args.opset,
        exporter=args.exporter,
        data=args.data,
        split=args.split,
        seed=args.seed,
        progress=True,
    )
    for graph in report.graphs:
        shapes = ", ".join(f"{k} {v}" for k, v in graph.inputs.items())
        print(
            f"{graph.path}: {graph.part} model, {graph.exporter} exporter, opset {graph.opset}; "
            f"inputs {shapes}"
        )
    for check in report.checks:
        print(f"{check.part} / {check.inputs}: {check.description}")
        for o in check.outputs:
            flag = "ok" if o.passed else "EXCEEDS"
            ties = ""
            if o.ties:
                ties = f"; {o.ties} tied elements, the others {o.max_abs_diff_excluding_ties:.3g}"
            print(
                f"  {o.name:18s} max |ort - torch| = {o.max_abs_diff:.3g} "
                f"(tolerance {o.tolerance:g}{ties}) {flag}"
            )
    print(f"wrote {report.out_dir / 'export.json'}")
    if not report.passed:
        print("agorp export: an output differs from torch beyond its tolerance (see above)")
        return 1
    return 0


def register(subparsers) -> None:
    """Add ``agorp export`` to an argparse subparsers action."""
    from agorp.model.config import ABLATIONS, CONFIGS

    p = subparsers.add_parser(
        "export",
        help="export the AGORP image and temporal models to ONNX and check them with onnxruntime",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--checkpoint", help="checkpoint written by agorp train (full or temporal stage)")
    p.add_argument(
        "--config", choices=sorted(CONFIGS), help="export randomly initialised weights of this config"
    )
    p.add_argument(
        "--ablate", action="append", choices=ABLATIONS, metavar="SWITCH", help="with --config (repeatable)"
    )
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument(
        "--overwrite", action="store_true", help="replace an earlier export's files in --out (nothing else)"
    )
    p.add_argument(
        "--exporter",
        choices=("torchscript", "dynamo"),
        default="torchscript",
        help="torch.onnx exporter (default torchscript; dynamo: dynamic window length, much slower)",
    )
    p.add_argument(
        "--opset", type=int, default=None, help="ONNX opset (default 17; 18 with --exporter dynamo)"
    )
    p.add_argument("--data", help="dataset directory (agorp datagen) for the check on real frames")
    p.add_argument("--split", default="test", help="split of --data to read (default test)")
    p.add_argument(
        "--seed", type=int, default=0, help="seed of the random weights and check inputs (default 0)"
    )
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    p.set_defaults(func=_run)
