"""ISO/TS 15066 Annex A body model: the permissible contact speed of each body-part capsule.

The table (`body_regions.csv`, one row per ISO/TS 15066 body region, with its source) gives the
maximum permissible quasi-static force F_qs [N], the transient factor (transient F_t = factor x
F_qs; 0 where ISO/TS 15066 permits no transient contact), the effective spring constant k
[N/mm] and the region's effective mass m_H [kg]. The force-based energy transfer of Annex A.5
(E = F^2 / 2k = mu v^2 / 2) gives the largest relative speed at which a contact stays within the
force limit:

    transient (the body part can recoil):      v = F_t  / sqrt(mu k),   mu = (1/m_H + 1/m_R)^-1
    quasi-static (clamped against a surface):  v = F_qs / sqrt(m_R k)   (the part cannot recoil:
                                                                          m_H -> infinity)

with m_R the robot's effective mass at the contact point along the contact normal
(`control.pfl.effective_mass`). The pressure limits of Table A.2 need the contact area of the
robot's surface, which the capsule model does not have; they are not used.

The mapping of our 14 body-part capsules (`planner.prediction.OCCUPANCY_PARTS`) to regions,
`CAPSULE_REGIONS`, takes every region a capsule covers and the smallest speed among them:

- head -> skull/forehead, face, neck: no contact permitted (pure SSM). The neck has no capsule
  of its own: the head capsule's 0.217 m radius around the ear midpoint reaches the shoulders;
- torso (mid-hip to mid-shoulder) -> back/shoulders, chest, abdomen, pelvis;
- upper arm -> upper arm/elbow; forearm -> lower arm/wrist; hand -> hand/finger;
- thigh -> thigh/knee; shank -> lower leg; foot -> lower leg (ISO/TS 15066 has no foot region;
  the lower leg is its nearest, and is clamped against the floor).

A ceiling (`PflParameters.speed_ceiling_mps`, default 0.25 m/s, ISO 10218-1's reduced speed;
SaRA shield's PFL uses 0.1 m/s) caps every permissible speed.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numba
import numpy as np
from pydantic import Field

from robots.config_model import NonNegativeFloat, PositiveFloat, config_model

__all__ = [
    "BODY_REGIONS_CSV",
    "CAPSULE_REGIONS",
    "BodyRegion",
    "BodyRegionTableError",
    "PermissibleSpeeds",
    "PflParameters",
    "load_body_regions",
]

BODY_REGIONS_CSV = Path(__file__).with_name("body_regions.csv")
_COLUMNS = (
    "region",
    "quasi_static_force_N",
    "transient_force_factor",
    "spring_constant_N_per_mm",
    "effective_mass_kg",
    "contact_permitted",
    "source",
)

CAPSULE_REGIONS: dict[str, tuple[str, ...]] = {
    "head": ("skull_forehead", "face", "neck"),
    "torso": ("back_shoulders", "chest", "abdomen", "pelvis"),
    **{
        f"{side}_{part}": regions
        for side in ("left", "right")
        for part, regions in (
            ("upper_arm", ("upper_arm_elbow",)),
            ("forearm", ("lower_arm_wrist",)),
            ("hand", ("hand_finger",)),
            ("thigh", ("thigh_knee",)),
            ("shank", ("lower_leg",)),
            ("foot", ("lower_leg",)),
        )
    },
}


class BodyRegionTableError(ValueError):
    """The body-region table is unreadable or has an invalid entry (file, row, field, reason)."""


@dataclass(frozen=True)
class BodyRegion:
    """One ISO/TS 15066 body region. Forces [N], spring constant [N/m], mass [kg]."""

    name: str
    quasi_static_force_N: float
    transient_force_N: float  # 0: no transient contact permitted
    spring_constant_N_per_m: float
    effective_mass_kg: float
    contact_permitted: bool
    source: str


_UpToOne = Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False)]  # (0, 1]


@config_model()  # a bad value raises robots.config_model.FieldError, a ValueError
class PflParameters:
    """speed_ceiling_mps: cap on every permissible speed [m/s] (ISO 10218-1 reduced speed).
    clamp_margin_m: a body-part capsule closer than this to a fixed surface (table, furniture,
    floor) counts as clamped there: the quasi-static limits apply [m].
    command_fraction: the controller plans toward a body part at most this share of its
    permissible speed; the rest is the margin for the perceived contact direction's error and
    for the jerk-limited smoothing's tracking of the QP (the assessor judges the full speed).
    deceleration_mps2: the speed toward a body part the arm is sure to shed per second, for the
    controller's PFL speed limit (`control.ssm.pfl_speed_limit_toward`); below what the QP's
    joint accelerations (0.8 x datasheet) give at the hand in the bundled tasks."""

    speed_ceiling_mps: _UpToOne = 0.25  # m/s
    clamp_margin_m: Annotated[NonNegativeFloat, Field(le=1.0)] = 0.05  # [0, 1] m
    command_fraction: _UpToOne = 0.8
    deceleration_mps2: PositiveFloat = 3.0


def _positive(path: Path, row: int, field: str, text: str, *, allow_zero: bool = False) -> float:
    try:
        value = float(text)
    except ValueError:
        raise BodyRegionTableError(f"{path}: row {row}, {field}: not a number: {text!r}") from None
    if not np.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        raise BodyRegionTableError(
            f"{path}: row {row}, {field}: must be {'>= 0' if allow_zero else '> 0'}, got {text}"
        )
    return value


def load_body_regions(path: Path = BODY_REGIONS_CSV) -> dict[str, BodyRegion]:
    """The table at `path` by region name; every region `CAPSULE_REGIONS` names must be there."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
            header = tuple(rows[0].keys()) if rows else ()
    except OSError as e:
        raise BodyRegionTableError(f"{path}: cannot read: {e.strerror}") from None
    if header != _COLUMNS:
        raise BodyRegionTableError(f"{path}: columns must be {', '.join(_COLUMNS)}; got {', '.join(header)}")
    regions = {}
    for i, r in enumerate(rows, start=2):
        if r["contact_permitted"] not in ("yes", "no"):
            raise BodyRegionTableError(
                f"{path}: row {i}, contact_permitted: 'yes' or 'no', got {r['contact_permitted']!r}"
            )
        f_qs = _positive(path, i, "quasi_static_force_N", r["quasi_static_force_N"])
        factor = _positive(path, i, "transient_force_factor", r["transient_force_factor"], allow_zero=True)
        regions[r["region"]] = BodyRegion(
            r["region"],
            f_qs,
            f_qs * factor,
            1e3 * _positive(path, i, "spring_constant_N_per_mm", r["spring_constant_N_per_mm"]),
            _positive(path, i, "effective_mass_kg", r["effective_mass_kg"]),
            r["contact_permitted"] == "yes",
            r["source"],
        )
    missing = sorted({n for names in CAPSULE_REGIONS.values() for n in names} - set(regions))
    if missing:
        raise BodyRegionTableError(f"{path}: regions missing: {', '.join(missing)}")
    return regions


