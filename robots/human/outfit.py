"""What a simulated person wears: skin, shirt, sleeves, trousers and shoes, as one colour per body part.

The training renders dress every person this way (``agorp.datagen.appearance``), and the
closed-loop cell does too (``control.scenario``), so the model sees in the loop the kind of
people it was trained on: skin on the head and hands, a shirt on the torso and upper arms,
sleeves down to the wrists or bare forearms, trousers, shoes. Colours are linear RGB in [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.human.body_parts import BODY_PARTS, BodyPart
from robots.human.errors import HumanParameterError

__all__ = ["SKIN_TONES", "Outfit", "random_hsv_colour", "sample_outfit"]

# Skin reflectances (sRGB, 0..1), light to dark, roughly spanning the Fitzpatrick scale.
SKIN_TONES: tuple[tuple[float, float, float], ...] = (
    (0.96, 0.80, 0.69),
    (0.92, 0.72, 0.58),
    (0.84, 0.62, 0.48),
    (0.71, 0.50, 0.36),
    (0.55, 0.37, 0.26),
    (0.40, 0.26, 0.18),
    (0.29, 0.19, 0.13),
)
SKIN_PARTS = ("head", "left_hand", "right_hand")
SHIRT_PARTS = ("torso", "left_upper_arm", "right_upper_arm")
SLEEVE_PARTS = ("left_forearm", "right_forearm")
TROUSER_PARTS = ("left_thigh", "right_thigh", "left_shank", "right_shank")
SHOE_PARTS = ("left_foot", "right_foot")


def _colour(field: str, value) -> tuple[float, float, float]:
    rgb = np.asarray(value, dtype=float)
    if rgb.shape != (3,) or not np.all(np.isfinite(rgb)) or rgb.min() < 0.0 or rgb.max() > 1.0:
        raise HumanParameterError(field, f"must be 3 values in [0, 1], got {value!r}")
    return tuple(float(c) for c in rgb)


@dataclass(frozen=True)
class Outfit:
    """One person's colours: ``skin``, ``shirt``, ``trousers``, ``shoes`` (RGB in [0, 1]) and
    whether the shirt has ``long_sleeves`` (else the forearms show skin).

    Raises:
        HumanParameterError: a colour that is not 3 values in [0, 1], naming the field.
    """

    skin: tuple[float, float, float]
    shirt: tuple[float, float, float]
    trousers: tuple[float, float, float]
    shoes: tuple[float, float, float]
    long_sleeves: bool

    def __post_init__(self) -> None:
        for field in ("skin", "shirt", "trousers", "shoes"):
            object.__setattr__(self, field, _colour(field, getattr(self, field)))
        object.__setattr__(self, "long_sleeves", bool(self.long_sleeves))

    def part_colours(self) -> dict[str, tuple[float, float, float]]:
        """Body-part name -> RGB, for every part of ``BODY_PARTS``."""
        return {
            **{p: self.skin for p in SKIN_PARTS},
            **{p: self.shirt for p in SHIRT_PARTS},
            **{p: self.shirt if self.long_sleeves else self.skin for p in SLEEVE_PARTS},
            **{p: self.trousers for p in TROUSER_PARTS},
            **{p: self.shoes for p in SHOE_PARTS},
        }

    def part_rgba(self, parts: tuple[BodyPart, ...] = BODY_PARTS) -> tuple[tuple[float, ...], ...]:
        """One opaque RGBA per part of ``parts``, in their order (``add_mannequin``'s ``rgba``)."""
        colours = self.part_colours()
        return tuple((*colours[p.name], 1.0) for p in parts)


def random_hsv_colour(
    rng: np.random.Generator, s_range: tuple[float, float], v_range: tuple[float, float]
) -> np.ndarray:
    """A random RGB colour (3,): hue uniform over the circle, saturation and value uniform over
    ``s_range`` and ``v_range``."""
    h, s, v = rng.random(), rng.uniform(*s_range), rng.uniform(*v_range)
    k = (np.array([5.0, 3.0, 1.0]) + 6.0 * h) % 6.0
    return v - v * s * np.clip(np.minimum(k, 4.0 - k), 0.0, 1.0)


def sample_outfit(rng: np.random.Generator) -> Outfit:
    """Draw one person's outfit: a skin tone of ``SKIN_TONES`` (brightness x 0.93-1.05), a shirt of any
    hue, darker trousers and shoes, long sleeves half of the time (the training renders' draws)."""
    skin = np.array(SKIN_TONES[int(rng.integers(len(SKIN_TONES)))]) * rng.uniform(0.93, 1.05)
    shirt = random_hsv_colour(rng, (0.0, 0.9), (0.15, 0.95))
    trousers = random_hsv_colour(rng, (0.0, 0.6), (0.1, 0.6))
    shoes = random_hsv_colour(rng, (0.0, 0.3), (0.05, 0.4))
    long_sleeves = rng.random() < 0.5
    skin, shirt, trousers, shoes = (np.clip(c, 0.0, 1.0) for c in (skin, shirt, trousers, shoes))
    return Outfit(skin, shirt, trousers, shoes, long_sleeves)
