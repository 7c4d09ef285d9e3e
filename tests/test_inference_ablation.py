"""Inference-time ablations of a trained checkpoint (agorp.training.inference_ablation)."""

import pytest
import torch
from test_export import save_random_checkpoint

from agorp.errors import AgorpInputError
from agorp.model.checkpoint import build_stage_model, load_checkpoint
from agorp.model.config import ABLATIONS
from agorp.training.inference_ablation import ablate_checkpoint

INFERENCE_SWITCHES = (
    "no_spatial_attention",
    "no_channel_attention",
    "no_oatt",
    "zero_mask",
)  # rgb_only reshapes


@pytest.mark.slow
@pytest.mark.parametrize("switch", INFERENCE_SWITCHES)
def test_switch_keeps_the_trained_weights_and_changes_the_model(tmp_path, switch):
    src = save_random_checkpoint(tmp_path / "full.pt")
    dst = tmp_path / f"{switch}.pt"
    dropped = ablate_checkpoint(src, dst, (switch,))
    trained, ablated = load_checkpoint(src), load_checkpoint(dst, expected_stage="full")
    assert ablated.config.ablations == (switch,)
    assert dropped, "every switch removes some trained parameters"
    for name, value in ablated.payload["model"].items():
        torch.testing.assert_close(value, trained.payload["model"][name], rtol=0, atol=0)
    torch.manual_seed(0)
    size = (ablated.config.image_height, ablated.config.image_width)
    rgb, depth = torch.rand(1, 2, 3, *size), torch.rand(1, 2, 1, *size) * 3.0
    models = []
    for ckpt in (trained, ablated):
        model = build_stage_model(ckpt.config, "full").eval()
        model.load_state_dict(ckpt.payload["model"])
        models.append(model)
    with torch.no_grad():
        before, after = (m(rgb, depth) for m in models)
        if switch == "no_oatt":  # the output is the single-frame peaks
            torch.testing.assert_close(after.keypoints_uv_px, after.peaks_uv_px)
        changed = "heatmaps" if switch.endswith("_attention") else "keypoints_uv_px"
        assert not torch.equal(getattr(before, changed), getattr(after, changed))


@pytest.mark.parametrize("switch", sorted(set(ABLATIONS) - set(INFERENCE_SWITCHES)))
def test_switch_that_reshapes_a_kept_layer_needs_retraining(tmp_path, switch):
    src = save_random_checkpoint(tmp_path / "full.pt")
    with pytest.raises(AgorpInputError, match="needs retraining"):
        ablate_checkpoint(src, tmp_path / "x.pt", (switch,))


def test_bad_switch_or_stage_is_an_input_error(tmp_path):
    src = save_random_checkpoint(tmp_path / "full.pt")
    with pytest.raises(AgorpInputError, match="ablations"):
        ablate_checkpoint(src, tmp_path / "x.pt", ("no_such_switch",))
    temporal = save_random_checkpoint(tmp_path / "temporal.pt", stage="temporal")
    with pytest.raises(AgorpInputError, match="full"):
        ablate_checkpoint(temporal, tmp_path / "y.pt", ("no_oatt",))
