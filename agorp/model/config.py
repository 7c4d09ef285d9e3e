"""AGORP model configurations: frozen dataclasses that validate themselves, and the named presets.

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
from dataclasses import dataclass, field
from typing import Any

from agorp.errors import AgorpInputError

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
KEPT_JOINTS = ("refine", "pass")  # OattConfig.kept_joints
MASKED_JOINTS = ("absolute", "from_last_kept", "gated")  # OattConfig.masked_joints
INTENTION_FRAMES = ("camera", "robot_base")  # IntentionConfig.frame
INTENTION_DEPTHS = ("oatt", "fused")  # IntentionConfig.depth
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


def _fail(owner: str, name: str, value: Any, reason: str) -> None:
    raise AgorpInputError(f"{owner}.{name} = {value!r}: {reason}")


def _positive_int(owner: str, name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        _fail(owner, name, value, "must be a positive integer")


def _positive_float(owner: str, name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0.0:
        _fail(owner, name, value, "must be a positive number")


@dataclass(frozen=True)
class DepthStreamConfig:
    """Depthwise-separable CNN over (depth / depth_scale_m, valid) with the RGB stream's strides.

    Attributes:
        stem_channels: channels of the stride-2 stem convolution.
        blocks_per_stage: extra residual depthwise-separable blocks after each stride-2 block
            of the stages at strides 4, 8, 16.
    """

    stem_channels: int = 16
    blocks_per_stage: tuple[int, int, int] = (1, 2, 2)

    def __post_init__(self) -> None:
        _positive_int("DepthStreamConfig", "stem_channels", self.stem_channels)
        blocks = tuple(self.blocks_per_stage)
        if len(blocks) != 3 or any(isinstance(b, bool) or not isinstance(b, int) or b < 0 for b in blocks):
            _fail("DepthStreamConfig", "blocks_per_stage", blocks, "must be 3 non-negative integers")
        object.__setattr__(self, "blocks_per_stage", blocks)


@dataclass(frozen=True)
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

    heatmap_channels: int = 64
    occlusion_channels: int = 32
    se_reduction: int = 4
    heatmap_sigma_px: float = 2.0
    peak_window: int = 5
    peak_beta: float = 20.0

    def __post_init__(self) -> None:
        for name in ("heatmap_channels", "occlusion_channels", "se_reduction", "peak_window"):
            _positive_int("HeadConfig", name, getattr(self, name))
        if self.peak_window % 2 != 1:
            _fail("HeadConfig", "peak_window", self.peak_window, "must be odd (a window centred on the peak)")
        _positive_float("HeadConfig", "heatmap_sigma_px", self.heatmap_sigma_px)
        _positive_float("HeadConfig", "peak_beta", self.peak_beta)


@dataclass(frozen=True)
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

    width: int = 256
    layers: int = 4
    heads: int = 8
    ffn_multiple: int = 4
    dropout: float = 0.1
    threshold_init: float = 0.3
    threshold_temperature: float = 0.05
    depth_scale_m: float = 4.0
    default_depth_m: float = 2.5
    kept_joints: str = "refine"
    masked_joints: str = "absolute"
    canonical_focal: float | None = None

    def __post_init__(self) -> None:
        if self.canonical_focal is not None:
            _positive_float("OattConfig", "canonical_focal", self.canonical_focal)
        for name in ("width", "layers", "heads", "ffn_multiple"):
            _positive_int("OattConfig", name, getattr(self, name))
        if self.width % self.heads != 0:
            _fail("OattConfig", "heads", self.heads, f"must divide width = {self.width}")
        if not 0.0 <= self.dropout < 1.0:
            _fail("OattConfig", "dropout", self.dropout, "must be in [0, 1)")
        if not 0.0 < self.threshold_init < 1.0:
            _fail("OattConfig", "threshold_init", self.threshold_init, "must be in (0, 1)")
        _positive_float("OattConfig", "threshold_temperature", self.threshold_temperature)
        _positive_float("OattConfig", "depth_scale_m", self.depth_scale_m)
        _positive_float("OattConfig", "default_depth_m", self.default_depth_m)
        if self.kept_joints not in KEPT_JOINTS:
            _fail("OattConfig", "kept_joints", self.kept_joints, f"must be one of {list(KEPT_JOINTS)}")
        if self.masked_joints not in MASKED_JOINTS:
            _fail("OattConfig", "masked_joints", self.masked_joints, f"must be one of {list(MASKED_JOINTS)}")


@dataclass(frozen=True)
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

    channels: int = 128
    kernel_size: int = 3
    dilations: tuple[int, ...] = (1, 2, 4)
    dropout: float = 0.1
    frame: str = "camera"
    depth: str = "oatt"

    def __post_init__(self) -> None:
        _positive_int("IntentionConfig", "channels", self.channels)
        _positive_int("IntentionConfig", "kernel_size", self.kernel_size)
        dilations = tuple(self.dilations)
        if not dilations or any(isinstance(d, bool) or not isinstance(d, int) or d <= 0 for d in dilations):
            _fail("IntentionConfig", "dilations", dilations, "must be a non-empty tuple of positive integers")
        object.__setattr__(self, "dilations", dilations)
        if not 0.0 <= self.dropout < 1.0:
            _fail("IntentionConfig", "dropout", self.dropout, "must be in [0, 1)")
        if self.frame not in INTENTION_FRAMES:
            _fail("IntentionConfig", "frame", self.frame, f"must be one of {list(INTENTION_FRAMES)}")
        if self.depth not in INTENTION_DEPTHS:
            _fail("IntentionConfig", "depth", self.depth, f"must be one of {list(INTENTION_DEPTHS)}")
        if self.depth == "fused" and self.frame != "robot_base":
            _fail("IntentionConfig", "depth", self.depth, "'fused' needs frame 'robot_base'")


@dataclass(frozen=True)
class DetectorConfig:
    """The person detector of top-down AGORP (``agorp.model.person_detector``) on the full frame.

    Attributes:
        width: channels of its first stage (x2, x3, x4 in the deeper ones).
        input_height, input_width: the frame is resized to this [px] before detection.
        threshold: minimum centre score of a detection (chosen on val for F1, see ``agorp eval``).
        max_people: most detections per frame.
    """

    width: int = 32
    input_height: int = 120
    input_width: int = 160
    threshold: float = 0.3
    max_people: int = 4

    def __post_init__(self) -> None:
        for name in ("width", "input_height", "input_width", "max_people"):
            _positive_int("DetectorConfig", name, getattr(self, name))
        if not 0.0 < self.threshold < 1.0:
            _fail("DetectorConfig", "threshold", self.threshold, "must be in (0, 1)")


@dataclass(frozen=True)
class LossWeights:
    """Multi-task loss weights (Sec. III-F) and the depth term this implementation adds to L_temp.

    Attributes:
        kp, occ, temp, intention: lambda_kp = 1.0, lambda_occ = 0.5, lambda_temp = 0.8, lambda_int = 0.3.
        temp_depth_per_m: weight of the depth L1 inside L_temp [1/m]; the coordinate L1 is in
            fractions of the image side, so 0.2 weighs 5 cm of depth like 1 % of the image.
    """

    kp: float = 1.0
    occ: float = 0.5
    temp: float = 0.8
    intention: float = 0.3
    temp_depth_per_m: float = 0.2

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float) or value < 0.0:
                _fail("LossWeights", f.name, value, "must be a non-negative number")


@dataclass(frozen=True)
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
    """

    name: str
    image_height: int
    image_width: int
    sequence_length: int = 8
    rgb_backbone: str = "mobilevit_xs"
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

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            _fail("AgorpConfig", "name", self.name, "must be a non-empty string")
        for name in ("image_height", "image_width"):
            value = getattr(self, name)
            _positive_int("AgorpConfig", name, value)
            if value % INPUT_MULTIPLE != 0:
                _fail(
                    "AgorpConfig", name, value, f"must be a multiple of {INPUT_MULTIPLE} pixels (MobileViT)"
                )
        _positive_int("AgorpConfig", "sequence_length", self.sequence_length)
        if self.rgb_backbone not in BACKBONE_CHANNELS:
            _fail(
                "AgorpConfig",
                "rgb_backbone",
                self.rgb_backbone,
                f"must be one of {sorted(BACKBONE_CHANNELS)}",
            )
        for name, cls in (
            ("depth", DepthStreamConfig),
            ("heads", HeadConfig),
            ("oatt", OattConfig),
            ("intention", IntentionConfig),
            ("loss", LossWeights),
        ):
            if not isinstance(getattr(self, name), cls):
                _fail("AgorpConfig", name, getattr(self, name), f"must be a {cls.__name__}")
        if self.detector is not None and not isinstance(self.detector, DetectorConfig):
            _fail("AgorpConfig", "detector", self.detector, "must be a DetectorConfig or None")
        for name in ("rgb_pretrained", *ABLATIONS):
            if not isinstance(getattr(self, name), bool):
                _fail("AgorpConfig", name, getattr(self, name), "must be a bool")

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


