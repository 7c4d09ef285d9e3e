"""AGORP model: every configuration runs forward and backward with finite outputs of the documented
shapes; each ablation switch changes the model as documented; the CMAG, heads, peaks and TCN do
what their docstrings say; configs validate themselves."""

from __future__ import annotations

import dataclasses

import pytest
import timm
import torch

from agorp.data.crops import FLIP_PERMUTATION
from agorp.errors import AgorpInputError
from agorp.model import ABLATIONS, AgorpModel, agorp_loss, config_from_dict, get_config, with_ablations
from agorp.model.cmag import CrossModalAttentionGate
from agorp.model.config import BACKBONE_CHANNELS, AgorpConfig, OattConfig
from agorp.model.intention_tcn import IntentionTCN
from agorp.model.losses import gaussian_heatmaps
from agorp.model.peaks import heatmap_peaks, sample_at

torch.set_num_threads(1)


def _inputs(config: AgorpConfig, b: int, t: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    h, w = config.image_height, config.image_width
    rgb = torch.rand(b, t, 3, h, w, generator=g)
    depth = 0.5 + 3.0 * torch.rand(b, t, 1, h, w, generator=g)
    depth[..., : h // 4, :] = 0.0  # an invalid band
    return rgb, depth


def _batch(config: AgorpConfig, b: int, t: int, seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    h, w = config.image_height, config.image_width
    return {
        "keypoints_2d": torch.rand(b, t, 17, 2, generator=g) * torch.tensor([w - 1.0, h - 1.0]),
        "visibility": torch.randint(0, 3, (b, t, 17), generator=g),
        "occlusion_mask": (torch.rand(b, t, 1, h, w, generator=g) > 0.7).float(),
        "keypoints_camera_m": 1.0 + 3.0 * torch.rand(b, t, 17, 3, generator=g),
        "intention": torch.randint(0, 12, (b, t), generator=g),
    }


def _expected_shapes(config: AgorpConfig, b: int, t: int) -> dict[str, tuple[int, ...]]:
    hh, hw = config.image_height // 4, config.image_width // 4
    return {
        "heatmaps": (b, t, 17, hh, hw),
        "occlusion_logits": (b, t, 1, hh, hw),
        "occlusion": (b, t, 1, hh, hw),
        "peaks_uv_px": (b, t, 17, 2),
        "peak_confidence": (b, t, 17),
        "peak_occlusion": (b, t, 17),
        "peak_depth_m": (b, t, 17),
        "keep": (b, t, 17),
        "keypoints_uv_px": (b, t, 17, 2),
        "depth_m": (b, t, 17),
        "intention_logits": (b, t, 12),
        "intention_probs": (b, t, 12),
    }


def _forward_backward(config: AgorpConfig, b: int, t: int) -> AgorpModel:
    torch.manual_seed(0)
    model = AgorpModel(config)
    # default (large) output weights instead of the near-zero start, so that some peaks are confident
    # enough to be kept by the OATT and the whole graph is exercised
    model.heatmap_head.out.reset_parameters()
    rgb, depth = _inputs(config, b, t)
    out = model(rgb, depth)
    for name, shape in _expected_shapes(config, b, t).items():
        value = getattr(out, name)
        assert tuple(value.shape) == shape, name
        assert torch.isfinite(value).all(), name
    torch.testing.assert_close(out.intention_probs.sum(-1), torch.ones(b, t))
    assert ((out.occlusion >= 0) & (out.occlusion <= 1)).all()
    assert ((out.peak_confidence >= 0) & (out.peak_confidence <= 1)).all()
    loss = agorp_loss(out, _batch(config, b, t), config)
    assert torch.isfinite(loss.total)
    loss.total.backward()
    params = dict(model.named_parameters())
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in params.values())
    # every parameter gets a gradient, except inside timm's residual blocks whose last BN starts at
    # gamma = 0 (zero_init_last): their branch is silent at initialisation
    silent = {
        n.rsplit(".", 3)[0] for n, p in params.items() if n.endswith("conv3_1x1.bn.weight") and not p.any()
    }
    dead = [n for n, p in params.items() if not p.grad.any()]
    if not (out.keep == 0).any():  # nothing masked: the [MASK] embedding was not used
        dead = [n for n in dead if not n.endswith("mask_token")]
    assert all(n.startswith("rgb_stream.") and any(n.startswith(s + ".") for s in silent) for n in dead), dead
    return model


def test_training_starts_from_near_zero_heatmaps():
    config = get_config("tiny")
    torch.manual_seed(0)
    model = AgorpModel(config)
    rgb, depth = _inputs(config, 2, 4)
    out = model(rgb, depth)
    batch = _batch(config, 2, 4)
    assert float(agorp_loss(out, batch, config).kp.detach()) == pytest.approx(1.0, abs=0.15)
    assert bool((out.keep == 0).all())  # no confident peak yet: the OATT masks every joint


def test_backbone_channel_table_matches_timm():
    for name, channels in BACKBONE_CHANNELS.items():
        body = timm.create_model(name, pretrained=False, features_only=True, out_indices=(1, 2, 3))
        assert tuple(body.feature_info.channels()) == channels
        assert tuple(body.feature_info.reduction()) == (4, 8, 16)


def test_tiny_forward_backward_full_window():
    config = get_config("tiny")
    model = _forward_backward(config, b=2, t=config.sequence_length)
    assert model.temporal.oatt.embedding.threshold_logit.grad is not None


@pytest.mark.slow
def test_cpu_forward_backward_batch_one():
    config = get_config("cpu")
    assert (config.image_height, config.image_width) == (160, 224)
    _forward_backward(config, b=1, t=2)


@pytest.mark.slow
def test_paper_sizes_and_forward_one_frame():
    """480x640: the paper's sizes, a forward pass of one frame (the backward pass is tested on the
    `cpu` config, which has the same architecture and parameters at a smaller input)."""
    config = get_config("paper")
    torch.manual_seed(0)
    model = AgorpModel(config).eval()
    rgb, depth = _inputs(config, 1, 1)
    with torch.no_grad():
        feats = model.rgb_stream(rgb[:, 0])
        assert [tuple(f.shape[-2:]) for f in feats] == [(120, 160), (60, 80), (30, 40)]
        depth_feats = model.depth_stream(depth[:, 0])
        assert [tuple(f.shape[-2:]) for f in depth_feats] == [(120, 160), (60, 80), (30, 40)]
        out = model(rgb, depth)
    for name, shape in _expected_shapes(config, 1, 1).items():
        assert tuple(getattr(out, name).shape) == shape, name
        assert torch.isfinite(getattr(out, name)).all(), name
    oatt = model.temporal.oatt
    assert oatt.config.width == 256 and len(oatt.layers) == 4 and config.sequence_length == 8
    assert tuple(oatt.embedding.joint_encoding.shape) == (17, 256)
    assert tuple(oatt.embedding.time_encoding.shape) == (8, 256)
    assert len(model.temporal.tcn.layers) == 3
    assert sum(p.numel() for p in model.rgb_stream.parameters()) == 1_054_784  # MobileViT-XS to stride 16
    cpu = AgorpModel(get_config("cpu"))
    assert [p.shape for p in cpu.parameters()] == [p.shape for p in model.parameters()]


@pytest.mark.slow
@pytest.mark.parametrize("ablations", [[a] for a in ABLATIONS] + [list(ABLATIONS)])
def test_every_ablation_runs_forward_and_backward(ablations):
    config = get_config("tiny", ablations)
    model = _forward_backward(config, b=1, t=4)
    if "rgb_only" in ablations:
        assert model(*_inputs(config, 1, 2)[:1]).heatmaps.shape[0] == 1  # no depth input needed


def _param_names(model: torch.nn.Module) -> list[str]:
    return [name for name, _ in model.named_parameters()]


def test_rgb_only_has_no_depth_parameters_and_ignores_depth():
    config = get_config("tiny", ["rgb_only"])
    torch.manual_seed(0)
    model = AgorpModel(config).eval()
    assert model.depth_stream is None
    assert not any(n.startswith("depth_stream") for n in _param_names(model))
    rgb, depth = _inputs(config, 1, 4)
    with torch.no_grad():
        a = model(rgb, depth)
        b = model(rgb, torch.rand_like(depth) * 5.0)
        c = model(rgb, None)
    for x, y, z in zip(a, b, c, strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=0)
        torch.testing.assert_close(x, z, rtol=0, atol=0)
    assert (a.peak_depth_m == 0).all()


def test_full_model_depends_on_depth():
    config = get_config("tiny")
    torch.manual_seed(0)
    model = AgorpModel(config).eval()
    rgb, depth = _inputs(config, 1, 2)
    with torch.no_grad():
        a, b = model(rgb, depth), model(rgb, depth * 0.5)
    assert not torch.equal(a.heatmaps, b.heatmaps)


def test_no_spatial_attention_has_no_7x1_conv_and_identity_masks():
    config = get_config("tiny", ["no_spatial_attention"])
    torch.manual_seed(0)
    model = AgorpModel(config)
    assert all(g.spatial is None for g in model.gates)
    assert not any(".spatial." in n for n in _param_names(model))
    rgb, depth = _inputs(config, 1, 2)
    frames = model.forward_frames(rgb[0], depth[0])
    for m in (*frames.masks_rgb, *frames.masks_depth):
        assert torch.equal(m, torch.ones_like(m))
    full = AgorpModel(get_config("tiny"))
    assert all(tuple(g.spatial.kernel_size) == (7, 1) for g in full.gates)
    frames = full.forward_frames(rgb[0], depth[0])
    assert not torch.equal(frames.masks_rgb[0], torch.ones_like(frames.masks_rgb[0]))


def test_no_channel_attention_has_no_se_parameters():
    config = get_config("tiny", ["no_channel_attention"])
    model = AgorpModel(config)
    assert all(g.excitation is None for g in model.gates)
    assert not any(".excitation." in n for n in _param_names(model))
    gate = model.gates[0]
    f_rgb, f_d = torch.randn(2, gate.channels, 8, 8), torch.randn(2, gate.channels, 8, 8)
    out = gate(f_rgb, f_d)
    assert torch.equal(out.weight_rgb, torch.ones_like(out.weight_rgb))
    torch.testing.assert_close(out.fused, out.mask_rgb * f_rgb + out.mask_depth * f_d)


def test_no_attention_baseline_is_a_plain_sum():
    gate = CrossModalAttentionGate(6, spatial=False, channel=False)
    assert len(list(gate.parameters())) == 0
    f_rgb, f_d = torch.randn(2, 6, 5, 7), torch.randn(2, 6, 5, 7)
    torch.testing.assert_close(gate(f_rgb, f_d).fused, f_rgb + f_d)


def test_cmag_follows_the_paper_formula():
    torch.manual_seed(0)
    gate = CrossModalAttentionGate(8, reduction=4)
    f_rgb, f_d = torch.randn(2, 8, 9, 6), torch.randn(2, 8, 9, 6)
    out = gate(f_rgb, f_d)
    masks = torch.sigmoid(gate.spatial(torch.cat([f_rgb, f_d], 1)))
    m_rgb, m_d = masks[:, :1], masks[:, 1:]
    pooled = torch.cat([(m_rgb * f_rgb).mean((2, 3)), (m_d * f_d).mean((2, 3))], 1)
    v = torch.sigmoid(gate.excitation(pooled))
    v_rgb, v_d = v[:, :8, None, None], v[:, 8:, None, None]
    torch.testing.assert_close(out.fused, v_rgb * (m_rgb * f_rgb) + v_d * (m_d * f_d))
    torch.testing.assert_close(out.mask_rgb, m_rgb)
    # the 7x1 kernel mixes 7 rows and one column: a change in one column stays in that column
    g = f_rgb.clone()
    g[..., 3] += 1.0
    delta = (gate(g, f_d).mask_rgb - out.mask_rgb).abs().sum(dim=(0, 1, 2))
    assert delta[3] > 0 and torch.all(delta[torch.arange(6) != 3] == 0)


def test_no_oatt_outputs_the_single_frame_peaks():
    config = get_config("tiny", ["no_oatt"])
    torch.manual_seed(0)
    model = AgorpModel(config)
    assert model.temporal.oatt is None
    assert not any("oatt" in n for n in _param_names(model))
    rgb, depth = _inputs(config, 2, 4)
    out = model(rgb, depth)
    assert torch.equal(out.keypoints_uv_px, out.peaks_uv_px)
    assert torch.equal(out.depth_m, out.peak_depth_m)
    assert torch.equal(out.keep, torch.ones_like(out.keep))


def test_zero_mask_has_no_mask_parameter():
    model = AgorpModel(get_config("tiny", ["zero_mask"]))
    assert model.temporal.oatt.embedding.mask_token is None
    assert not any("mask_token" in n for n in _param_names(model))
    assert any("mask_token" in n for n in _param_names(AgorpModel(get_config("tiny"))))


def test_heatmaps_are_raw_heatmaps_down_weighted_by_occlusion():
    config = get_config("tiny")
    torch.manual_seed(0)
    model = AgorpModel(config).eval()
    rgb, depth = _inputs(config, 1, 2)
    with torch.no_grad():
        frames = model.forward_frames(rgb[0], depth[0])
        fused = [
            g(fr, fd).fused
            for g, fr, fd in zip(
                model.gates, model.rgb_stream(rgb[0]), model.depth_stream(depth[0]), strict=True
            )
        ]
        raw = model.heatmap_head.raw(fused)
    torch.testing.assert_close(frames.heatmaps, raw * (1.0 - frames.occlusion))
    assert tuple(frames.occlusion.shape[-2:]) == config.heatmap_size


def test_flip_test_is_the_mean_of_both_looks_and_mirror_equivariant():
    config = get_config("tiny")
    torch.manual_seed(0)
    plain = AgorpModel(config).eval()
    flipped = AgorpModel(dataclasses.replace(config, flip_test=True)).eval()
    flipped.load_state_dict(plain.state_dict())
    rgb, depth = _inputs(config, 1, 3)
    rgb, depth = rgb[0], depth[0]
    swap = list(FLIP_PERMUTATION)
    with torch.no_grad():
        one = plain.forward_frames(rgb, depth)
        mirror = plain.forward_frames(rgb.flip(-1), depth.flip(-1))
        both = flipped.forward_frames(rgb, depth)
        both_of_mirror = flipped.forward_frames(rgb.flip(-1), depth.flip(-1))
    torch.testing.assert_close(both.heatmaps, 0.5 * (one.heatmaps + mirror.heatmaps.flip(-1)[:, swap]))
    logits = 0.5 * (one.occlusion_logits + mirror.occlusion_logits.flip(-1))
    torch.testing.assert_close(both.occlusion, torch.sigmoid(logits))
    torch.testing.assert_close(both_of_mirror.heatmaps, both.heatmaps.flip(-1)[:, swap])
    w = config.image_width
    mirrored_uv = torch.stack([(w - 1) - both.peaks_uv_px[..., 0], both.peaks_uv_px[..., 1]], dim=-1)[:, swap]
    torch.testing.assert_close(both_of_mirror.peaks_uv_px, mirrored_uv, atol=1e-4, rtol=0)
    assert torch.equal(both.masks_rgb[0], one.masks_rgb[0])
    plain.train(), flipped.train()  # training takes one look: its augmentation mirrors instead
    torch.manual_seed(1)
    train_one = plain.forward_frames(rgb, depth).heatmaps
    torch.manual_seed(1)
    torch.testing.assert_close(flipped.forward_frames(rgb, depth).heatmaps, train_one)


def test_peaks_recover_subpixel_gaussian_centres():
    g = torch.Generator().manual_seed(3)
    kp = torch.rand(4, 17, 2, generator=g) * torch.tensor([150.0, 110.0]) + 5.0  # input px, stride 4
    heatmaps = 0.9 * gaussian_heatmaps(kp, (30, 40), stride=4, sigma=2.0)
    peaks = heatmap_peaks(heatmaps, stride=4, window=5, beta=20.0)
    assert (peaks.uv_px - kp).abs().max() < 0.06 * 4  # 0.06 heatmap px
    torch.testing.assert_close(peaks.confidence, heatmaps.flatten(2).max(2).values)
    # a second, lower mode far away does not pull the estimate (local window)
    heatmaps = heatmaps + 0.5 * gaussian_heatmaps(kp.flip(0), (30, 40), stride=4, sigma=2.0)
    far = (kp - kp.flip(0)).norm(dim=-1) > 40
    error = (heatmap_peaks(heatmaps, stride=4, window=5, beta=20.0).uv_px - kp).norm(dim=-1)
    assert error[far].max() < 0.3


def test_peaks_are_differentiable_and_sampling_reads_pixels():
    heatmaps = gaussian_heatmaps(torch.tensor([[[30.0, 20.0]]]), (16, 16), 4, 1.5).requires_grad_()
    peaks = heatmap_peaks(heatmaps, stride=4)
    peaks.uv_px.sum().backward()
    assert heatmaps.grad.abs().sum() > 0
    depth = torch.arange(12.0).reshape(1, 1, 3, 4)
    uv = torch.tensor([[[0.0, 0.0], [3.0, 2.0], [1.2, 0.9]]])
    assert sample_at(depth, uv, 1, mode="nearest")[0, :, 0].tolist() == [0.0, 11.0, 5.0]


def test_tcn_is_causal():
    torch.manual_seed(0)
    tcn = IntentionTCN(get_config("tiny").intention).eval()
    uv, z = torch.rand(2, 8, 17, 2), torch.rand(2, 8, 17) * 3
    a = tcn(uv, z)
    uv2 = uv.clone()
    uv2[:, 5:] += 0.3
    b = tcn(uv2, z)
    assert torch.equal(a[:, :5], b[:, :5]) and not torch.equal(a[:, 5:], b[:, 5:])
    assert tuple(a.shape) == (2, 8, 12)


def test_tcn_features_separate_position_from_pose():
    tcn = IntentionTCN(get_config("tiny").intention, depth_scale_m=4.0)
    uv, z = torch.rand(1, 2, 17, 2), 1.0 + torch.rand(1, 2, 17)
    f = tcn.features(uv, z)
    moved = tcn.features(uv + torch.tensor([0.1, -0.05]), z)
    torch.testing.assert_close(f[..., :51], moved[..., :51])  # a shifted person holds the same pose
    torch.testing.assert_close(moved[..., 51:53] - f[..., 51:53], torch.tensor([0.1, -0.05]).expand(1, 2, 2))
    torch.testing.assert_close(f[..., 53], z.mean(-1) / 4.0)
    torch.testing.assert_close(f[0, 0, :2], (uv[0, 0, 0] - uv[0, 0].mean(0)) * z[0, 0].mean())


def test_parameter_counts_per_component():
    counts = {}
    for name in ("tiny", "cpu", "paper"):
        model = AgorpModel(get_config(name))
        counts[name] = sum(p.numel() for p in model.parameters())
    assert counts["cpu"] == counts["paper"]  # same architecture, smaller input
    assert counts["tiny"] < counts["cpu"] / 5


def test_ablation_names_and_validation():
    config = with_ablations(get_config("tiny"), ["zero_mask", "rgb_only"])
    assert config.name == "tiny+rgb_only+zero_mask" and config.ablations == ("rgb_only", "zero_mask")
    assert set(ABLATIONS) == {
        "no_spatial_attention",
        "no_channel_attention",
        "no_oatt",
        "rgb_only",
        "zero_mask",
    }
    with pytest.raises(AgorpInputError, match="no_depth"):
        get_config("tiny", ["no_depth"])
    with pytest.raises(AgorpInputError, match="config 'huge'"):
        get_config("huge")


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"image_height": 100}, "image_height"),
        ({"image_width": 0}, "image_width"),
        ({"rgb_backbone": "resnet18"}, "rgb_backbone"),
        ({"no_oatt": 1}, "no_oatt"),
        ({"sequence_length": 0}, "sequence_length"),
    ],
)
def test_config_rejects_bad_fields(change, field):
    with pytest.raises(AgorpInputError, match=field):
        dataclasses.replace(get_config("tiny"), **change)


def test_sub_config_validation_and_round_trip():
    with pytest.raises(AgorpInputError, match="heads"):
        OattConfig(width=30, heads=4)
    with pytest.raises(AgorpInputError, match="threshold_init"):
        OattConfig(threshold_init=1.5)
    for name in ("tiny", "cpu", "paper"):
        config = get_config(name, ["zero_mask"])
        assert config_from_dict(config.to_dict()) == config
    data = get_config("tiny").to_dict()
    data["oatt"]["bogus"] = 1
    with pytest.raises(AgorpInputError, match="bogus"):
        config_from_dict(data, source="x.pt")
