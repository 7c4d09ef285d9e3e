"""What a synthetic dataset contains: the generation config, validated once, compared on resume.

``GenerationConfig`` holds every option that changes the written data (seed, image size, sequence
length, frame rate, split fractions, mode). Two runs with equal configs write byte-identical
annotations, whatever the number of worker processes and however often they were interrupted.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, fields
from typing import Annotated, Literal, Self

from pydantic import Field, model_validator

from agorp.errors import AgorpInputError, invalid_input
from robots.config_model import FieldError, config_model

__all__ = [
    "GENERATOR_NAME",
    "GENERATOR_VERSION",
    "MAX_IMAGE_PX",
    "MIN_IMAGE_PX",
    "MIN_SEQUENCE_LENGTH",
    "ONSET_LEAD_FRAMES",
    "ONSET_MIN_SEQUENCE_LENGTH",
    "GenerationConfig",
    "OcclusionProfile",
]

GENERATOR_NAME = "agorp.datagen"
# Bump when a code change alters the data a config produces (resume refuses to mix versions).
GENERATOR_VERSION = 1
MIN_SEQUENCE_LENGTH = 8  # the temporal transformer's window (T = 8, DESIGN.md)
MAX_SEQUENCE_LENGTH = 999  # frame files are numbered with three digits
MIN_IMAGE_PX = 32
MAX_IMAGE_PX = 4096
MAX_RATE_HZ = 120.0
MAX_SEQUENCES = 999_999  # sequence directories are numbered with six digits
ONSET_LEAD_FRAMES = 8  # an onset sequence shows the target this many frames first (the OATT's window)
ONSET_MIN_SEQUENCE_LENGTH = 2 * ONSET_LEAD_FRAMES  # the lead, then as long again to be hidden in
OcclusionProfile = Literal["constant", "onset"]


def _integer(field: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise AgorpInputError(f"{field}: expected an integer, got {value!r}")
    if not lo <= value <= hi:
        raise AgorpInputError(f"{field}: must be in [{lo}, {hi}], got {value}")
    return int(value)


def _int_between(lo: int, hi: int) -> object:
    """The type of an int in [lo, hi]."""
    return Annotated[int, Field(ge=lo, le=hi)]


_Seed = _int_between(0, 2**63 - 1)
_SequenceCount = _int_between(1, MAX_SEQUENCES)
_ImageSide = _int_between(MIN_IMAGE_PX, MAX_IMAGE_PX)  # [px]
_SequenceLength = _int_between(MIN_SEQUENCE_LENGTH, MAX_SEQUENCE_LENGTH)
_RateHz = Annotated[float, Field(gt=0.0, le=MAX_RATE_HZ, allow_inf_nan=False)]  # (0, 120] Hz
_SplitFraction = Annotated[float, Field(ge=0.0, lt=1.0, allow_inf_nan=False)]  # [0, 1)
_FovyDeg = Annotated[float, Field(ge=10.0, le=120.0, allow_inf_nan=False)]  # [10, 120] deg


@config_model(invalid_input)
class GenerationConfig:
    """Options that determine a dataset's content.

    Attributes:
        seed: master seed (>= 0); every sequence derives its own streams from (seed, sequence id).
        num_sequences: number of sequences (each ``sequence_length`` frames), 1 .. 999999.
        width, height: image size [px], 32 .. 4096.
        sequence_length: consecutive frames per sequence, 8 .. 999.
        rate_hz: frame rate within a sequence [Hz], in (0, 120].
        keypoints_only: write only the annotation JSON (no images), visibility from the same ray casts.
        val_fraction, test_fraction: share of the sequences in the val and test splits, each in
            [0, 1) and together below 1 (the rest is train); a split is never empty when there are
            at least three sequences.
        fovy_min_deg, fovy_max_deg: range of the cameras' vertical field of view [deg], within
            [10, 120], drawn uniformly per sequence (``agorp.datagen.camera_pose``).
        occlusion_profile: ``constant``: each sequence aims at one severity bucket over all its
            frames (``agorp.datagen.scene``); ``onset``: each sequence starts with the target in
            view (its first ``ONSET_LEAD_FRAMES`` frames at most light) and ends hidden (severe)
            behind a second person who walks onto the line of sight and stops there, the case a
            temporal model recovers from its motion history; needs ``sequence_length`` >=
            ``ONSET_MIN_SEQUENCE_LENGTH``.
    """

    seed: _Seed
    num_sequences: _SequenceCount
    width: _ImageSide = 640
    height: _ImageSide = 480
    sequence_length: _SequenceLength = 16
    rate_hz: _RateHz = 15.0
    keypoints_only: bool = False
    val_fraction: _SplitFraction = 0.1
    test_fraction: _SplitFraction = 0.1
    fovy_min_deg: _FovyDeg = 42.0
    fovy_max_deg: _FovyDeg = 62.0
    occlusion_profile: OcclusionProfile = "constant"

    @model_validator(mode="after")
    def _splits_and_fov(self) -> Self:
        total = self.val_fraction + self.test_fraction
        if total >= 1.0:
            reason = f"val_fraction + test_fraction must be < 1 (no train split left), got {total}"
            raise FieldError("test_fraction", reason)
        if self.occlusion_profile == "onset" and self.sequence_length < ONSET_MIN_SEQUENCE_LENGTH:
            raise FieldError(
                "sequence_length",
                f"{self.sequence_length} frames: an onset sequence needs at least "
                f"{ONSET_MIN_SEQUENCE_LENGTH} ({ONSET_LEAD_FRAMES} in view, then as many to be hidden in)",
            )
        if self.fovy_min_deg > self.fovy_max_deg:
            raise FieldError(
                "fovy_min_deg", f"{self.fovy_min_deg!r} is above fovy_max_deg {self.fovy_max_deg!r}"
            )
        return self

    @classmethod
    def from_frames(cls, frames: int, sequence_length: int = 16, **kwargs: object) -> GenerationConfig:
        """A config for at least ``frames`` frames: ``ceil(frames / sequence_length)`` sequences."""
        frames = _integer("frames", frames, 1, MAX_SEQUENCES * MIN_SEQUENCE_LENGTH)
        length = _integer("sequence_length", sequence_length, MIN_SEQUENCE_LENGTH, MAX_SEQUENCE_LENGTH)
        return cls(num_sequences=math.ceil(frames / length), sequence_length=length, **kwargs)

    @property
    def num_frames(self) -> int:
        """Total frames: ``num_sequences * sequence_length``."""
        return self.num_sequences * self.sequence_length

    def to_json(self) -> dict[str, object]:
        """The config as a JSON object, with the generator name and version (what resume compares)."""
        return {"generator": GENERATOR_NAME, "generator_version": GENERATOR_VERSION, **asdict(self)}

    @classmethod
    def field_default(cls, name: str) -> object:
        """The default of field ``name`` (None for a required field): what a dataset written before
        the field existed was generated with."""
        for f in fields(cls):
            if f.name == name:
                return None if f.default is MISSING else f.default
        return None

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the config fields, in declaration order."""
        return tuple(f.name for f in fields(cls))
