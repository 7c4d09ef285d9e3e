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


def test_shipped_temporal_weights_run_on_2d_detections_as_evaluated():
    """The shipped temporal half (gated OATT + TCN, kept joints passed through, as chosen on val)
    runs in the 2-D detection path: a standing person 3 m in front of the camera, the right wrist
    reported with low confidence in the last frame."""
    import numpy as np
    from test_evaluation_synthetic import HEIGHT, WIDTH, K, project, template_camera_m

    from agorp.runtime.perceiver import DetectionPerceiver
    from agorp.weights import CPU_TEMPORAL_WEIGHTS

    loaded = load_model(CPU_TEMPORAL_WEIGHTS)
    assert loaded.stage == "temporal" and loaded.config.name == "cpu" and not loaded.config.ablations
    assert (loaded.config.oatt.masked_joints, loaded.config.oatt.kept_joints) == ("gated", "pass")
    perceiver = DetectionPerceiver(CPU_TEMPORAL_WEIGHTS, K, np.eye(4), (HEIGHT, WIDTH))
    camera_m = template_camera_m() + np.array([0.0, 0.0, 3.0])
    uv = project(camera_m)
    wrist = 10  # COCO right wrist
    estimate = None
    for frame in range(8):
        confidence = np.full(17, 0.95)
        if frame == 7:
            confidence[wrist] = 0.1
        estimate = perceiver.push(frame / 15.0, uv, confidence, depth_m=camera_m[:, 2])
    assert estimate is not None and np.isfinite(estimate.keypoints_world_m).all()
    assert estimate.occluded[wrist] and not estimate.occluded[np.arange(17) != wrist].any()
    kept = np.arange(17) != wrist  # passed through: the detection back-projected at its depth
    np.testing.assert_allclose(project(estimate.keypoints_world_m)[kept], uv[kept], atol=0.05)
    torch.testing.assert_close(
        torch.tensor(estimate.intention_probs.sum()), torch.tensor(1.0, dtype=torch.float64)
    )
