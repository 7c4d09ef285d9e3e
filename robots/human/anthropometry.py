"""Body dimensions of the simulated human from body height.

Source of the proportions: Drillis, R. and Contini, R. (1966), *Body Segment Parameters*,
Technical Report 1166-03, Office of Vocational Rehabilitation, New York University; as reproduced
in D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley 2009,
Chapter 4, Figure 4.1 ("Body segment lengths expressed as a fraction of body height H").
The fractions used here, all of body height H:

=========================  ======  ==================================================
dimension                  /H      in the figure
=========================  ======  ==================================================
eye height                 0.936   floor to eye
chin height                0.870   floor to chin (top of head to chin = 0.130)
shoulder height            0.818   floor to acromion
hip height                 0.530   floor to greater trochanter (taken as hip joint)
knee height                0.285   floor to knee joint
ankle height               0.039   floor to ankle joint
shoulder width             0.259   bi-acromial breadth
hip width                  0.191   bi-trochanteric breadth
upper arm                  0.186   shoulder to elbow
forearm                    0.146   elbow to wrist
hand                       0.108   wrist to fingertip
foot length                0.152   heel to toe
=========================  ======  ==================================================

Two values are *not* in the figure and are this module's stated assumptions: the head breadth
(``HEAD_BREADTH_FRACTION`` = 0.089 H, i.e. 0.156 m at 1.75 m, a typical adult head breadth) and
the spacing of the COCO hip keypoints, taken at the hip joint centres and set to
``HIP_JOINT_SPACING_FRACTION`` = 0.55 of the bi-trochanteric hip width (0.18 m at 1.75 m).
"""

from __future__ import annotations

import math
from typing import Annotated, Self

import numpy as np
from pydantic import Field, model_validator

from robots.config_model import FieldError, PositiveFloat, config_model, named_field
from robots.human.errors import HumanParameterError

__all__ = [
    "MIN_HEIGHT_M",
    "MAX_HEIGHT_M",
    "MAX_VARIATION",
    "DRILLIS_CONTINI_FRACTIONS",
    "HEAD_BREADTH_FRACTION",
    "HIP_JOINT_SPACING_FRACTION",
    "BodyDimensions",
]

MIN_HEIGHT_M = 1.4
MAX_HEIGHT_M = 2.1
# Largest relative standard deviation of a proportion in `from_height(variation=...)`.
MAX_VARIATION = 0.05

# Field name -> fraction of body height (Drillis & Contini 1966, in Winter 2009, Fig. 4.1).
DRILLIS_CONTINI_FRACTIONS: dict[str, float] = {
    "eye_height_m": 0.936,
    "chin_height_m": 0.870,
    "shoulder_height_m": 0.818,
    "hip_height_m": 0.530,
    "knee_height_m": 0.285,
    "ankle_height_m": 0.039,
    "shoulder_width_m": 0.259,
    "hip_width_m": 0.191,
    "upper_arm_m": 0.186,
    "forearm_m": 0.146,
    "hand_m": 0.108,
    "foot_length_m": 0.152,
}
# Vertical landmarks from the floor up (their gaps are what `variation` perturbs).
_VERTICAL_CHAIN = (
    "ankle_height_m",
    "knee_height_m",
    "hip_height_m",
    "shoulder_height_m",
    "chin_height_m",
    "eye_height_m",
)
HEAD_BREADTH_FRACTION = 0.089  # assumption, not in Drillis & Contini's figure
HIP_JOINT_SPACING_FRACTION = 0.55  # assumption: hip joint centres / bi-trochanteric width
_config = config_model(named_field(HumanParameterError, owner=False))
Height = Annotated[float, Field(ge=MIN_HEIGHT_M, le=MAX_HEIGHT_M)]  # [m], the adult range


