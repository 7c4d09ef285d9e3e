"""AGORP model configurations: frozen pydantic dataclasses (``robots.config_model``), and the named presets.

Presets (:data:`CONFIGS`, look up with :func:`get_config`):

- ``paper``: the paper's sizes (Sec. III): 480x640 RGB-D input, MobileViT-XS RGB stream, fusion at
  strides 4/8/16 (120x160, 60x80, 30x40), OATT with T = 8 frames x K = 17 tokens of width 256 and
  L = 4 layers, a 3-layer dilated TCN over 12 intentions.
- ``cpu``: the same architecture at 160x224 input (1/3 x 0.35 of 480x640, aspect 1.4 instead of
  1.33: 4:3 multiples of 32 are 96x128 or 192x256, too coarse or about 3 s per step), sized so that one
  training step on 2 sequences x 8 frames takes about 1.5 s on 2 CPU threads (measured on the
  development machine, 2 cores; 192x256 took about 3 s, 128x192 about 1 s).
- ``crop``: the same architecture on 128x96 person crops (top-down, as the HRNet and ViTPose
  baselines the paper compares with), a person 128 px tall instead of about 13 heatmap pixels in a
  160x224 frame; its OATT + TCN are those of the shipped temporal half (gated, kept joints passed).
- ``tiny``: for tests: MobileViT-XXS at 64x64, a 2-layer OATT of width 32; ``tiny_crop`` the same
  with a small person detector (top-down, for tests).

Ablations (Sec. IV-E, Table III, and the design choices of this implementation) are switches on the
config, applied with :func:`with_ablations`: ``no_spatial_attention``, ``no_channel_attention``,
``no_oatt``, ``rgb_only``, ``zero_mask``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import field
from typing import Annotated, Any, Literal, Self, get_args

from pydantic import BeforeValidator, Field, model_validator

from agorp.errors import AgorpInputError, invalid_input
from robots.config_model import (
    FieldError,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    PositiveInt,
    UnitInterval,
    as_tuple,
    config_model,
    from_mapping,
)

__all__ = [
    "ABLATIONS",
    "BACKBONE_CHANNELS",
    "CONFIGS",
    "AgorpConfig",
    "DepthStreamConfig",
    "DetectorConfig",
    "HeadConfig",
    "INTENTION_DEPTHS",
    "INTENTION_FRAMES",
    "IntentionConfig",
    "KEPT_JOINTS",
    "LossWeights",
    "MASKED_JOINTS",
    "OattConfig",
    "config_from_dict",
    "get_config",
    "with_ablations",
    "with_oatt",
]

NUM_KEYPOINTS = 17  # COCO order
NUM_INTENTIONS = 12  # robots.human.motion.Intention order
INPUT_MULTIPLE = 32  # MobileViT unfolds 2x2 patches of the stride-16 map: H and W must divide by 32

# Channels of timm's MobileViT `features_only` maps at strides 4, 8, 16 (out_indices 1, 2, 3).
# tests/test_agorp_model.py checks this table against timm.
BACKBONE_CHANNELS: dict[str, tuple[int, int, int]] = {
    "mobilevit_xxs": (24, 48, 64),
    "mobilevit_xs": (48, 64, 80),
    "mobilevit_s": (64, 96, 128),
}

ABLATIONS = ("no_spatial_attention", "no_channel_attention", "no_oatt", "rgb_only", "zero_mask")


_config = config_model(invalid_input)
KeptJoints = Literal["refine", "pass"]  # OattConfig.kept_joints
MaskedJoints = Literal["absolute", "from_last_kept", "gated"]  # OattConfig.masked_joints
IntentionFrame = Literal["camera", "robot_base"]  # IntentionConfig.frame
IntentionDepth = Literal["oatt", "fused"]  # IntentionConfig.depth
RgbBackbone = Literal[tuple(BACKBONE_CHANNELS)]  # AgorpConfig.rgb_backbone
KEPT_JOINTS = get_args(KeptJoints)
MASKED_JOINTS = get_args(MaskedJoints)
INTENTION_FRAMES = get_args(IntentionFrame)
INTENTION_DEPTHS = get_args(IntentionDepth)
Dropout = Annotated[float, Field(ge=0.0, lt=1.0)]
ImageSide = Annotated[int, Field(gt=0, multiple_of=INPUT_MULTIPLE)]  # MobileViT: a multiple of 32 px


@_config
class DepthStreamConfig:
    """Depthwise-separable CNN over (depth / depth_scale_m, valid) with the RGB stream's strides.

    Attributes:
        stem_channels: channels of the stride-2 stem convolution.
        blocks_per_stage: extra residual depthwise-separable blocks after each stride-2 block
            of the stages at strides 4, 8, 16.
    """

    stem_channels: PositiveInt = 16
    blocks_per_stage: Annotated[
        tuple[NonNegativeInt, NonNegativeInt, NonNegativeInt], BeforeValidator(as_tuple)
    ] = (1, 2, 2)


@_config
class HeadConfig:
    """Heatmap and occlusion heads (Sec. III-C), both at stride 4 of the input.

    Attributes:
        heatmap_channels: width of the heatmap decoder (the three fused scales are projected to it).
        occlusion_channels: width between the occlusion head's two transposed convolutions.
        se_reduction: squeeze-and-excitation reduction ratio in the CMAGs.
        heatmap_sigma_px: standard deviation of the target Gaussians [heatmap pixels, stride 4].
        peak_window: side of the window around the arg-max used by the soft-argmax [heatmap px], odd.
        peak_beta: inverse temperature of the soft-argmax inside that window [1 / heatmap value].
    """

    heatmap_channels: PositiveInt = 64
    occlusion_channels: PositiveInt = 32
    se_reduction: PositiveInt = 4
    heatmap_sigma_px: PositiveFloat = 2.0
    peak_window: PositiveInt = 5
    peak_beta: PositiveFloat = 20.0

    @model_validator(mode="after")
    def _odd_window(self) -> Self:
        if self.peak_window % 2 != 1:
            raise FieldError("peak_window", f"{self.peak_window} must be odd (a window centred on the peak)")
        return self


@_config
class OattConfig:
    """Occlusion-Aware Temporal Transformer (Sec. III-D).

    Attributes:
        width: token width D (256 in the paper).
        layers: number of (cross-attention, self-attention, feed-forward) layers L (4 in the paper).
        heads: attention heads; must divide ``width``.
        ffn_multiple: feed-forward hidden width as a multiple of ``width``.
        dropout: dropout probability on the outputs of the attention and feed-forward sublayers.
        threshold_init: initial confidence threshold theta in (0, 1) below which a joint is masked.
        threshold_temperature: temperature tau of the sigmoid surrogate gate sigmoid((c - theta) / tau)
            whose gradient trains theta (straight-through estimator).
        depth_scale_m: depth normalisation [m]: tokens see depth / depth_scale_m.
        default_depth_m: initial value [m] of the absolute depth output (a typical person distance).
        kept_joints: what the OATT outputs for a joint it keeps (confidence >= theta): "refine", its
            peak plus a learned residual (the paper's reading); "pass", the peak itself, so only
            masked joints are recovered (depth is refined either way: the sensor sees the body's
            surface, the target is the joint centre). An inference choice that needs no retraining;
            `agorp eval --kept-joints` compares both, and the choice is made on the validation split.
        masked_joints: how the OATT places a joint it masked: "absolute", a regression of its image
            coordinates (and depth) from the final token alone; "from_last_kept", the same joint's
            newest kept observation in the window (at or before this frame, never the masked
            observation itself) plus a learned displacement, or the absolute regression where the
            window has none; "gated", a learned blend of the masked observation and the absolute
            regression (the weight from the final token and the observation's features, so a
            low-confidence guess that the context confirms can be kept). Changes training;
            "absolute" for checkpoints that predate the field.
        canonical_focal: None, or the focal length the temporal half sees every camera with, as a
            multiple of the image height: the window's joints are zoomed about the principal point
            to ``fy = canonical_focal * H`` (``agorp.model.camera_window.canonical_zoom``) before the
            OATT and TCN and back after, so a person's apparent size means the same distance with
            any lens (square pixels). The OATT regresses depth partly from apparent size, which
            otherwise ties it to the focal lengths of its training cameras. An inference choice
            (it needs each frame's K); ``release --canonical-focal``.
    """

    width: PositiveInt = 256
    layers: PositiveInt = 4
    heads: PositiveInt = 8
    ffn_multiple: PositiveInt = 4
    dropout: Dropout = 0.1
    threshold_init: UnitInterval = 0.3
    threshold_temperature: PositiveFloat = 0.05
    depth_scale_m: PositiveFloat = 4.0
    default_depth_m: PositiveFloat = 2.5
    kept_joints: KeptJoints = "refine"
    masked_joints: MaskedJoints = "absolute"
    canonical_focal: PositiveFloat | None = None

    @model_validator(mode="after")
    def _heads_divide_width(self) -> Self:
        if self.width % self.heads != 0:
            raise FieldError("heads", f"{self.heads} must divide width = {self.width}")
        return self


@_config
class IntentionConfig:
    """Intention TCN (Sec. III-E): three residual dilated causal 1-D convolutions.

    Attributes:
        channels: hidden channels.
        kernel_size: temporal kernel size [frames].
        dilations: one dilation per residual layer (three in the paper).
        dropout: dropout probability inside each residual layer.
        frame: what the TCN reads (``agorp.model.intention_tcn``): ``"camera"``, the recovered
            joints in image coordinates and camera depth; ``"robot_base"``, the recovered joints
            back-projected into the robot base frame, relative to the person's mid-hip and heading,
            with the robot base's position seen from the person (needs the window's calibration).
        depth: which joint depths the TCN reads at run time: ``"oatt"``, the OATT's regressed
            depths (the TCN is part of the temporal model's forward pass); ``"fused"``, the depths
            after the fusion with the measured ones (``agorp.model.depth_fusion``), what the loop
            receives: the callers that fuse run the TCN again on the fused window
            (``TemporalModel.intention_probs``). Needs ``frame = "robot_base"``.
    """

    channels: PositiveInt = 128
    kernel_size: PositiveInt = 3
    dilations: Annotated[tuple[PositiveInt, ...], BeforeValidator(as_tuple), Field(min_length=1)] = (1, 2, 4)
    dropout: Dropout = 0.1
    frame: IntentionFrame = "camera"
    depth: IntentionDepth = "oatt"

    @model_validator(mode="after")
    def _fused_needs_robot_base(self) -> Self:
        if self.depth == "fused" and self.frame != "robot_base":
            raise FieldError("depth", "'fused' needs frame 'robot_base'")
        return self


@_config
class DetectorConfig:
    """The person detector of top-down AGORP (``agorp.model.person_detector``) on the full frame.

    Attributes:
        width: channels of its first stage (x2, x3, x4 in the deeper ones).
        input_height, input_width: the frame is resized to this [px] before detection.
        threshold: minimum centre score of a detection (chosen on val for F1, see ``agorp eval``).
        max_people: most detections per frame.
    """

    width: PositiveInt = 32
    input_height: PositiveInt = 120
    input_width: PositiveInt = 160
    threshold: UnitInterval = 0.3
    max_people: PositiveInt = 4


@_config
class LossWeights:
    """Multi-task loss weights (Sec. III-F) and the depth term this implementation adds to L_temp.

    Attributes:
        kp, occ, temp, intention: lambda_kp = 1.0, lambda_occ = 0.5, lambda_temp = 0.8, lambda_int = 0.3.
        temp_depth_per_m: weight of the depth L1 inside L_temp [1/m]; the coordinate L1 is in
            fractions of the image side, so 0.2 weighs 5 cm of depth like 1 % of the image.
    """

    kp: NonNegativeFloat = 1.0
    occ: NonNegativeFloat = 0.5
    temp: NonNegativeFloat = 0.8
    intention: NonNegativeFloat = 0.3
    temp_depth_per_m: NonNegativeFloat = 0.2


@_config
class AgorpConfig:
    """One AGORP model: input size, component sizes, loss weights and ablation switches.

    Attributes:
        name: preset name (``paper``, ``cpu``, ``tiny``), with ``+ablation`` suffixes when ablated.
        image_height, image_width: model input size [pixels]; multiples of 32.
        sequence_length: frames T in the OATT window (8 in the paper).
        rgb_backbone: timm MobileViT variant (key of :data:`BACKBONE_CHANNELS`).
        rgb_pretrained: load timm's ImageNet weights (needs network access); False offline.
        depth, heads, oatt, intention, loss: component configs.
        detector: the full-frame person detector of the top-down configuration (``crop``); None:
            the model takes whole frames.
        no_spatial_attention: CMAG spatial masks are 1 (no 7x1 convolution).
        no_channel_attention: CMAG channel weights are 1 (no squeeze-and-excitation).
        no_oatt: no temporal transformer; recovered keypoints are the single-frame peaks.
        rgb_only: no depth stream; the model ignores the depth input.
        zero_mask: masked OATT tokens carry zeros instead of a learned [MASK] embedding.
        flip_test: an inference choice: the heatmaps and occlusion map are averaged with those of
            the mirrored input, and so are the person detector's centre heatmap and box sizes (the
            detector and the image stage run twice per frame or crop; training ignores it).
    """

    name: Annotated[str, Field(min_length=1)]
    image_height: ImageSide
    image_width: ImageSide
    sequence_length: PositiveInt = 8
    rgb_backbone: RgbBackbone = "mobilevit_xs"
    rgb_pretrained: bool = False
    depth: DepthStreamConfig = field(default_factory=DepthStreamConfig)
    heads: HeadConfig = field(default_factory=HeadConfig)
    oatt: OattConfig = field(default_factory=OattConfig)
    intention: IntentionConfig = field(default_factory=IntentionConfig)
    loss: LossWeights = field(default_factory=LossWeights)
    detector: DetectorConfig | None = None
    no_spatial_attention: bool = False
    no_channel_attention: bool = False
    no_oatt: bool = False
    rgb_only: bool = False
    zero_mask: bool = False
    flip_test: bool = False

    @property
    def feature_channels(self) -> tuple[int, int, int]:
        """Channels of the fused maps at strides 4, 8, 16."""
        return BACKBONE_CHANNELS[self.rgb_backbone]

    @property
    def heatmap_size(self) -> tuple[int, int]:
        """(height, width) of the heatmaps and the occlusion map [pixels at stride 4]."""
        return self.image_height // 4, self.image_width // 4

    @property
    def ablations(self) -> tuple[str, ...]:
        """The ablation switches that are on, in :data:`ABLATIONS` order."""
        return tuple(a for a in ABLATIONS if getattr(self, a))

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (JSON-serialisable) that :func:`config_from_dict` reads back."""
        return dataclasses.asdict(self)


CONFIGS: dict[str, AgorpConfig] = {
    "paper": AgorpConfig(name="paper", image_height=480, image_width=640),
    "cpu": AgorpConfig(name="cpu", image_height=160, image_width=224),
    "crop": AgorpConfig(
        name="crop",
        image_height=128,
        image_width=96,
        oatt=OattConfig(kept_joints="pass", masked_joints="gated"),
        detector=DetectorConfig(),
    ),
    "tiny": AgorpConfig(
        name="tiny",
        image_height=64,
        image_width=64,
        rgb_backbone="mobilevit_xxs",
        depth=DepthStreamConfig(stem_channels=8, blocks_per_stage=(0, 1, 1)),
        heads=HeadConfig(heatmap_channels=16, occlusion_channels=8, heatmap_sigma_px=1.5, peak_window=3),
        oatt=OattConfig(width=32, layers=2, heads=2, ffn_multiple=2),
        intention=IntentionConfig(channels=16),
    ),
}
# tests: the tiny model as a top-down one (person detector, 64x64 crops)
CONFIGS["tiny_crop"] = dataclasses.replace(
    CONFIGS["tiny"],
    name="tiny_crop",
    intention=IntentionConfig(channels=16, frame="robot_base"),
    detector=DetectorConfig(width=8, input_height=60, input_width=80),
)


def get_config(name: str, ablations: tuple[str, ...] | list[str] = ()) -> AgorpConfig:
    """The preset ``name`` with the given ablation switches turned on."""
    if name not in CONFIGS:
        raise AgorpInputError(f"config {name!r}: unknown; choose one of {sorted(CONFIGS)}")
    return with_ablations(CONFIGS[name], ablations)


def with_ablations(config: AgorpConfig, ablations: tuple[str, ...] | list[str]) -> AgorpConfig:
    """``config`` with each switch in ``ablations`` (names from :data:`ABLATIONS`) turned on."""
    unknown = [a for a in ablations if a not in ABLATIONS]
    if unknown:
        raise AgorpInputError(f"ablation {unknown[0]!r}: unknown; choose from {list(ABLATIONS)}")
    if not ablations:
        return config
    switches = {a: True for a in ablations}
    name = "+".join([config.name, *[a for a in ABLATIONS if a in switches and not getattr(config, a)]])
    return dataclasses.replace(config, name=name, **switches)


def with_oatt(config: AgorpConfig, **changes: Any) -> AgorpConfig:
    """``config`` with the given :class:`OattConfig` fields changed (validated like any other)."""
    return dataclasses.replace(config, oatt=dataclasses.replace(config.oatt, **changes))


def config_from_dict(data: dict[str, Any], source: str = "config") -> AgorpConfig:
    """Rebuild an :class:`AgorpConfig` from :meth:`AgorpConfig.to_dict` output.

    Raises:
        AgorpInputError: naming ``source`` and the field when a field is missing, unknown or invalid.
    """
    return from_mapping(AgorpConfig, data, source)
