"""The AGORP model's configuration models (``agorp.model.config``): every preset builds and
round-trips through a checkpoint's plain data; each model refuses a bad value in one line naming
the class and the field, as an ``AgorpInputError``."""

import dataclasses
import json

import pytest

from agorp.errors import AgorpInputError
from agorp.model.config import (
    CONFIGS,
    AgorpConfig,
    DepthStreamConfig,
    DetectorConfig,
    HeadConfig,
    IntentionConfig,
    LossWeights,
    OattConfig,
    config_from_dict,
)


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_every_preset_round_trips_through_json(name):
    config = CONFIGS[name]
    assert config_from_dict(json.loads(json.dumps(config.to_dict())), "x.pt") == config


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: DepthStreamConfig(stem_channels=0), "DepthStreamConfig.stem_channels"),
        (lambda: DepthStreamConfig(blocks_per_stage=(1, 2)), "DepthStreamConfig.blocks_per_stage"),
        (lambda: DepthStreamConfig(blocks_per_stage=(1, -1, 2)), "DepthStreamConfig.blocks_per_stage"),
        (lambda: HeadConfig(peak_window=4), "HeadConfig.peak_window"),
        (lambda: HeadConfig(heatmap_sigma_px=float("nan")), "HeadConfig.heatmap_sigma_px"),
        (lambda: HeadConfig(se_reduction=True), "HeadConfig.se_reduction"),
        (lambda: OattConfig(heads=3), "OattConfig.heads"),
        (lambda: OattConfig(threshold_init=1.0), "OattConfig.threshold_init"),
        (lambda: OattConfig(masked_joints="nearest"), "OattConfig.masked_joints"),
        (lambda: IntentionConfig(dilations=()), "IntentionConfig.dilations"),
        (lambda: IntentionConfig(depth="fused"), "IntentionConfig.depth"),  # needs robot_base
        (lambda: DetectorConfig(threshold=0.0), "DetectorConfig.threshold"),
        (lambda: DetectorConfig(max_people=2.0), "DetectorConfig.max_people"),
        (lambda: LossWeights(occ=-0.5), "LossWeights.occ"),
        (lambda: AgorpConfig(name="x", image_height=100, image_width=96), "AgorpConfig.image_height"),
        (lambda: AgorpConfig(name="", image_height=96, image_width=96), "AgorpConfig.name"),
        (
            lambda: AgorpConfig(name="x", image_height=96, image_width=96, rgb_backbone="resnet"),
            "AgorpConfig.rgb_backbone",
        ),
        (lambda: dataclasses.replace(CONFIGS["crop"], zero_mask=1), "AgorpConfig.zero_mask"),
    ],
)
def test_a_bad_value_is_one_line_naming_the_field(make, field):
    with pytest.raises(AgorpInputError) as info:
        make()
    message = str(info.value)
    assert message.startswith(field) and "\n" not in message


def test_a_checkpoints_config_names_the_file_and_the_nested_field():
    data = CONFIGS["crop"].to_dict()
    data["oatt"]["heads"] = 3
    with pytest.raises(
        AgorpInputError, match=r"^run/last\.pt: AgorpConfig\.oatt\.heads: 3 must divide width"
    ):
        config_from_dict(data, "run/last.pt")
    with pytest.raises(AgorpInputError, match=r"AgorpConfig\.extra: unknown field"):
        config_from_dict({**CONFIGS["crop"].to_dict(), "extra": 1}, "run/last.pt")
