"""``agorp eval``: COCO keypoint evaluation by occlusion severity, the baselines, the results tables.

    agorp eval --data DIR --split test --checkpoint runs/full/best.pt --out results/eval
    agorp eval --data DIR --split test --checkpoint runs/full/best.pt \\
        --ablation "no spatial attn=runs/nsa/best.pt" --ablation "no OATT=runs/noatt/best.pt" --out OUT
    agorp eval --data DIR --split test --checkpoint runs/temporal/best.pt --detector emulated --out OUT
    agorp eval --data DIR --split test --detections test_dets.json --tune-detections val_dets.json --out OUT

Rows of the Table II analogue: the single-frame detector alone, the temporal baselines filling its
low-confidence joints (hold-last, constant-velocity, a constant-velocity Kalman filter), the
AGORP checkpoint, and any ``--predictions NAME=FILE``. The detector (``--detector``) is the
checkpoint's own image stage (``model``, the default with a full-stage checkpoint), the training
emulator applied to the labels (``emulated``), or a predictions file (``file``, ``--detections``).
Every model row reads the same detector: with ``model`` each checkpoint runs its own image stage.
The baselines' confidence threshold (and the Kalman noise) are chosen on ``--tune-split`` (val)
unless ``--threshold`` fixes it. ``--model-hold-last`` adds a row of the checkpoint whose joints
still below the hold-last row's threshold after the OATT are held at their last recovered
position at or above it (an evaluation row: the runtime does not hold joints). Table III: one
row per ``--ablation NAME=PATH``.

Writes ``metrics.json``, ``table.md`` and ``predictions/<row>.json`` (COCO results) in ``--out``.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

__all__ = ["register"]

_DEFAULT_THRESHOLD = 0.3


def _named_path(value: str) -> tuple[str, str]:
    name, sep, path = value.partition("=")
    if not sep or not name.strip() or not path.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=PATH, got {value!r}")
    return name.strip(), path.strip()


def _file_name(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("_") or "row"


def _run(args: argparse.Namespace) -> int:
    from agorp.errors import AgorpInputError
    from agorp.evaluation import baselines as bl
    from agorp.evaluation.emulated_source import EmulatedDetectionSource
    from agorp.evaluation.model_predictor import model_predictor
    from agorp.evaluation.predictions import read_predictions, write_predictions
    from agorp.evaluation.report import build_report, write_report
    from agorp.evaluation.runner import evaluate_predictions, evaluate_predictor
    from agorp.evaluation.split import annotation_path, load_split
    from agorp.evaluation.tuning import baseline_fillers, tune_baselines

    if args.threads is not None:
        import torch

        torch.set_num_threads(args.threads)
    if args.threshold is not None and not 0.0 < args.threshold <= 1.0:
        raise AgorpInputError(f"agorp eval: --threshold must be in (0, 1], got {args.threshold}")
    if args.model_hold_last and (args.no_baselines or not args.checkpoint):
        raise AgorpInputError(
            "agorp eval: --model-hold-last needs --checkpoint and the baselines (not --no-baselines)"
        )
    split = load_split(args.data, args.split)
    detector = args.detector or ("file" if args.detections else "model" if args.checkpoint else None)
    if detector is None and not (args.predictions or args.ablation):
        raise AgorpInputError(
            "agorp eval: nothing to evaluate; give --checkpoint, --detections or --predictions"
        )
    setup: dict = {"notes": []}
    source = main_model = None
    if detector == "file":
        if not args.detections:
            raise AgorpInputError("agorp eval: --detector file needs --detections FILE")
        source = bl.CachedSource(
            bl.PredictionFileSource(args.detections, name=f"detections file {args.detections}")
        )
        setup["detector"] = f"predictions file `{args.detections}`"
    elif detector == "emulated":
        source = bl.CachedSource(
            EmulatedDetectionSource(
                args.emulator_seed, name=f"emulated detections (seed {args.emulator_seed})"
            )
        )
        setup["detector"] = (
            f"emulated from the labels (agorp.training.emulated_detector, seed {args.emulator_seed}); "
            "no image model ran"
        )
    kept_choices = args.kept_joints or [None]
    if args.kept_joints and not (args.checkpoint or args.ablation):
        raise AgorpInputError("agorp eval: --kept-joints needs --checkpoint or --ablation")

    def row_name(choice):
        return args.name if len(kept_choices) == 1 else f"{args.name} (kept joints: {choice})"

    if detector == "model":
        if not args.checkpoint:
            raise AgorpInputError("agorp eval: --detector model needs --checkpoint")
        main_model = model_predictor(
            args.checkpoint, args.device, name=row_name(kept_choices[0]), kept_joints=kept_choices[0]
        )
        source = main_model.detections
        setup["detector"] = f"the image stage (heatmap peaks) of `{args.checkpoint}`"
    main_models = [main_model] if main_model is not None else []
    if args.checkpoint:
        main_models += [
            model_predictor(args.checkpoint, args.device, detections=source, name=row_name(c), kept_joints=c)
            for c in kept_choices[len(main_models) :]
        ]

    if args.checkpoint and args.oatt_depth:
        main_models.append(
            model_predictor(
                args.checkpoint,
                args.device,
                detections=source,
                name=f"{args.name} (OATT depth)",
                kept_joints=kept_choices[0],
                fusion=None,
            )
        )

    fillers: list = []
    if source is not None and not args.no_baselines:
        if args.threshold is not None:
            fillers = baseline_fillers(args.threshold)
            setup["baselines"] = {
                f.name: {"params": _filler_params(f), "chosen_by": "--threshold, not tuned"} for f in fillers
            }
        else:
            tune_source = source
            tune_ok = annotation_path(args.data, args.tune_split).is_file()
            if detector == "file":
                tune_ok = tune_ok and bool(args.tune_detections)
                if args.tune_detections:
                    tune_source = bl.CachedSource(bl.PredictionFileSource(args.tune_detections))
            if tune_ok:
                tune_split = load_split(args.data, args.tune_split)
                tuned = tune_baselines(tune_split, tune_source)
                fillers = [t.filler for t in tuned.values()]
                setup["baselines"] = {
                    name: {**t.to_dict(), "chosen_by": f"best mean OKS on the {args.tune_split} split"}
                    for name, t in tuned.items()
                }
            else:
                fillers = baseline_fillers(_DEFAULT_THRESHOLD)
                setup["baselines"] = {
                    f.name: {"params": _filler_params(f), "chosen_by": "default, not tuned"} for f in fillers
                }
                setup["notes"].append(
                    f"Baseline parameters not tuned: no {args.tune_split} detections "
                    "(give --tune-detections with --detections)."
                )

    out = Path(args.out)
    methods = []
    if source is not None:
        predictor = bl.FilledPredictor(source, bl.SingleFrame())
        methods.append(
            evaluate_predictor(predictor, split, description="the single-frame detector alone, no filling")
        )
        for f in fillers:
            methods.append(
                evaluate_predictor(
                    bl.FilledPredictor(source, f), split, description=_DESCRIPTIONS.get(f.name, "")
                )
            )
    for model in main_models:
        methods.append(
            evaluate_predictor(model, split, description=_model_description(model), info=model.info)
        )
    if args.model_hold_last:
        methods.append(_model_hold_last_row(args, main_models, fillers, split))
    if args.mean_pose:
        from agorp.evaluation.mean_pose import MeanPosePredictor

        reference = MeanPosePredictor(load_split(args.data, "train"))
        methods.append(
            evaluate_predictor(
                reference, split, description="the train split's mean skeleton for every image, no model"
            )
        )
    for name, path in args.predictions or ():
        preds = read_predictions(path, split.image_ids)
        methods.append(evaluate_predictions(split, preds, name, description=f"predictions file `{path}`"))
    ablations = []
    for name, path in args.ablation or ():
        predictor = model_predictor(
            path,
            args.device,
            detections=None if detector == "model" else source,
            name=name,
            kept_joints=kept_choices[0],
        )
        ablations.append(
            evaluate_predictor(
                predictor, split, description=_model_description(predictor), info=predictor.info
            )
        )
    person_detection = _person_detection(source, split)
    if person_detection is not None:
        setup["person_detection"] = person_detection
        setup["notes"].append(setup_note(person_detection))
    names = [m.name for m in methods + ablations]
    if len(set(names)) != len(names):
        raise AgorpInputError(f"agorp eval: row names must be unique, got {names}")
    for m in methods + ablations:
        write_predictions(out / "predictions" / f"{_file_name(m.name)}.json", m.predictions)
    if not setup["notes"]:
        del setup["notes"]
    report = build_report(split, methods, ablations, setup)
    json_path, md_path = write_report(out, report)
    for m in methods + ablations:
        o = m.overall
        ap = "n/a" if o.keypoints.ap is None else f"{100 * o.keypoints.ap:.1f}"
        oks = "n/a" if o.keypoints.oks_mean is None else f"{o.keypoints.oks_mean:.3f}"
        print(f"{m.name}: AP {ap}  OKS {oks}  ({o.keypoints.num_predicted}/{o.keypoints.num_images} images)")
    if person_detection is not None:
        print(setup_note(person_detection))
    print(f"wrote {json_path} and {md_path}")
    return 0


_DESCRIPTIONS = {
    "hold-last": "low-confidence joints take their last confident position",
    "constant-velocity": "low-confidence joints extrapolated from their last two confident positions",
    "kalman-cv": "constant-velocity Kalman filter per joint; low-confidence joints take its prediction",
}


def _model_hold_last_row(args, main_models, fillers, split):
    """The ``--model-hold-last`` row: the first model row's recovered tracks through the hold-last
    baseline's filler (its threshold as tuned or fixed for the hold-last row)."""
    from agorp.evaluation.baselines import FilledPredictor
    from agorp.evaluation.runner import evaluate_predictor

    hold = next(f for f in fillers if f.name == "hold-last")  # checked in _run: baselines are on
    model = main_models[0]  # its row has run: its recovered tracks are reused, not recomputed
    predictor = FilledPredictor(model.recovered_tracks, hold, name=f"{model.name} + hold-last")
    return evaluate_predictor(
        predictor,
        split,
        description=f"{model.name}'s recovered joints; those whose single-frame confidence is below "
        f"{hold.threshold:g} (the hold-last row's threshold) take their last recovered position "
        "at or above it (evaluation only: the runtime does not hold joints)",
        info={**model.info, "hold_last_threshold": hold.threshold},
    )


