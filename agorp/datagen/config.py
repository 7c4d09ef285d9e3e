"""What a synthetic dataset contains: the generation config, validated once, compared on resume.

``GenerationConfig`` holds every option that changes the written data (seed, image size, sequence
length, frame rate, split fractions, mode). Two runs with equal configs write byte-identical
annotations, whatever the number of worker processes and however often they were interrupted.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, fields

from agorp.errors import AgorpInputError

__all__ = [
    "GENERATOR_NAME",
    "GENERATOR_VERSION",
    "MAX_IMAGE_PX",
    "MIN_IMAGE_PX",
    "MIN_SEQUENCE_LENGTH",
    "GenerationConfig",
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


def _integer(field: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise AgorpInputError(f"{field}: expected an integer, got {value!r}")
    if not lo <= value <= hi:
        raise AgorpInputError(f"{field}: must be in [{lo}, {hi}], got {value}")
    return int(value)


def _fraction(field: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise AgorpInputError(f"{field}: expected a finite number, got {value!r}")
    if not 0.0 <= value < 1.0:
        raise AgorpInputError(f"{field}: must be in [0, 1), got {value}")
    return float(value)


@dataclass(frozen=True)
class GenerationConfig:
    """Options that determine a dataset's content.

    Attributes:
        seed: master seed (>= 0); every sequence derives its own streams from (seed, sequence id).
        num_sequences: number of sequences (each ``sequence_length`` frames).
        width, height: image size [px].
        sequence_length: consecutive frames per sequence (>= 8).
        rate_hz: frame rate within a sequence [Hz].
        keypoints_only: write only the annotation JSON (no images), visibility from the same ray casts.
        val_fraction, test_fraction: share of the sequences in the val and test splits (the rest
            is train); a split is never empty when there are at least three sequences.
        fovy_min_deg, fovy_max_deg: range of the cameras' vertical field of view [deg], drawn
            uniformly per sequence (``agorp.datagen.camera_pose``).
    """

    seed: int
    num_sequences: int
    width: int = 640
    height: int = 480
    sequence_length: int = 16
    rate_hz: float = 15.0
    keypoints_only: bool = False
    val_fraction: float = 0.1
    test_fraction: float = 0.1
    fovy_min_deg: float = 42.0
    fovy_max_deg: float = 62.0

    def __post_init__(self) -> None:
        _integer("seed", self.seed, 0, 2**63 - 1)
        _integer("num_sequences", self.num_sequences, 1, MAX_SEQUENCES)
        _integer("width", self.width, MIN_IMAGE_PX, MAX_IMAGE_PX)
        _integer("height", self.height, MIN_IMAGE_PX, MAX_IMAGE_PX)
        _integer("sequence_length", self.sequence_length, MIN_SEQUENCE_LENGTH, MAX_SEQUENCE_LENGTH)
        rate = self.rate_hz
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 0.0 < rate <= MAX_RATE_HZ:
            raise AgorpInputError(f"rate_hz: must be a number in (0, {MAX_RATE_HZ}] Hz, got {rate!r}")
        object.__setattr__(self, "rate_hz", float(rate))
        if not isinstance(self.keypoints_only, bool):
            raise AgorpInputError(f"keypoints_only: expected true or false, got {self.keypoints_only!r}")
        val = _fraction("val_fraction", self.val_fraction)
        test = _fraction("test_fraction", self.test_fraction)
        if val + test >= 1.0:
            raise AgorpInputError(
                f"val_fraction + test_fraction: must be < 1 (no train split left), got {val + test}"
            )
        object.__setattr__(self, "val_fraction", val)
        object.__setattr__(self, "test_fraction", test)
        lo, hi = self.fovy_min_deg, self.fovy_max_deg
        for name, value in (("fovy_min_deg", lo), ("fovy_max_deg", hi)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 10.0 <= value <= 120.0:
                raise AgorpInputError(f"{name}: must be a number in [10, 120] degrees, got {value!r}")
        if lo > hi:
            raise AgorpInputError(f"fovy_min_deg: {lo!r} is above fovy_max_deg {hi!r}")
        object.__setattr__(self, "fovy_min_deg", float(lo))
        object.__setattr__(self, "fovy_max_deg", float(hi))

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