@_config
class BodyDimensions:
    """Rigid segment dimensions of one person, all in metres.

    Heights are measured from the floor (the person stands upright on it). Widths are
    full breadths (left-to-right). Build one with :meth:`from_height`; the constructor checks
    that every value is finite and positive and that the heights are ordered
    ankle < knee < hip < shoulder < chin < eye < height.
    """

    height_m: Height
    eye_height_m: PositiveFloat
    chin_height_m: PositiveFloat
    shoulder_height_m: PositiveFloat
    hip_height_m: PositiveFloat
    knee_height_m: PositiveFloat
    ankle_height_m: PositiveFloat
    shoulder_width_m: PositiveFloat
    hip_width_m: PositiveFloat
    upper_arm_m: PositiveFloat
    forearm_m: PositiveFloat
    hand_m: PositiveFloat
    foot_length_m: PositiveFloat
    head_breadth_m: PositiveFloat

    @model_validator(mode="after")
    def _heights_ordered(self) -> Self:
        order = (
            "ankle_height_m",
            "knee_height_m",
            "hip_height_m",
            "shoulder_height_m",
            "chin_height_m",
            "eye_height_m",
            "height_m",
        )
        for lower, upper in zip(order[:-1], order[1:], strict=True):
            if getattr(self, lower) >= getattr(self, upper):
                raise FieldError(
                    lower,
                    f"{getattr(self, lower):.3f} m must be below {upper} = {getattr(self, upper):.3f} m",
                )
        return self

    @classmethod
    def from_height(
        cls,
        height_m: float,
        rng: np.random.Generator | int | None = None,
        variation: float = 0.0,
    ) -> BodyDimensions:
        """Dimensions of a person of body height ``height_m`` [m] (1.4-2.1 m).

        Args:
            height_m: standing body height [m].
            rng: seed or generator for the proportion variation; needed only if
                ``variation > 0``.
            variation: relative standard deviation of every proportion (0 gives the table
                exactly; at most ``MAX_VARIATION`` = 0.05). Each breadth and limb fraction is
                multiplied by ``1 + variation * z`` with ``z`` standard normal clipped to [-2, 2];
                the vertical landmarks vary through the gaps between them (each gap scaled the
                same way, then renormalised to the height), so their order is kept. Used for
                body-shape randomisation in data generation.
        """
        if not np.isscalar(height_m) or not math.isfinite(float(height_m)):
            raise HumanParameterError("height_m", f"must be a finite number in m, got {height_m!r}")
        if not np.isscalar(variation) or not 0.0 <= float(variation) <= MAX_VARIATION:
            raise HumanParameterError("variation", f"must be in [0, {MAX_VARIATION}], got {variation!r}")
        fractions = dict(DRILLIS_CONTINI_FRACTIONS)
        fractions["head_breadth_m"] = HEAD_BREADTH_FRACTION
        if variation > 0.0:
            if rng is None:
                raise HumanParameterError("rng", "a seed or numpy Generator is required when variation > 0")
            gen = np.random.default_rng(rng)
            z = np.clip(gen.standard_normal(len(fractions) + 1), -2.0, 2.0)
            # Vertical proportions vary as the gaps between consecutive landmarks, renormalised to
            # the body height, so the landmark order and the height itself are kept.
            levels = np.array([0.0] + [fractions[k] for k in _VERTICAL_CHAIN] + [1.0])
            gaps = np.diff(levels) * (1.0 + variation * z[: len(levels) - 1])
            new_levels = np.cumsum(gaps / gaps.sum())[:-1]
            fractions.update(dict(zip(_VERTICAL_CHAIN, new_levels, strict=True)))
            others = [k for k in fractions if k not in _VERTICAL_CHAIN]
            for k, zi in zip(others, z[len(levels) - 1 :], strict=False):
                fractions[k] *= 1.0 + variation * zi
        h = float(height_m)
        return cls(height_m=h, **{k: v * h for k, v in fractions.items()})

    # Derived segment lengths [m].
    @property
    def thigh_m(self) -> float:
        """Hip joint to knee joint [m]."""
        return self.hip_height_m - self.knee_height_m

    @property
    def shank_m(self) -> float:
        """Knee joint to ankle joint [m]."""
        return self.knee_height_m - self.ankle_height_m

    @property
    def leg_m(self) -> float:
        """Hip joint to ankle joint with the leg straight [m]."""
        return self.thigh_m + self.shank_m

    @property
    def trunk_m(self) -> float:
        """Hip joint height to shoulder height: mid-hip to mid-shoulder when upright [m]."""
        return self.shoulder_height_m - self.hip_height_m

    @property
    def head_center_height_m(self) -> float:
        """Height of the head centre, midway between chin and vertex [m]."""
        return 0.5 * (self.chin_height_m + self.height_m)

    @property
    def neck_m(self) -> float:
        """Mid-shoulder to head centre [m]."""
        return self.head_center_height_m - self.shoulder_height_m

    @property
    def hip_spacing_m(self) -> float:
        """Distance between the left and right hip keypoints (hip joint centres) [m]."""
        return HIP_JOINT_SPACING_FRACTION * self.hip_width_m

    @property
    def arm_reach_m(self) -> float:
        """Shoulder to palm centre with the arm straight (upper arm + forearm + hand/2) [m]."""
        return self.upper_arm_m + self.forearm_m + 0.5 * self.hand_m
