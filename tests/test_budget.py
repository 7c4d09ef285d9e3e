"""The perception budget: FLOP counts against hand formulas, stages that add up to the model,
bytes on a hand case, the roofline formula, the budget document and its loader, the CLI, and
the shipped `paper` budget."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
import torch
from test_export import save_random_checkpoint
from torch import nn

from agorp.budget import (
    ORIN_PAPER_BUDGET,
    BudgetOptions,
    OrinRoofline,
    compute_budget,
    load_budget,
    round_up,
)
from agorp.budget.counting import count_bytes, count_flops, parameter_count
from agorp.budget.stages import IMAGE_STAGES, TEMPORAL_STAGES, build_stages, example_inputs
from agorp.errors import AgorpInputError
from agorp.model import AgorpModel, config_from_dict, get_config, with_ablations

torch.set_num_threads(1)


@pytest.fixture(scope="module", params=[False, True], ids=["one_look", "flip_test"])
def tiny(request):
    torch.manual_seed(0)
    model = AgorpModel(dataclasses.replace(get_config("tiny"), flip_test=request.param)).eval()
    rgb, depth, obs = example_inputs(model)
    return model, rgb, depth, obs, build_stages(model, rgb, depth, obs)


def test_flops_of_single_layers_match_the_formulas():
    conv = nn.Conv2d(3, 8, 3, padding=1)
    x = torch.rand(2, 3, 10, 12)
    assert count_flops(lambda: conv(x)) == 2 * (2 * 10 * 12) * 8 * 3 * 3 * 3  # 2 N HW C_out C_in k^2
    depthwise = nn.Conv2d(6, 6, 3, padding=1, groups=6)
    y = torch.rand(1, 6, 10, 12)
    assert count_flops(lambda: depthwise(y)) == 2 * (10 * 12) * 6 * 1 * 3 * 3
    linear = nn.Linear(5, 7)
    a = torch.rand(4, 5)
    assert count_flops(lambda: linear(a)) == 2 * 4 * 5 * 7


def test_tcn_and_oatt_stages_match_their_hand_formulas(tiny):
    model, *_, stages = tiny
    c = model.config
    by_name = {s.name: s for s in stages}
    t, k = c.sequence_length, 17
    ch, ks, dil = c.intention.channels, c.intention.kernel_size, c.intention.dilations
    features = model.temporal.tcn.lift.in_channels  # per-frame joint features (3 K + 3)
    tcn = 2 * t * (features * ch + len(dil) * (ks * ch * ch + ch * ch) + ch * 12)  # lift, layers, classifier
    assert count_flops(by_name["tcn"].run) == tcn
    assert features in (3 * k, 3 * k + 3)
    d, n, f = c.oatt.width, t * k, c.oatt.ffn_multiple
    attention = n * d * 3 * d + 2 * n * n * d + n * d * d  # MACs: in-projection, QK^T, AV, out-projection
    layer = 2 * (2 * attention) + 2 * (2 * n * d * f * d)  # cross + self attention, feed-forward
    oatt = 2 * n * (6 * d + d * d) + c.oatt.layers * layer + 2 * n * (d * d + 6 * d)  # embed, layers, head
    assert count_flops(by_name["oatt"].run) == oatt


def test_flop_counting_restores_the_attention_fast_path(tiny):
    model, *_, stages = tiny
    before = torch.backends.mha.get_fastpath_enabled()
    count_flops(stages[-1].run)
    assert torch.backends.mha.get_fastpath_enabled() == before


def test_stages_add_up_to_the_model(tiny):
    model, rgb, depth, obs, stages = tiny
    assert [s.name for s in stages] == [*IMAGE_STAGES, *TEMPORAL_STAGES]
    total = count_flops(lambda: model.forward_frames(rgb, depth)) + count_flops(lambda: model.temporal(obs))
    assert sum(count_flops(s.run) for s in stages) == total
    assert sum(parameter_count(s.modules) for s in stages) == parameter_count([model])
    by_name = {s.name: s for s in stages}
    with torch.no_grad():
        frames = model.forward_frames(rgb, depth)
        uv_norm, confidence, occlusion, peak_depth = by_name["peaks"].run()
        probs = by_name["tcn"].run()
        expected = model.temporal(obs).intention_probs
    h, w = model.image_size
    torch.testing.assert_close(uv_norm * torch.tensor([w, h]) - 0.5, frames.peaks_uv_px)
    torch.testing.assert_close(confidence, frames.peak_confidence)
    torch.testing.assert_close(occlusion, frames.peak_occlusion)
    torch.testing.assert_close(peak_depth, frames.peak_depth_m)
    torch.testing.assert_close(probs, expected)


def test_ablated_models_have_fewer_stages():
    model = AgorpModel(with_ablations(get_config("tiny"), ["rgb_only", "no_oatt"])).eval()
    names = [s.name for s in build_stages(model, *example_inputs(model))]
    assert "depth_stream" not in names and "oatt" not in names and names[-1] == "tcn"


def test_bytes_of_a_hand_case():
    m = nn.Sequential(nn.Linear(5, 7), nn.ReLU())
    a = torch.rand(4, 5)
    b = count_bytes(lambda: m(a), m)
    # addmm reads the input (4x5; weight and bias are weights) and writes 4x7; ReLU reads and writes 4x7
    assert (b.read_numel, b.written_numel) == (4 * 5 + 4 * 7, 4 * 7 + 4 * 7)
    assert (b.compute_read_numel, b.compute_written_numel, b.operators) == (4 * 5, 4 * 7, 2)


def test_roofline_matches_its_formula():
    r = OrinRoofline(compute_efficiency=0.2, bandwidth_efficiency=0.5)
    assert r.time_s(1e9, 1e6) == pytest.approx(1e9 / (26.7e12 * 0.2))
    assert r.bound(1e9, 1e6) == "compute"
    assert r.time_s(1e6, 1e9) == pytest.approx(1e9 / (204.8e9 * 0.5))
    assert r.bound(1e6, 1e9) == "memory"
    assert r.with_compute_efficiency(0.1).time_s(1e9, 0) == pytest.approx(1e9 / 2.67e12)
    for bad in (0.0, 1.5, float("nan")):
        with pytest.raises(AgorpInputError, match="compute_efficiency"):
            OrinRoofline(compute_efficiency=bad)


def test_round_up():
    assert round_up(0.0213, 0.005) == 0.025
    assert round_up(0.02, 0.005) == 0.02
    assert round_up(0.015000000001, 0.005) == 0.015  # float noise is not a step


@pytest.fixture(scope="module")
def tiny_budget(tiny, tmp_path_factory):
    model = tiny[0]
    doc = compute_budget(model, BudgetOptions(repeats=2, warmup=0), command="test")
    path = tmp_path_factory.mktemp("budget") / "budget.json"
    path.write_text(json.dumps(doc))
    return doc, path


def test_budget_document_adds_up(tiny_budget):
    doc, _ = tiny_budget
    assert doc["estimate"] is True and doc["model"]["config"] == "tiny"
    lat = doc["latency"]
    image = sum(r["orin_estimate_s"] for r in doc["stages"] if r["part"] == "image")
    temporal = sum(r["orin_estimate_s"] for r in doc["stages"] if r["part"] == "temporal")
    assert lat["image_model_orin_s"] == pytest.approx(image) and lat[
        "temporal_model_orin_s"
    ] == pytest.approx(temporal)
    compute = image + temporal + lat["prepost_allowance_s"]
    assert doc["perception_latency_s"] == pytest.approx(round_up(compute, 0.005) + lat["camera_allowance_s"])
    roofline = OrinRoofline()
    for r in doc["stages"]:
        assert r["orin_estimate_s"] == pytest.approx(roofline.time_s(r["flops"], r["bytes"]["total"]))
        assert (
            r["bytes"]["total"]
            == r["bytes"]["weights"] + r["bytes"]["activations_read"] + r["bytes"]["activations_written"]
        )
        assert (
            0 < r["cpu_latency_s"]["median_s"] <= r["cpu_latency_s"]["p90_s"] <= r["cpu_latency_s"]["max_s"]
        )
        assert r["cpu_latency_s"]["threads"] == 1
    assert doc["host"]["preprocess_cpu_s"]["median_s"] > 0


def test_load_budget_round_trip(tiny_budget):
    doc, path = tiny_budget
    budget = load_budget(path)
    assert budget.perception_latency_s == doc["perception_latency_s"] and budget.estimate is True
    assert budget.config == "tiny" and budget.image_size == (64, 64) and budget.sequence_length == 8
    assert budget.stage_names == (*IMAGE_STAGES, *TEMPORAL_STAGES)
    assert budget.stages[0].cpu_median_s == doc["stages"][0]["cpu_latency_s"]["median_s"]


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d.update(format="other"), "'format'"),
        (lambda d: d.update(estimate=False), "'estimate'"),
        (lambda d: d.update(perception_latency_s=d["perception_latency_s"] + 0.01), "'perception_latency_s'"),
        (lambda d: d.update(perception_latency_s=2.0), "'perception_latency_s'"),
        (lambda d: d.pop("latency"), "'latency' is missing"),
        (lambda d: d["latency"].update(camera_allowance_s=-0.1), "'latency.camera_allowance_s'"),
        (lambda d: d["stages"][1].update(flops=-3), r"'stages\[1\]'.*flops"),
        (lambda d: d["roofline"].update(compute_efficiency=0.0), "'roofline.compute_efficiency'"),
    ],
)
def test_load_budget_names_the_file_and_field(tiny_budget, tmp_path, edit, match):
    doc, _ = tiny_budget
    bad = json.loads(json.dumps(doc))
    edit(bad)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    with pytest.raises(AgorpInputError, match=match) as info:
        load_budget(path)
    assert str(path) in str(info.value)


def test_load_budget_missing_or_unreadable(tmp_path):
    with pytest.raises(AgorpInputError, match="not found"):
        load_budget(tmp_path / "none.json")
    (tmp_path / "x.json").write_text("{not json")
    with pytest.raises(AgorpInputError, match="not a readable JSON"):
        load_budget(tmp_path / "x.json")


def test_budget_cli_with_a_checkpoint(tmp_path):
    from control.cli import main

    ckpt = save_random_checkpoint(tmp_path / "tiny.pt")
    out = tmp_path / "b.json"
    assert main(["budget", "--checkpoint", str(ckpt), "--no-timing", "--out", str(out)]) == 0
    budget = load_budget(out)
    assert budget.checkpoint == str(ckpt) and budget.config == "tiny"
    assert all(s.cpu_median_s is None for s in budget.stages)
    doc = json.loads(out.read_text())
    assert doc["command"].startswith("agorp budget --config tiny --checkpoint")
    assert main(["budget", "--config", "cpu", "--checkpoint", str(ckpt), "--out", str(out)]) == 2  # mismatch


def test_budget_command_records_the_people_and_the_camera_size(tmp_path):
    from control.cli import main

    out = tmp_path / "b.json"
    args = ["budget", "--config", "tiny_crop", "--people", "2", "--camera-size", "240", "320", "--no-timing"]
    assert main([*args, "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["people"] == 2
    assert "--people 2 --camera-size 240 320" in doc["command"]


def test_budget_of_a_flip_tested_top_down_model_with_a_robot_base_tcn_for_two_people(tmp_path):
    """The shipped model's kind: its host post-processing (fusion, the TCN again) runs per person."""
    from control.cli import main

    base = get_config("tiny_crop")
    config = dataclasses.replace(
        base,
        flip_test=True,
        intention=dataclasses.replace(base.intention, frame="robot_base", depth="fused"),
    )
    ckpt = save_random_checkpoint(tmp_path / "m.pt", config=config)
    out = tmp_path / "b.json"
    args = ["budget", "--checkpoint", str(ckpt), "--people", "2", "--repeats", "1", "--warmup", "0"]
    assert main([*args, "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert doc["host"]["postprocess_cpu_s"]["median_s"] > 0
    assert "mirror image" in {s["name"]: s for s in doc["stages"]}["person_detector"]["description"]


def test_shipped_paper_budget_is_valid_and_fits_the_paper_model():
    budget = load_budget(ORIN_PAPER_BUDGET)
    assert budget.config == "paper" and budget.estimate is True and budget.image_size == (480, 640)
    assert 0.0 < budget.perception_latency_s <= 1.0
    assert budget.stage_names == (*IMAGE_STAGES, *TEMPORAL_STAGES)
    doc = json.loads(ORIN_PAPER_BUDGET.read_text())
    assert config_from_dict(doc["model"]["model_config"]) == get_config("paper")
    model = AgorpModel(get_config("paper"))  # parameters only: no 480x640 forward pass
    modules = {
        "rgb_stream": [model.rgb_stream],
        "depth_stream": [model.depth_stream],
        **{n: [g] for n, g in zip(("cmag_s4", "cmag_s8", "cmag_s16"), model.gates, strict=True)},
        "occlusion_head": [model.occlusion_head],
        "heatmap_head": [model.heatmap_head],
        "peaks": [],
        "oatt": [model.temporal.oatt],
        "tcn": [model.temporal.tcn],
    }
    for row in budget.stages:
        assert row.params == parameter_count(modules[row.name]), row.name
    assert sum(r.params for r in budget.stages) == parameter_count([model])
    assert doc["paper"]["fps"] == 31.0 and math.isclose(doc["paper"]["frame_time_s"], 1 / 31)


@pytest.mark.slow
def test_shipped_paper_budget_is_reproduced_by_its_command():
    """The counts and the Orin estimates of the shipped file come back from its command (no timing,
    about 4 s): a model change that makes the shipped budget stale fails here; regenerate it with
    the command in agorp/budget/__init__.py."""
    shipped = json.loads(ORIN_PAPER_BUDGET.read_text())
    torch.manual_seed(0)
    doc = compute_budget(AgorpModel(get_config("paper")), BudgetOptions(timing=False))
    assert doc["perception_latency_s"] == shipped["perception_latency_s"]
    for new, old in zip(doc["stages"], shipped["stages"], strict=True):
        assert (new["name"], new["flops"], new["bytes"], new["params"]) == (
            old["name"],
            old["flops"],
            old["bytes"],
            old["params"],
        )
        assert new["orin_estimate_s"] == pytest.approx(old["orin_estimate_s"], rel=1e-12)
