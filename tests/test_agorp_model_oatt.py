"""OATT: joints under the learnable threshold become the [MASK] token (zeros with zero_mask), the
hard gate trains theta through its straight-through surrogate, masked tokens are recovered from the
others, and with every joint visible the recovered output depends on the inputs."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from torch import nn

from agorp.errors import AgorpInputError
from agorp.model import JointObservations, TemporalModel, get_config
from agorp.model.oatt import OcclusionAwareTemporalTransformer

torch.set_num_threads(1)


def _obs(b: int = 2, t: int = 8, seed: int = 0, confidence: float | None = None) -> JointObservations:
    g = torch.Generator().manual_seed(seed)
    conf = torch.rand(b, t, 17, generator=g) if confidence is None else torch.full((b, t, 17), confidence)
    return JointObservations(
        torch.rand(b, t, 17, 2, generator=g),
        conf,
        torch.rand(b, t, 17, generator=g),
        1.0 + 3.0 * torch.rand(b, t, 17, generator=g),
    )


def _oatt(zero_mask: bool = False, seed: int = 0) -> OcclusionAwareTemporalTransformer:
    torch.manual_seed(seed)
    config = get_config("tiny")
    oatt = OcclusionAwareTemporalTransformer(config.oatt, config.sequence_length, zero_mask=zero_mask).eval()
    nn.init.normal_(oatt.head[-1].weight, std=0.5)  # a trained-looking head, not the near-zero initial one
    return oatt


def _replace(obs: JointObservations, index: tuple, **values: float) -> JointObservations:
    fields = obs._asdict()
    for name, value in values.items():
        x = fields[name].clone()
        x[index] = value
        fields[name] = x
    return JointObservations(**fields)


def test_joint_under_threshold_becomes_the_mask_token():
    oatt = _oatt()
    theta = float(oatt.embedding.threshold.detach())
    obs = _replace(_obs(confidence=0.9), (0, 3, 9), confidence=theta - 0.01)
    content, keep = oatt.embedding.content(obs)
    assert keep[0, 3, 9] == 0 and keep.sum() == keep.numel() - 1
    assert torch.equal(content[0, 3, 9], oatt.embedding.mask_token.detach())
    # the masked token carries nothing of its observation
    moved = _replace(obs, (0, 3, 9), uv_norm=0.123, occlusion=0.9, depth_m=0.7)
    assert torch.equal(oatt.embedding.content(moved)[0][0, 3, 9], content[0, 3, 9])
    # it keeps its joint and time encodings
    tokens, _ = oatt.embedding(obs)
    expected = oatt.embedding.mask_token + oatt.embedding.joint_encoding[9] + oatt.embedding.time_encoding[3]
    torch.testing.assert_close(tokens[0, 3, 9], expected)
    # its recovered position is the absolute regression, not its peak
    out = oatt(obs)
    out_moved = oatt(_replace(obs, (0, 3, 9), uv_norm=0.123))
    torch.testing.assert_close(out.uv_norm[0, 3, 9], out_moved.uv_norm[0, 3, 9])


def test_zero_mask_tokens_are_zero():
    oatt = _oatt(zero_mask=True)
    assert oatt.embedding.mask_token is None
    theta = float(oatt.embedding.threshold.detach())
    obs = _replace(_obs(confidence=0.9), (1, 0, 4), confidence=theta / 2)
    content, keep = oatt.embedding.content(obs)
    assert keep[1, 0, 4] == 0
    assert torch.equal(content[1, 0, 4], torch.zeros_like(content[1, 0, 4]))
    assert content[1, 0, 5].abs().sum() > 0


def test_threshold_is_learned_through_the_straight_through_gate():
    oatt = _oatt().train()
    obs = _obs()
    keep = oatt.embedding.keep_gate(obs.confidence)
    assert set(keep.unique().tolist()) <= {0.0, 1.0}  # hard in the forward pass
    assert torch.equal(keep, (obs.confidence >= oatt.embedding.threshold).float())
    out = oatt(obs)
    (out.uv_norm - 0.5).abs().sum().backward()
    assert oatt.embedding.threshold_logit.grad is not None and oatt.embedding.threshold_logit.grad != 0
    # a higher initial threshold masks more
    config = get_config("tiny")
    strict = OcclusionAwareTemporalTransformer(
        type(config.oatt)(**{**config.oatt.__dict__, "threshold_init": 0.8}), config.sequence_length
    )
    assert strict.embedding.keep_gate(obs.confidence).sum() < keep.sum()


def test_visible_output_depends_on_the_inputs_and_attention_mixes_joints():
    oatt = _oatt()
    obs = _obs(confidence=0.95)
    out = oatt(obs)
    assert bool((out.keep == 1).all())
    moved = _replace(obs, (0, 2, 5), uv_norm=0.9)
    out_moved = oatt(moved)
    assert not torch.allclose(out.uv_norm[0, 2, 5], out_moved.uv_norm[0, 2, 5])  # its own peak
    assert not torch.allclose(out.uv_norm[0, 6, 11], out_moved.uv_norm[0, 6, 11])  # another joint, frame
    torch.testing.assert_close(out.uv_norm[1], out_moved.uv_norm[1])  # sequences are independent
    deeper = oatt(_replace(obs, (0, 2, 5), depth_m=3.9))
    assert not torch.allclose(out.depth_m[0, 2, 5], deeper.depth_m[0, 2, 5])


def test_masked_joint_is_recovered_from_its_neighbours():
    oatt = _oatt()
    theta = float(oatt.embedding.threshold.detach())
    obs = _replace(_obs(confidence=0.95), (0, 4, 7), confidence=theta / 3)
    out = oatt(obs)
    changed = oatt(_replace(obs, (0, 3, 7), uv_norm=0.05))  # the same joint one frame earlier
    assert not torch.allclose(out.uv_norm[0, 4, 7], changed.uv_norm[0, 4, 7])
    assert not torch.allclose(out.depth_m[0, 4, 7], changed.depth_m[0, 4, 7])


def test_shorter_window_uses_the_newest_time_encodings():
    oatt = _oatt()
    obs = _obs(t=3)
    tokens, _ = oatt.embedding(obs)
    content, _ = oatt.embedding.content(obs)
    torch.testing.assert_close(
        tokens[0, 2, 0],
        content[0, 2, 0] + oatt.embedding.joint_encoding[0] + oatt.embedding.time_encoding[-1],
    )
    assert tuple(oatt(obs).uv_norm.shape) == (2, 3, 17, 2)


def test_initial_model_passes_visible_peaks_and_measured_depth_through():
    torch.manual_seed(0)
    model = TemporalModel(get_config("tiny")).eval()
    obs = _obs(confidence=0.95)
    out = model(obs)
    assert (out.uv_norm - obs.uv_norm).abs().max() < 0.05  # residuals start near zero
    assert (out.depth_m - obs.depth_m).abs().max() < 0.2
    torch.testing.assert_close(out.intention_probs.sum(-1), torch.ones(2, 8))


def test_rgb_only_oatt_ignores_depth():
    torch.manual_seed(0)
    model = TemporalModel(get_config("tiny", ["rgb_only"])).eval()
    obs = _obs()
    a = model(obs)
    b = model(obs._replace(depth_m=obs.depth_m * 0.3))
    assert all(torch.equal(x, y) for x, y in zip(a, b, strict=True))


def test_kept_joints_pass_outputs_kept_peaks_unchanged_and_still_recovers_masked_ones():
    config = get_config("tiny")
    torch.manual_seed(0)
    refine = OcclusionAwareTemporalTransformer(config.oatt, config.sequence_length).eval()
    nn.init.normal_(refine.head[-1].weight, std=0.5)
    passing = OcclusionAwareTemporalTransformer(
        dataclasses.replace(config.oatt, kept_joints="pass"), config.sequence_length
    ).eval()
    passing.load_state_dict(refine.state_dict())  # the same weights: an inference choice
    obs = _obs(seed=3)
    out_r, out_p = refine(obs), passing(obs)
    kept = out_p.keep.bool()
    assert kept.any() and (~kept).any()
    assert torch.equal(out_p.uv_norm[kept], obs.uv_norm[kept])
    assert not torch.allclose(out_r.uv_norm[kept], obs.uv_norm[kept])  # refine moves them
    torch.testing.assert_close(out_p.uv_norm[~kept], out_r.uv_norm[~kept])  # masked: recovered alike
    torch.testing.assert_close(out_p.depth_m, out_r.depth_m)  # depth is refined either way


def test_kept_joints_rejects_unknown_choice():
    with pytest.raises(AgorpInputError, match="kept_joints"):
        dataclasses.replace(get_config("tiny").oatt, kept_joints="keep")


def test_masked_joints_from_last_kept_displaces_the_newest_kept_observation():
    config = get_config("tiny")
    oatt_config = dataclasses.replace(config.oatt, masked_joints="from_last_kept")
    torch.manual_seed(0)
    oatt = OcclusionAwareTemporalTransformer(oatt_config, config.sequence_length).eval()
    nn.init.zeros_(oatt.head[-1].weight)  # outputs = the biases: zero displacement, absolute 0.5
    obs = _obs(confidence=0.9, seed=4)
    theta = float(oatt.embedding.threshold.detach())
    low = obs.confidence.clone()
    low[0, 3:, 5] = theta - 0.1  # joint 5 masked from frame 3 on: anchored at frame 2
    low[1, :, 7] = theta - 0.1  # joint 7 of the second window never kept: absolute
    obs = obs._replace(confidence=low)
    out = oatt(obs)
    for t in range(3, 8):
        torch.testing.assert_close(out.uv_norm[0, t, 5], obs.uv_norm[0, 2, 5])
        torch.testing.assert_close(out.depth_m[0, t, 5], obs.depth_m[0, 2, 5])
    torch.testing.assert_close(out.uv_norm[1, :, 7], torch.full((8, 2), 0.5))
    # the masked observation itself is never the anchor
    moved = obs._replace(
        uv_norm=obs.uv_norm.clone().index_put_(
            (torch.tensor(0), torch.tensor(4), torch.tensor(5)), torch.tensor([0.9, 0.1])
        )
    )
    torch.testing.assert_close(oatt(moved).uv_norm[0, 4, 5], out.uv_norm[0, 4, 5])


@pytest.mark.parametrize("gate_logit", [40.0, -40.0])
def test_masked_joints_gated_blends_the_masked_observation_with_the_regression(gate_logit):
    config = get_config("tiny")
    oatt_config = dataclasses.replace(config.oatt, masked_joints="gated")
    torch.manual_seed(0)
    oatt = OcclusionAwareTemporalTransformer(oatt_config, config.sequence_length).eval()
    absolute = OcclusionAwareTemporalTransformer(config.oatt, config.sequence_length).eval()
    absolute.load_state_dict(oatt.state_dict(), strict=False)  # the same weights, no gate
    nn.init.zeros_(oatt.observation_gate[-1].weight)
    nn.init.constant_(oatt.observation_gate[-1].bias, gate_logit)  # g = 1 (observation) or 0 (regression)
    obs = _obs(seed=5)
    out, reference = oatt(obs), absolute(obs)
    masked = ~out.keep.bool()
    assert masked.any() and (~masked).any()
    expected = obs.uv_norm[masked] if gate_logit > 0 else reference.uv_norm[masked]
    torch.testing.assert_close(out.uv_norm[masked], expected)
    torch.testing.assert_close(out.uv_norm[~masked], reference.uv_norm[~masked])  # kept: untouched
    torch.testing.assert_close(out.depth_m, reference.depth_m)  # depth is not gated


def test_masked_joints_gated_gate_sees_the_masked_observation():
    config = get_config("tiny")
    torch.manual_seed(0)
    oatt = OcclusionAwareTemporalTransformer(
        dataclasses.replace(config.oatt, masked_joints="gated"), config.sequence_length
    ).eval()
    obs = _obs(seed=6)
    masked = ~oatt(obs).keep.bool()
    b, t, k = (int(i[0]) for i in torch.nonzero(masked, as_tuple=True))
    moved = _replace(obs, (b, t, k), occlusion=float(1.0 - obs.occlusion[b, t, k]))
    # the token is the [MASK] embedding either way, so only the gate can see the change
    assert not torch.allclose(oatt(moved).uv_norm[b, t, k], oatt(obs).uv_norm[b, t, k])


def test_checkpoint_config_without_masked_joints_loads_as_absolute():
    from agorp.model.config import config_from_dict

    data = get_config("cpu").to_dict()
    del data["oatt"]["masked_joints"], data["oatt"]["kept_joints"]
    oatt = config_from_dict(data).oatt
    assert (oatt.masked_joints, oatt.kept_joints) == ("absolute", "refine")
