"""ONNX export of the two graphs (tiny config, random weights through the checkpoint API): files
that pass the ONNX checker, documented names and shapes, onnxruntime equal to torch within the
stated tolerances, and a check that does fail when the graph and the model differ."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch

from agorp.errors import AgorpInputError
from agorp.export import (
    IMAGE_FILE,
    IMAGE_OUTPUTS,
    TEMPORAL_FILE,
    TEMPORAL_OUTPUTS,
    TOLERANCES,
    ImageModelGraph,
    TemporalModelGraph,
    check_graph,
    export_and_check,
    export_image_model,
)
from agorp.export.check import (
    OutputCheck,
    _argmax_ties,
    _nearest_pixel_ties,
    random_image_inputs,
    random_temporal_inputs,
)
from agorp.model import AgorpModel, get_config
from agorp.model.checkpoint import build_stage_model, save_checkpoint
from agorp.model.inference import load_model
from agorp.training.rng_state import get_rng_state

pytestmark = pytest.mark.slow  # builds datasets or ONNX graphs: not in the fast tier

torch.set_num_threads(1)


def save_random_checkpoint(
    path: Path,
    config_name: str = "tiny",
    stage: str = "full",
    seed: int = 0,
    image_size=None,
    edit=None,
    config=None,
) -> Path:
    """A checkpoint of randomly initialised weights, written with the training checkpoint API.
    ``edit(model)`` may change the model before it is saved; ``config`` replaces the preset."""
    config = config or get_config(config_name)
    torch.manual_seed(seed)
    model = build_stage_model(config, stage)
    if edit is not None:
        edit(model)
    size = image_size or (config.image_height, config.image_width)
    payload = {
        "stage": stage,
        "config": config.to_dict(),
        "image_size": list(size),
        "model": model.state_dict(),
        "optimizer": {},
        "scheduler": {},
        "epoch": 0,
        "step": 0,
        "epochs": 0,
        "seed": seed,
        "batch_size": 1,
        "wall_s": 0.0,
        "val_loss": float("nan"),
        "best_val_loss": float("nan"),
        "best_epoch": 0,
        "rng": get_rng_state(),
    }
    save_checkpoint(Path(path), payload)
    return Path(path)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    root = tmp_path_factory.mktemp("export")
    loaded = load_model(save_random_checkpoint(root / "tiny.pt"))
    report = export_and_check(loaded.model, root / "onnx", source=str(loaded.path))
    return loaded, report


@pytest.mark.slow
def test_both_graphs_are_valid_onnx_with_the_documented_interface(exported):
    loaded, report = exported
    assert [g.part for g in report.graphs] == ["image", "temporal"]
    image, temporal = report.graphs
    for g in report.graphs:
        onnx.checker.check_model(str(g.path), full_check=True)
        assert g.opset == 17 and g.exporter == "torchscript"
    assert image.inputs == {"rgb": ["N", 3, 64, 64], "depth_m": ["N", 1, 64, 64]}
    assert list(image.outputs) == list(IMAGE_OUTPUTS)
    assert image.outputs["heatmaps"] == ["N", 17, 16, 16] and image.outputs["peaks_uv_px"] == ["N", 17, 2]
    assert temporal.inputs["uv_norm"] == [1, 8, 17, 2] and temporal.inputs["depth_m"] == [1, 8, 17]
    assert list(temporal.outputs) == list(TEMPORAL_OUTPUTS)
    assert temporal.outputs["intention_probs"] == [1, 8, 12]
    doc = json.loads((report.out_dir / "export.json").read_text())
    assert doc["opset"] == 17 and doc["graphs"][0]["dynamic_axes"]["rgb"] == {"0": "N"}
    assert doc["graphs"][1]["dynamic_axes"] == {} and doc["real_inputs"] == "not checked"


def test_onnxruntime_matches_torch_within_tolerance(exported):
    _, report = exported
    assert report.passed
    kinds = [(c.part, c.inputs) for c in report.checks]
    assert kinds == [("image", "random"), ("temporal", "random")]
    for check in report.checks:
        for o in check.outputs:
            assert o.max_abs_diff <= TOLERANCES[o.name] <= 1e-3, (check.part, o.name, o.max_abs_diff)
    image = {o.name: o for o in report.checks[0].outputs}
    assert image["heatmaps"].shape == (
        3,
        17,
        16,
        16,
    )  # 3 frames through a graph exported with 2: N is dynamic


def test_image_graph_runs_one_frame_like_the_runtime(exported):
    loaded, report = exported
    session = ort.InferenceSession(str(report.out_dir / IMAGE_FILE), providers=["CPUExecutionProvider"])
    inputs = random_image_inputs(loaded.config, 1, seed=7)
    got = session.run(None, {k: v.numpy() for k, v in inputs.items()})
    with torch.no_grad():
        frames = loaded.model.forward_frames(inputs["rgb"], inputs["depth_m"])
    np.testing.assert_allclose(got[2], frames.peaks_uv_px.numpy(), atol=1e-3)
    np.testing.assert_allclose(got[3], frames.peak_confidence.numpy(), atol=1e-4)


def test_the_check_fails_when_graph_and_model_differ(exported):
    loaded, report = exported
    graph = TemporalModelGraph(loaded.model.temporal)
    inputs = random_temporal_inputs(1, loaded.config.sequence_length, seed=3)
    same = check_graph(
        graph,
        report.out_dir / TEMPORAL_FILE,
        inputs,
        TEMPORAL_OUTPUTS,
        part="temporal",
        kind="random",
        description="",
    )
    assert same.passed
    with torch.no_grad():
        loaded.model.temporal.tcn.classifier.bias[0].add_(1.0)  # the torch model changes, the graph does not
    try:
        changed = check_graph(
            graph,
            report.out_dir / TEMPORAL_FILE,
            inputs,
            TEMPORAL_OUTPUTS,
            part="temporal",
            kind="random",
            description="",
        )
    finally:
        with torch.no_grad():
            loaded.model.temporal.tcn.classifier.bias[0].sub_(1.0)
    failed = {o.name for o in changed.outputs if not o.passed}
    assert not changed.passed and failed == {"intention_probs"}


def test_temporal_checkpoint_exports_only_the_temporal_graph(tmp_path):
    loaded = load_model(save_random_checkpoint(tmp_path / "t.pt", stage="temporal", image_size=(480, 640)))
    report = export_and_check(loaded.model, tmp_path / "onnx", source="t")
    assert [g.part for g in report.graphs] == ["temporal"] and report.passed
    assert not (tmp_path / "onnx" / IMAGE_FILE).exists()


def test_bad_exporter_or_opset_is_an_input_error(tmp_path):
    model = build_stage_model(get_config("tiny"), "full")
    with pytest.raises(AgorpInputError, match="exporter"):
        export_image_model(model, tmp_path / "a.onnx", exporter="tensorrt")
    with pytest.raises(AgorpInputError, match="opset"):
        export_image_model(model, tmp_path / "a.onnx", opset=11)
    with pytest.raises(AgorpInputError, match="opset"):
        export_image_model(model, tmp_path / "a.onnx", opset=17, exporter="dynamo")


@pytest.mark.slow
def test_export_cli_writes_the_files_and_report(tmp_path):
    from control.cli import main

    ckpt = save_random_checkpoint(tmp_path / "tiny.pt", seed=1)
    assert main(["export", "--checkpoint", str(ckpt), "--out", str(tmp_path / "out")]) == 0
    doc = json.loads((tmp_path / "out" / "export.json").read_text())
    assert doc["passed"] and doc["weights"] == str(ckpt) and doc["config"] == "tiny"
    assert (tmp_path / "out" / IMAGE_FILE).is_file() and (tmp_path / "out" / TEMPORAL_FILE).is_file()
    assert main(["export", "--out", str(tmp_path / "x")]) == 2  # neither --checkpoint nor --config


def test_export_with_a_missing_dataset_writes_nothing(tmp_path, capsys):
    from control.cli import main

    ckpt = save_random_checkpoint(tmp_path / "tiny.pt", seed=1)
    out = tmp_path / "out"
    args = ["export", "--checkpoint", str(ckpt), "--data", str(tmp_path / "nosuch"), "--out", str(out)]
    assert main(args) == 2
    assert "nosuch: (directory): dataset directory not found" in capsys.readouterr().err
    assert not out.exists()


def test_image_graph_wrapper_returns_the_model_outputs():
    model = build_stage_model(get_config("tiny"), "full").eval()
    inputs = random_image_inputs(model.config, 2)
    with torch.no_grad():
        outs = ImageModelGraph(model)(*inputs.values())
        frames = model.forward_frames(*inputs.values())
    assert len(outs) == len(IMAGE_OUTPUTS)
    torch.testing.assert_close(outs[0], frames.heatmaps)
    torch.testing.assert_close(outs[5], frames.peak_depth_m)


@pytest.mark.slow
def test_ablated_models_export_with_the_inputs_they_read(tmp_path):
    torch.manual_seed(0)
    model = AgorpModel(get_config("tiny", ["rgb_only", "no_oatt"]))
    report = export_and_check(model, tmp_path, source="random")
    assert report.passed
    image, temporal = report.graphs
    assert list(image.inputs) == ["rgb"] and list(temporal.inputs) == ["uv_norm"]
    assert list(temporal.outputs) == list(TEMPORAL_OUTPUTS)


def test_nearest_pixel_ties_are_reported_not_failed():
    # stride-4 heatmap pixel centres map to u = 4 x + 1.5 input px: exactly between two depth pixels
    peaks = np.array([[[13.5, 20.2], [10.2, 20.2], [10.2, 7.4996]]])
    np.testing.assert_array_equal(_nearest_pixel_ties(peaks, 1e-3), [[True, False, True]])
    a = np.zeros((1, 2, 3, 3))
    a[0, 0, 0, 0], a[0, 0, 2, 2] = 1.0, 1.0 - 1e-9  # joint 0: two maxima 1e-9 apart
    a[0, 1, 1, 1], a[0, 1, 0, 0] = 1.0, 0.5  # joint 1: one clear maximum
    b = a.copy()
    b[0, 0, 2, 2], b[0, 1, 0, 0] = 1.0 + 1e-9, 0.5 + 1e-9  # the other run: joint 0's arg-max moves
    np.testing.assert_array_equal(_argmax_ties(b, a), [[True, False]])
    tie = OutputCheck("peak_depth_m", (1, 17), 0.05, 1e-4, ties=1, max_abs_diff_excluding_ties=0.0)
    assert tie.passed
    assert not OutputCheck(
        "peak_depth_m", (1, 17), 0.05, 1e-4, ties=1, max_abs_diff_excluding_ties=0.01
    ).passed
    assert not OutputCheck("heatmaps", (1,), 0.05, 1e-4).passed


@pytest.mark.slow
def test_dynamo_exporter_gives_a_dynamic_window(tmp_path):
    """The torch.export-based exporter (about 30 s for tiny): B and T dynamic in the temporal graph."""
    loaded = load_model(save_random_checkpoint(tmp_path / "tiny.pt"))
    report = export_and_check(loaded.model, tmp_path / "onnx", source="t", exporter="dynamo")
    assert report.passed and report.graphs[0].opset >= 18
    assert report.graphs[1].inputs["uv_norm"] == ["B", "T", 17, 2]
    assert [c.description for c in report.checks if c.part == "temporal"] == [
        "random joint observations, window (B, T) = (2, 8)",
        "random joint observations, window (B, T) = (1, 5)",
    ]


@pytest.mark.slow
@pytest.mark.parametrize("masked_joints", ["from_last_kept", "gated"])
def test_temporal_graph_with_other_masked_joints_exports_and_matches(tmp_path, masked_joints):
    from agorp.model.config import with_oatt

    config = with_oatt(get_config("tiny"), masked_joints=masked_joints)
    torch.manual_seed(0)
    model = build_stage_model(config, "temporal")
    report = export_and_check(model, tmp_path / "onnx", source=masked_joints)
    assert [g.part for g in report.graphs] == ["temporal"] and report.passed