_NESTED = {
    "depth": DepthStreamConfig,
    "heads": HeadConfig,
    "oatt": OattConfig,
    "intention": IntentionConfig,
    "loss": LossWeights,
    "detector": DetectorConfig,
}
_TUPLES = {("depth", "blocks_per_stage"), ("intention", "dilations")}


def config_from_dict(data: dict[str, Any], source: str = "config") -> AgorpConfig:
    """Rebuild an :class:`AgorpConfig` from :meth:`AgorpConfig.to_dict` output.

    Raises:
        AgorpInputError: naming ``source`` and the field when a field is missing, unknown or invalid.
    """
    if not isinstance(data, dict):
        raise AgorpInputError(f"{source}: model config must be a mapping, got {type(data).__name__}")
    known = {f.name for f in dataclasses.fields(AgorpConfig)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise AgorpInputError(f"{source}: unknown model config field {unknown[0]!r}")
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key in _NESTED and value is None and key == "detector":
            kwargs[key] = None
        elif key in _NESTED:
            cls = _NESTED[key]
            if not isinstance(value, dict):
                raise AgorpInputError(f"{source}: model config field {key!r} must be a mapping")
            sub_known = {f.name for f in dataclasses.fields(cls)}
            bad = sorted(set(value) - sub_known)
            if bad:
                raise AgorpInputError(f"{source}: unknown model config field {key}.{bad[0]!r}")
            sub = {k: (tuple(v) if (key, k) in _TUPLES else v) for k, v in value.items()}
            try:
                kwargs[key] = cls(**sub)
            except AgorpInputError as e:
                raise AgorpInputError(f"{source}: {e}") from e
        else:
            kwargs[key] = value
    try:
        return AgorpConfig(**kwargs)
    except TypeError as e:
        raise AgorpInputError(f"{source}: model config incomplete ({e})") from e
    except AgorpInputError as e:
        raise AgorpInputError(f"{source}: {e}") from e