def _model_description(predictor) -> str:
    i = predictor.info
    over = "its own image stage" if i["detector"] == "image-stage" else i["detector"]
    return (
        f"checkpoint `{i['checkpoint']}` ({i['stage']} stage, config {i['config']}, epoch {i['epoch']}), "
        f"OATT + TCN online over {over}, kept joints: {i['kept_joints']}"
    )


def setup_note(d: dict) -> str:
    """One line on person detection F1 (``d``: a PersonDetectionResult as a dict)."""

    def f(x):
        return "n/a" if x is None else f"{x:.3f}"

    best, own = d.get("best_on_this_split"), d.get("detector_boxes")
    tail = (
        "" if best is None else f"; best threshold on this split {best['threshold']:.2f} (F1 {f(best['f1'])})"
    )
    if own is not None:
        tail += (
            f"; the detector's own boxes and scores, before the crops' second look: F1 {f(own['f1'])} "
            f"(precision {f(own['precision'])}, recall {f(own['recall'])})"
        )
    loop = d.get("loop_detections")
    if loop is not None:
        tail += (
            f"; the detector's boxes with the crops' revised scores, as the loop's agorp source "
            f"tracks them: F1 {f(loop['f1'])} (precision {f(loop['precision'])}, recall {f(loop['recall'])})"
        )
    return (
        f"Person detection on every person in the frames: F1 {f(d['f1'])} (precision {f(d['precision'])}, "
        f"recall {f(d['recall'])}) at IoU 0.5 and score threshold {d['threshold']:.2f}{tail}."
    )


