"""The shipped `cpu` weights load and run on a real rendered frame size."""

import torch

from agorp.model.inference import load_model
from agorp.weights import CPU_WEIGHTS


def test_shipped_cpu_weights_load_and_run():
    loaded = load_model(CPU_WEIGHTS)
    assert loaded.stage == "full" and loaded.config.name == "cpu" and not loaded.config.ablations
    h, w = loaded.config.image_height, loaded.config.image_width
    torch.manual_seed(0)
    with torch.no_grad():
        out = loaded.model(torch.rand(1, 2, 3, h, w), torch.rand(1, 2, 1, h, w) * 3.0)
    assert out.keypoints_uv_px.shape == (1, 2, 17, 2) and torch.isfinite(out.keypoints_uv_px).all()
    probs = out.intention_probs
    torch.testing.assert_close(probs.sum(-1), torch.ones_like(probs.sum(-1)))