class PermissibleSpeeds:
    """Permissible contact speed [m/s] per body-part capsule, vectorised over contact pairs."""

    def __init__(self, params: PflParameters | None = None, regions: dict[str, BodyRegion] | None = None):
        self.params = params or PflParameters()
        regions = regions or load_body_regions()
        self.parts = tuple(CAPSULE_REGIONS)
        self.index = {name: i for i, name in enumerate(self.parts)}
        width = max(len(r) for r in CAPSULE_REGIONS.values())
        shape = (len(self.parts), width)
        # padded with regions that never bind (infinite force) so the minimum ignores them
        self._f_t, self._f_qs = np.full(shape, np.inf), np.full(shape, np.inf)
        self._k, self._m_h = np.ones(shape), np.ones(shape)
        self.contact_permitted = np.ones(len(self.parts), dtype=bool)
        for p, name in enumerate(self.parts):
            for j, region in enumerate(regions[n] for n in CAPSULE_REGIONS[name]):
                self._f_t[p, j], self._f_qs[p, j] = region.transient_force_N, region.quasi_static_force_N
                self._k[p, j], self._m_h[p, j] = region.spring_constant_N_per_m, region.effective_mass_kg
                self.contact_permitted[p] &= region.contact_permitted and region.transient_force_N > 0.0

    def part_indices(self, names) -> np.ndarray:
        """Capsule indices (V,) of body-part names (`SweptVolumes.part`)."""
        return np.fromiter((self.index[n] for n in names), dtype=int, count=len(names))

    def speed_mps(self, part: np.ndarray, robot_mass_kg: np.ndarray, clamped: np.ndarray) -> np.ndarray:
        """Permissible speed [m/s] (K,) of contacts of capsules `part` (K,) with a robot of effective
        mass `robot_mass_kg` (K,) [kg], quasi-static where `clamped` (K,); 0 where no contact is
        permitted; at most the ceiling."""
        return _permissible_speeds(
            np.asarray(part, dtype=np.int64), np.asarray(robot_mass_kg, dtype=np.float64),
            np.asarray(clamped, dtype=np.bool_), self._k, self._m_h, self._f_t, self._f_qs,
            self.contact_permitted, float(self.params.speed_ceiling_mps),
        )  # fmt: skip


@numba.njit(cache=True)
def _permissible_speeds(part, robot_mass_kg, clamped, k, m_h, f_t, f_qs, permitted, ceiling_mps):
    """`PermissibleSpeeds.speed_mps`: per contact, the smallest over the capsule's regions (padded
    with regions of infinite force) of F / sqrt(mu k) (transient, mu the reduced mass) or
    F / sqrt(m_R k) (quasi-static, where clamped), at most the ceiling; 0 where not permitted."""
    speed = np.zeros(len(part))
    for i in range(len(part)):
        p = part[i]
        if not permitted[p]:
            continue
        m_r = max(robot_mass_kg[i], 1e-6)
        best = np.inf
        for j in range(k.shape[1]):
            if clamped[i]:
                v = f_qs[p, j] / np.sqrt(m_r * k[p, j])
            else:
                v = f_t[p, j] / np.sqrt(1.0 / (1.0 / m_h[p, j] + 1.0 / m_r) * k[p, j])
            best = min(best, v)
        speed[i] = min(best, ceiling_mps)
    return speed