def _person_detection(source, split) -> dict | None:
    """Detection F1 over every person of the detections after the crops' second look (boxes
    refined, scores revised, duplicates suppressed), and of the detector's own boxes
    (``detector_boxes``) and of the detector's boxes with the revised scores, which the loop
    tracks (``loop_detections``), when ``source`` is a top-down model's detector (else None)."""
    import dataclasses

    from agorp.evaluation.model_predictor import TopDownDetectionSource
    from agorp.evaluation.person_detection import THRESHOLDS, best_threshold, person_detection_f1
    from agorp.model.pose_box import POSE_SCORE_WEIGHT

    inner = getattr(source, "source", source)
    if not isinstance(inner, TopDownDetectionSource):
        return None
    source.detect(split)  # cached: the detector has run on every frame
    threshold = inner.loaded.config.detector.threshold
    truth = inner.person_truth(split)
    result = dataclasses.asdict(person_detection_f1(truth, inner.raw, threshold))
    # a revised score is at most the detector's to the power 1 - w, and detections under
    # RAW_THRESHOLD are not kept: lower thresholds would be swept over an incomplete set
    grid = THRESHOLDS[THRESHOLDS >= inner.RAW_THRESHOLD ** (1.0 - POSE_SCORE_WEIGHT)]
    result["best_on_this_split"] = dataclasses.asdict(best_threshold(truth, inner.raw, grid))
    result["detector_boxes"] = dataclasses.asdict(person_detection_f1(truth, inner.detected, threshold))
    result["loop_detections"] = dataclasses.asdict(person_detection_f1(truth, inner.rescored, threshold))
    return result


