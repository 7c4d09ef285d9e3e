"""Report and `agorp eval`: tuning on val, metrics.json and table.md contents, the command run on a
synthetic dataset with detection files, and its input errors."""

from __future__ import annotations

import argparse
import json

import pytest
from test_evaluation_synthetic import (
    coco_dict,
    make_split,
    noisy_detections,
    perfect_predictions,
    write_dataset,
)

from agorp.errors import AgorpInputError
from agorp.evaluation.baselines import CachedSource, FilledPredictor, SingleFrame
from agorp.evaluation.predictions import write_predictions
from agorp.evaluation.report import build_report, render_markdown
from agorp.evaluation.runner import evaluate_predictions, evaluate_predictor
from agorp.evaluation.split import load_split
from agorp.evaluation.tracks import tracks_from_predictions
from agorp.evaluation.tuning import TuningGrid, tune_baselines


class _Source:
    name = "noisy"

    def __init__(self) -> None:
        self.calls = 0

    def detect(self, split):
        self.calls += 1
        return tracks_from_predictions(split, noisy_detections(split))


def test_tuning_picks_a_threshold_between_the_confidence_ranges_and_runs_the_detector_once():
    val = make_split(seed=5, name="val")
    source = _Source()
    grid = TuningGrid(thresholds=(0.1, 0.5, 0.8), accel_std_px=(300.0, 3000.0), meas_std_px=(1.0,))
    tuned = tune_baselines(val, CachedSource(source), grid)
    assert source.calls == 1
    # hidden joints have confidence <= 0.25, visible >= 0.7: 0.5 separates them, 0.1 fills nothing
    # and 0.8 also drops good detections
    for name in ("hold-last", "constant-velocity", "kalman-cv"):
        assert tuned[name].params["threshold"] == 0.5, name
    scores = {g["threshold"]: g["val_oks_mean"] for g in tuned["hold-last"].grid}
    assert scores[0.5] > scores[0.1] and scores[0.5] > scores[0.8]
    assert len(tuned["kalman-cv"].grid) == 6


def test_report_tables_state_split_seed_counts_and_rows():
    split = make_split()
    rows = [
        evaluate_predictor(FilledPredictor(CachedSource(_Source()), SingleFrame()), split),
        evaluate_predictions(split, perfect_predictions(split), "perfect", description="the ground truth"),
    ]
    ablation = evaluate_predictions(split, perfect_predictions(split), "full", info={"ablations": []})
    report = build_report(split, rows, [ablation], {"detector": "synthetic noise"})
    json.dumps(report, allow_nan=False)  # strictly valid JSON
    md = render_markdown(report)
    assert "`test` split" in md and "48 images in 4 sequences" in md
    assert "unoccluded 16, light 8, moderate 8, severe 16" in md
    assert "AP severe (n=16)" in md and "| perfect | 100.0 | 100.0 | 100.0 | 100.0 | 100.0 |" in md
    assert "## Table III analogue" in md and "| full | none (full model) |" in md
    assert "synthetic noise" in md and "the ground truth" in md
    assert report["methods"][1]["buckets"]["severe"]["oks_mean"] == pytest.approx(1.0)


def _parse(argv):
    from agorp.commands import eval as eval_command

    parser = argparse.ArgumentParser()
    eval_command.register(parser.add_subparsers())
    return parser.parse_args(argv)


@pytest.mark.slow
def test_agorp_eval_on_detection_files(tmp_path, capsys):
    root = write_dataset(tmp_path / "data", {"test": coco_dict(seed=0), "val": coco_dict(seed=5)})
    test, val = load_split(root, "test"), load_split(root, "val")
    dets = write_predictions(tmp_path / "test_dets.json", noisy_detections(test))
    val_dets = write_predictions(tmp_path / "val_dets.json", noisy_detections(val, seed=2))
    perfect = write_predictions(tmp_path / "perfect.json", perfect_predictions(test))
    out = tmp_path / "out"
    args = _parse(
        ["eval", "--data", str(root), "--split", "test", "--detections", str(dets), "--tune-detections"]
        + [str(val_dets), "--predictions", f"ground truth={perfect}", "--out", str(out)]
    )
    assert args.func(args) == 0
    report = json.loads((out / "metrics.json").read_text())
    names = [m["name"] for m in report["methods"]]
    assert names == ["single-frame", "hold-last", "constant-velocity", "kalman-cv", "ground truth"]
    assert report["dataset"]["seed"] == 7 and report["dataset"]["images_per_bucket"]["severe"] == 16
    chosen = report["setup"]["baselines"]["kalman-cv"]["params"]
    assert (
        0.25 < chosen["threshold"] <= 0.7 and "val" in report["setup"]["baselines"]["kalman-cv"]["chosen_by"]
    )
    ap = {m["name"]: m["overall"]["ap"] for m in report["methods"]}
    assert ap["ground truth"] == pytest.approx(1.0) and ap["kalman-cv"] > ap["single-frame"]
    md = (out / "table.md").read_text()
    assert "generator seed 7" in md and "| kalman-cv |" in md
    assert (out / "predictions" / "ground_truth.json").is_file()
    assert "wrote" in capsys.readouterr().out


def test_agorp_eval_input_errors(tmp_path):
    root = write_dataset(tmp_path / "data", {"test": coco_dict(num_sequences=1, frames=8)})
    other = make_split(num_sequences=2, frames=8)
    bad = write_predictions(tmp_path / "bad.json", perfect_predictions(other)[8:])  # ids 9..16
    args = _parse(["eval", "--data", str(root), "--detections", str(bad), "--out", str(tmp_path / "o")])
    with pytest.raises(AgorpInputError, match="bad.json: image_id 9 is not an image"):
        args.func(args)
    args = _parse(["eval", "--data", str(tmp_path / "absent"), "--detections", str(bad), "--out", "o"])
    with pytest.raises(AgorpInputError, match="dataset directory not found"):
        args.func(args)
    args = _parse(["eval", "--data", str(root), "--split", "train", "--out", "o", "--detections", str(bad)])
    with pytest.raises(AgorpInputError, match="split 'train' not in 'splits'"):
        args.func(args)
    args = _parse(["eval", "--data", str(root), "--out", "o"])
    with pytest.raises(AgorpInputError, match="nothing to evaluate"):
        args.func(args)
    args = _parse(["eval", "--data", str(root), "--out", "o", "--detections", str(bad), "--threshold", "0"])
    with pytest.raises(AgorpInputError, match="--threshold"):
        args.func(args)
    with pytest.raises(SystemExit):
        _parse(["eval", "--data", str(root), "--out", "o", "--ablation", "no-equals-sign"])
