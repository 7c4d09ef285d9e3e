"""Power and force limiting (ISO/TS 15066 clause 5.5.5, Annex A): permissible contact speeds per
body region, the robot's effective mass, and which body parts a fixed surface could clamp."""

from control.pfl.effective_mass import effective_mass_kg, inverse_mass_matrix
from control.pfl.regions import (
    BODY_REGIONS_CSV,
    CAPSULE_REGIONS,
    BodyRegion,
    BodyRegionTableError,
    PermissibleSpeeds,
    PflParameters,
    load_body_regions,
)

SHIELDS = ("ssm", "pfl")  # the `safe` controller's safety concepts; pfl is the default
DEFAULT_SHIELD = "pfl"

__all__ = [
    "BODY_REGIONS_CSV",
    "CAPSULE_REGIONS",
    "DEFAULT_SHIELD",
    "SHIELDS",
    "BodyRegion",
    "BodyRegionTableError",
    "PermissibleSpeeds",
    "PflParameters",
    "effective_mass_kg",
    "inverse_mass_matrix",
    "load_body_regions",
]
