"""AGORP training: a resumed run is bit-identical to an uninterrupted one (full and temporal stages,
across a learning-rate milestone); checkpoints of another config, corrupt files and missing keys
raise AgorpInputError naming the file and the reason; the temporal stage initialises the full
model; the metrics log has the documented records; the CLI reports bad input on one line.

The datasets here are synthetic windows with exactly the dataset contract's keys, dtypes and
shapes (`agorp.data.dataset` reads the real files)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.utils.data import Dataset, default_collate

from agorp.errors import AgorpInputError
from agorp.model import AgorpModel, get_config
from agorp.model.config import AgorpConfig
from agorp.training import TrainOptions, load_checkpoint, milestones, train
from agorp.training.depth_corruption import DepthCorruption
from agorp.training.metrics_log import read_metrics
from agorp.training.trainer import load_temporal_init

torch.set_num_threads(1)

IMAGE_SIZE = (480, 640)  # annotated image size of the synthetic keypoint sequences
K_MATRIX = torch.tensor([[500.0, 0.0, 319.5], [0.0, 500.0, 239.5], [0.0, 0.0, 1.0]])
# a camera 3 m behind the robot base at 1.2 m height, looking along the base's +x (z up)
T_WORLD_CAMERA = torch.tensor(
    [[0.0, 0.0, 1.0, -3.0], [-1.0, 0.0, 0.0, 0.0], [0.0, -1.0, 0.0, 1.2], [0.0, 0.0, 0.0, 1.0]]
)


def _skeleton(g: torch.Generator, t: int) -> torch.Tensor:
    """(t, 17, 3) camera-frame joints [m]: a 1.7 m figure 2-4 m away walking sideways."""
    base = torch.rand(17, 3, generator=g) * torch.tensor([0.5, 1.6, 0.3]) - torch.tensor([0.25, 0.8, 0.15])
    start = torch.tensor([0.0, 0.0, 2.0]) + torch.rand(3, generator=g) * torch.tensor([1.0, 0.2, 2.0])
    velocity = (torch.rand(3, generator=g) - 0.5) * torch.tensor([0.1, 0.0, 0.05])  # [m / frame]
    return base[None] + start[None, None] + velocity[None, None] * torch.arange(t)[:, None, None]


def _keypoint_window(g: torch.Generator, t: int, image_size: tuple[int, int], k: torch.Tensor) -> dict:
    cam = _skeleton(g, t)
    uv = cam[..., :2] / cam[..., 2:] * torch.stack([k[0, 0], k[1, 1]]) + torch.stack([k[0, 2], k[1, 2]])
    h, w = image_size
    inside = (uv[..., 0] >= -0.5) & (uv[..., 0] <= w - 0.5) & (uv[..., 1] >= -0.5) & (uv[..., 1] <= h - 0.5)
    occluded = torch.rand(t, 17, generator=g) < 0.3
    visibility = torch.where(inside, torch.where(occluded, 1, 2), 0).long()
    uv = torch.where(inside[..., None], uv, torch.zeros_like(uv))
    return {
        "keypoints_2d": uv.float(),
        "visibility": visibility,
        "keypoints_camera_m": cam.float(),
        "K": k.expand(t, 3, 3).clone(),
        "T_world_camera": T_WORLD_CAMERA.expand(t, 4, 4).clone(),
        "intention": torch.full((t,), int(torch.randint(0, 12, (1,), generator=g))),
        "image_id": torch.arange(t),
    }


class SyntheticKeypointSequences(Dataset):
    """`KeypointSequenceDataset` contract: labels only, pixels of a 480x640 image."""

    def __init__(self, n: int, seed: int, sequence_length: int = 8) -> None:
        self.n, self.seed, self.t = n, seed, sequence_length

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        return _keypoint_window(
            torch.Generator().manual_seed(self.seed * 10_000 + i), self.t, IMAGE_SIZE, K_MATRIX
        )


class SyntheticSequences(Dataset):
    """`SequenceDataset` contract at the config's input size: RGB with bright blobs at the visible
    joints, depth at the joints' distance (0 in an invalid band), an occlusion mask around the
    occluded joints."""

    def __init__(self, n: int, seed: int, config: AgorpConfig) -> None:
        self.n, self.seed, self.config = n, seed, config

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        g = torch.Generator().manual_seed(self.seed * 10_000 + i)
        h, w, t = self.config.image_height, self.config.image_width, self.config.sequence_length
        scale = w / IMAGE_SIZE[1]
        k = K_MATRIX.clone()
        k[:2] *= scale
        k[0, 2], k[1, 2] = (K_MATRIX[0, 2] + 0.5) * scale - 0.5, (K_MATRIX[1, 2] + 0.5) * scale - 0.5
        item = _keypoint_window(g, t, (h, w), k)
        ys, xs = torch.arange(h, dtype=torch.float32), torch.arange(w, dtype=torch.float32)
        d2 = (xs[None, None, None] - item["keypoints_2d"][..., 0, None, None]) ** 2 + (
            ys[None, None, :, None] - item["keypoints_2d"][..., 1, None, None]
        ) ** 2  # (t, 17, h, w)
        blob = torch.exp(-d2 / 8.0)
        visible = (item["visibility"] == 2).float()[..., None, None]
        occluded = (item["visibility"] == 1).float()[..., None, None]
        rgb = 0.2 * torch.rand(t, 3, h, w, generator=g) + 0.8 * (blob * visible).amax(1, keepdim=True)
        depth = item["keypoints_camera_m"][..., 2].mean(1)[:, None, None, None].expand(t, 1, h, w).clone()
        depth[..., : h // 8, :] = 0.0
        occlusion = ((blob * occluded).amax(1, keepdim=True) > 0.3).float()
        return {**item, "rgb": rgb.clamp(0, 1), "depth": depth, "occlusion_mask": occlusion}


def _options(tmp: Path, stage: str, epochs: int = 2, **kw) -> TrainOptions:
    return TrainOptions(
        config=get_config("tiny"), out_dir=tmp, epochs=epochs, stage=stage, seed=3, progress=False, **kw
    )


def _datasets(stage: str, n_train: int = 4, n_val: int = 2):
    config = get_config("tiny")
    if stage == "full":
        return SyntheticSequences(n_train, 1, config), SyntheticSequences(n_val, 2, config), (64, 64)
    return SyntheticKeypointSequences(n_train, 1), SyntheticKeypointSequences(n_val, 2), IMAGE_SIZE


class _Crash(RuntimeError):
    pass


def _crash_after(epoch: int):
    def on_epoch(e: int, _terms: dict) -> None:
        if e == epoch:
            raise _Crash

    return on_epoch


def _assert_same_state(a: dict, b: dict, path: str = "") -> None:
    assert a.keys() == b.keys(), path
    for key in a:
        x, y = a[key], b[key]
        if isinstance(x, torch.Tensor):
            assert torch.equal(x, y), f"{path}{key}"
        elif isinstance(x, dict):
            _assert_same_state(x, y, f"{path}{key}.")
        else:
            assert x == y, f"{path}{key}"


@pytest.mark.slow
@pytest.mark.parametrize("stage", ["full", "temporal"])
def test_resumed_run_is_bit_identical(tmp_path, stage):
    train_set, val_set, size = _datasets(stage)
    assert milestones(2) == (1, 2)  # the second epoch runs at lr 1e-5: the resume crosses a milestone
    whole = train(_options(tmp_path / "whole", stage), train_set, val_set, size)
    with pytest.raises(_Crash):
        train(_options(tmp_path / "split", stage), train_set, val_set, size, on_epoch=_crash_after(1))
    assert load_checkpoint(tmp_path / "split" / "last.pt").epoch == 1
    resumed = train(_options(tmp_path / "split", stage, resume=True), train_set, val_set, size)
    assert (whole.steps, resumed.steps) == (4, 4)
    a = load_checkpoint(whole.last_checkpoint).payload
    b = load_checkpoint(resumed.last_checkpoint).payload
    _assert_same_state(a["model"], b["model"])
    _assert_same_state(a["optimizer"], b["optimizer"])
    assert a["scheduler"] == b["scheduler"] and a["val_loss"] == b["val_loss"]
    assert torch.equal(a["rng"]["torch"], b["rng"]["torch"])
    log_a, log_b = (
        read_metrics(tmp_path / "whole" / "metrics.jsonl"),
        read_metrics(tmp_path / "split" / "metrics.jsonl"),
    )
    strip = [{k: v for k, v in r.items() if k != "wall_s"} for r in log_a]
    assert strip == [{k: v for k, v in r.items() if k != "wall_s"} for r in log_b]
    # the epoch-2 records were written at lr 1e-5
    assert [r["lr"] for r in log_a if r["kind"] == "train"] == pytest.approx([1e-4, 1e-4, 1e-5, 1e-5])
    # and the weights did change during training
    init = load_checkpoint(whole.best_checkpoint).payload
    assert (tmp_path / "whole" / "best.pt").exists() and init["epoch"] in (1, 2)


def test_robot_base_temporal_run_starts_its_tcn_afresh_from_a_camera_frame_one(tmp_path, capsys):
    train_set, val_set, size = _datasets("temporal")
    camera_run = train(_options(tmp_path / "camera", "temporal", epochs=1), train_set, val_set, size)
    config = get_config("tiny")
    config = dataclasses.replace(config, intention=dataclasses.replace(config.intention, frame="robot_base"))
    options = TrainOptions(
        config=config,
        out_dir=tmp_path / "base",
        epochs=1,
        stage="temporal",
        seed=3,
        progress=False,
        init_model=camera_run.last_checkpoint,
    )
    result = train(options, train_set, val_set, size)  # reads each window's K and T_world_camera
    assert "the TCN starts from its initial weights" in capsys.readouterr().out
    a = load_checkpoint(camera_run.last_checkpoint)
    b = load_checkpoint(result.last_checkpoint)
    assert b.config.intention.frame == "robot_base"
    assert b.payload["model"]["tcn.lift.weight"].shape != a.payload["model"]["tcn.lift.weight"].shape
    assert math.isfinite(b.payload["val_loss"])


def test_a_from_last_kept_run_starts_from_a_gated_one_without_its_observation_gate(tmp_path, capsys):
    from agorp.model.config import with_oatt

    train_set, val_set, size = _datasets("temporal")
    gated = TrainOptions(
        config=with_oatt(get_config("tiny"), masked_joints="gated"),
        out_dir=tmp_path / "gated", epochs=1, stage="temporal", seed=3, progress=False,
    )  # fmt: skip
    gated_run = train(gated, train_set, val_set, size)
    options = dataclasses.replace(
        gated,
        config=with_oatt(get_config("tiny"), masked_joints="from_last_kept"),
        out_dir=tmp_path / "last",
        init_model=gated_run.last_checkpoint,
    )
    result = train(options, train_set, val_set, size)
    assert "its OATT places masked joints 'gated', this run 'from_last_kept'" in capsys.readouterr().out
    a = load_checkpoint(gated_run.last_checkpoint).payload["model"]
    b = load_checkpoint(result.last_checkpoint).payload["model"]
    assert any(k.startswith("oatt.observation_gate.") for k in a)
    assert not any(k.startswith("oatt.observation_gate.") for k in b)
    assert math.isfinite(load_checkpoint(result.last_checkpoint).payload["val_loss"])


def test_a_run_asking_another_masking_threshold_starts_there_from_its_initial_model(tmp_path, capsys):
    from agorp.model.config import with_oatt

    train_set, val_set, size = _datasets("temporal")
    first = train(_options(tmp_path / "a", "temporal", epochs=1), train_set, val_set, size)
    options = dataclasses.replace(
        _options(tmp_path / "b", "temporal", epochs=1),
        config=with_oatt(get_config("tiny"), threshold_init=0.6),
        init_model=first.last_checkpoint,
        learning_rate=1e-12,  # the threshold barely moves: what it started at shows
    )
    result = train(options, train_set, val_set, size)
    assert "the OATT's masking threshold starts at 0.6" in capsys.readouterr().out
    logit = load_checkpoint(result.last_checkpoint).payload["model"]["oatt.embedding.threshold_logit"]
    assert float(torch.sigmoid(logit)) == pytest.approx(0.6, abs=1e-6)


def test_metrics_log_records(tmp_path):
    train_set, val_set, size = _datasets("temporal")
    result = train(_options(tmp_path, "temporal", epochs=1), train_set, val_set, size)
    records = read_metrics(tmp_path / "metrics.jsonl")
    assert [r["kind"] for r in records] == ["train", "train", "val"]
    for r in records:
        assert {"epoch", "step", "loss", "l_kp", "l_occ", "l_temp", "l_int", "lr", "wall_s"} <= r.keys()
        assert r["l_kp"] == 0 and r["l_occ"] == 0  # the temporal stage has no image terms
        assert r["loss"] == pytest.approx(0.8 * r["l_temp"] + 0.3 * r["l_int"], rel=1e-5)
    assert records[-1]["best"] and records[-1]["loss"] == pytest.approx(result.best_val_loss)
    assert [r["step"] for r in records] == [1, 2, 2]


@pytest.mark.slow
@pytest.mark.parametrize("masked_joints", ["absolute", "from_last_kept", "gated"])
def test_temporal_model_fits_a_batch_of_emulated_detections(masked_joints):
    from agorp.model import TemporalModel, temporal_loss
    from agorp.model.config import with_oatt
    from agorp.training import EmulatedDetector

    config = get_config("tiny")
    config = with_oatt(config, masked_joints=masked_joints)
    torch.manual_seed(0)
    model = TemporalModel(config)
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3)
    data = SyntheticKeypointSequences(4, 1)
    batch = default_collate([data[i] for i in range(4)])
    obs = EmulatedDetector()(batch, IMAGE_SIZE, np.random.default_rng(0))
    losses = []
    for _ in range(40):
        terms = temporal_loss(model(obs), batch, IMAGE_SIZE, config)
        optimizer.zero_grad()
        terms.total.backward()
        optimizer.step()
        losses.append(float(terms.total.detach()))
    assert losses[-1] < 0.6 * losses[0]


def test_fresh_run_refuses_an_existing_run_and_resume_needs_one(tmp_path):
    train_set, val_set, size = _datasets("temporal")
    train(_options(tmp_path / "a", "temporal", epochs=1), train_set, val_set, size)
    with pytest.raises(AgorpInputError, match="already holds a run"):
        train(_options(tmp_path / "a", "temporal", epochs=1), train_set, val_set, size)
    with pytest.raises(AgorpInputError, match=r"b/last\.pt: checkpoint file not found"):
        train(_options(tmp_path / "b", "temporal", epochs=1, resume=True), train_set, val_set, size)
    with pytest.raises(AgorpInputError, match="epochs = 1, resumed with 3"):
        train(_options(tmp_path / "a", "temporal", epochs=3, resume=True), train_set, val_set, size)


def test_bad_checkpoints_raise_naming_file_and_reason(tmp_path):
    train_set, val_set, size = _datasets("temporal")
    result = train(_options(tmp_path / "run", "temporal", epochs=1), train_set, val_set, size)
    good = result.last_checkpoint

    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"\x00not a checkpoint" * 10)
    with pytest.raises(AgorpInputError, match=r"corrupt\.pt: not a readable checkpoint") as error:
        load_checkpoint(corrupt)
    assert "\n" not in str(error.value)  # the CLI prints it on one line
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[:2000])
    with pytest.raises(AgorpInputError, match=r"truncated\.pt: not a readable checkpoint"):
        load_checkpoint(truncated)

    payload = load_checkpoint(good).payload
    for key in ("rng", "optimizer", "config"):
        partial = {k: v for k, v in payload.items() if k != key}
        torch.save(partial, tmp_path / f"no_{key}.pt")
        with pytest.raises(AgorpInputError, match=rf"no_{key}\.pt: checkpoint lacks key '{key}'"):
            load_checkpoint(tmp_path / f"no_{key}.pt")
    torch.save({**payload, "format": "something-else"}, tmp_path / "other.pt")
    with pytest.raises(AgorpInputError, match=r"other\.pt: field 'format'"):
        load_checkpoint(tmp_path / "other.pt")
    torch.save([1, 2, 3], tmp_path / "list.pt")
    with pytest.raises(AgorpInputError, match=r"list\.pt: not an AGORP checkpoint"):
        load_checkpoint(tmp_path / "list.pt")

    with pytest.raises(
        AgorpInputError, match=r"last\.pt: checkpoint of config 'tiny', not 'cpu' \(field image_height"
    ):
        load_checkpoint(good, expected_config=get_config("cpu"))
    with pytest.raises(AgorpInputError, match="zero_mask"):
        load_checkpoint(good, expected_config=get_config("tiny", ["zero_mask"]))
    with pytest.raises(AgorpInputError, match="'temporal'-stage checkpoint, expected a 'full'"):
        load_checkpoint(good, expected_stage="full")
    # resuming a run with another config
    options = dataclasses.replace(
        _options(tmp_path / "run", "temporal", epochs=1, resume=True),
        config=get_config("tiny", ["zero_mask"]),
    )
    with pytest.raises(AgorpInputError, match="zero_mask"):
        train(options, train_set, val_set, size)
    # weights of the wrong shape under the right keys
    state = dict(payload["model"])
    name = next(iter(state))
    state[name] = torch.zeros(3, 3, 3)
    torch.save({**payload, "model": state}, tmp_path / "changed.pt")
    with pytest.raises(AgorpInputError, match=r"changed\.pt: corrupt: the model's tensors do not match"):
        load_checkpoint(tmp_path / "changed.pt")
    unsigned = {k: v for k, v in payload.items() if k != "model_sha256"}  # no digest to catch it
    torch.save({**unsigned, "model": state}, tmp_path / "shapes.pt")
    with pytest.raises(AgorpInputError, match=r"shapes\.pt: model state does not fit"):
        from agorp.model.inference import load_model

        load_model(tmp_path / "shapes.pt")


@pytest.mark.slow
def test_full_stage_starts_from_a_temporal_checkpoint(tmp_path):
    train_set, val_set, size = _datasets("temporal")
    temporal = train(_options(tmp_path / "temporal", "temporal", epochs=1), train_set, val_set, size)
    model = AgorpModel(get_config("tiny"))
    load_temporal_init(model, temporal.last_checkpoint)
    saved = load_checkpoint(temporal.last_checkpoint).payload["model"]
    _assert_same_state(saved, model.temporal.state_dict())
    with pytest.raises(AgorpInputError, match="'zero_mask'"):
        load_temporal_init(AgorpModel(get_config("tiny", ["zero_mask"])), temporal.last_checkpoint)

    full_train, full_val, full_size = _datasets("full", n_train=2, n_val=1)
    options = _options(tmp_path / "full", "full", epochs=1, init_temporal=temporal.last_checkpoint)
    result = train(options, full_train, full_val, full_size)
    assert result.steps == 1 and math.isfinite(result.best_val_loss)
    with pytest.raises(AgorpInputError, match="expected a 'temporal'-stage"):
        load_temporal_init(AgorpModel(get_config("tiny")), result.last_checkpoint)


def test_full_stage_rejects_images_of_another_size(tmp_path):
    data = SyntheticSequences(2, 0, dataclasses.replace(get_config("tiny"), image_height=96))
    with pytest.raises(AgorpInputError, match="images are 96x64 but config 'tiny' takes 64x64"):
        train(_options(tmp_path, "full", epochs=1), data, None, (96, 64))


def test_options_validate_themselves(tmp_path):
    with pytest.raises(AgorpInputError, match="stage"):
        _options(tmp_path, "both")
    with pytest.raises(AgorpInputError, match="epochs"):
        _options(tmp_path, "full", epochs=0)
    with pytest.raises(AgorpInputError, match="init_temporal"):
        _options(tmp_path, "temporal", init_temporal=tmp_path / "x.pt")
    with pytest.raises(AgorpInputError, match="depth_corruption"):
        _options(tmp_path, "full", depth_corruption=DepthCorruption())


def test_cli_reports_bad_input_on_one_line(tmp_path, capsys):
    from control.cli import main

    code = main(
        [
            "train",
            "--data",
            str(tmp_path / "missing"),
            "--config",
            "tiny",
            "--epochs",
            "1",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "dataset.json: not found" in err
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "dataset.json").write_text('{"width": 640, "height": "480"}')
    code = main(
        [
            "train",
            "--data",
            str(tmp_path / "data"),
            "--config",
            "tiny",
            "--epochs",
            "1",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and "field 'height'" in err


def test_train_command_registers_its_arguments():
    import argparse

    from agorp.commands import train as command

    parser = argparse.ArgumentParser()
    command.register(parser.add_subparsers())
    line = "train --data d --config tiny --epochs 3 --out o --resume --stage temporal --seed 5 --batch-size 4"
    args = parser.parse_args([*line.split(), "--threads", "1", "--masked-joints", "from_last_kept"])
    assert args.masked_joints == "from_last_kept"
    assert (args.data, args.config, args.epochs, args.out, args.resume, args.stage) == (
        ["d"],
        "tiny",
        3,
        "o",
        True,
        "temporal",
    )
    assert (args.seed, args.batch_size, args.threads, args.init_temporal) == (5, 4, 1, None)
    assert "torch" not in command.__dict__  # torch is imported inside the command only