def _filler_params(filler) -> dict[str, float]:
    if hasattr(filler, "config"):
        c = filler.config
        return {"threshold": c.threshold, "accel_std_px": c.accel_std_px, "meas_std_px": c.meas_std_px}
    return {"threshold": filler.threshold}


def register(subparsers) -> None:
    """Add ``agorp eval`` to an argparse subparsers action."""
    from agorp.model.config import KEPT_JOINTS

    p = subparsers.add_parser(
        "eval",
        help="evaluate the perception model and baselines by occlusion severity",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--data", required=True, help="dataset directory written by agorp datagen")
    p.add_argument("--split", default="test", help="split to evaluate (default test)")
    p.add_argument("--out", required=True, help="output directory (metrics.json, table.md, predictions/)")
    p.add_argument(
        "--checkpoint", default=None, metavar="PATH", help="AGORP checkpoint (full or temporal stage)"
    )
    p.add_argument("--name", default="AGORP", help="row name of --checkpoint (default AGORP)")
    p.add_argument(
        "--ablation",
        action="append",
        type=_named_path,
        metavar="NAME=PATH",
        help="Table III row: an ablated checkpoint (repeatable)",
    )
    p.add_argument(
        "--oatt-depth",
        action="store_true",
        help="add a row of --checkpoint with the OATT's regressed depths, without the depth fusion",
    )
    p.add_argument(
        "--kept-joints",
        nargs="+",
        choices=KEPT_JOINTS,
        default=None,
        help="what the OATT outputs for joints it keeps: refine (peak + residual) or pass (the peak); "
        "several give one row each; --ablation rows use the first (default: as each checkpoint was trained)",
    )
    p.add_argument(
        "--detector",
        choices=("model", "emulated", "file"),
        default=None,
        help="single-frame detections for the baselines and temporal-stage rows "
        "(default: file with --detections, else model)",
    )
    p.add_argument(
        "--detections", default=None, metavar="FILE", help="detections of --split (COCO results JSON)"
    )
    p.add_argument(
        "--tune-detections",
        default=None,
        metavar="FILE",
        help="detections of --tune-split, to tune the baselines",
    )
    p.add_argument("--emulator-seed", type=int, default=0, help="seed of --detector emulated (default 0)")
    p.add_argument("--tune-split", default="val", help="split the baselines are tuned on (default val)")
    p.add_argument(
        "--threshold", type=float, default=None, help="fixed baseline confidence threshold (skips tuning)"
    )
    p.add_argument(
        "--mean-pose", action="store_true", help="add the constant-mean-pose row (the train split's mean)"
    )
    p.add_argument("--no-baselines", action="store_true", help="only the single-frame and model rows")
    p.add_argument(
        "--model-hold-last",
        action="store_true",
        help="add a row of --checkpoint whose joints still below the hold-last row's confidence "
        "threshold after the OATT take their last recovered position at or above it",
    )
    p.add_argument(
        "--predictions",
        action="append",
        type=_named_path,
        metavar="NAME=FILE",
        help="extra Table II row from a predictions file (repeatable)",
    )
    p.add_argument("--device", default="cpu", help="torch device for checkpoints (default cpu)")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's choice)")
    p.set_defaults(func=_run)
