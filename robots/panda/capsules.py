"""Collision capsules of the Panda links, fitted tightly around the URDF collision geometry.

Each link gets one capsule (segment ``a``-``b`` plus radius) in its own link frame. The fit, per
link, minimises the capsule volume over the axis direction and position:

1. start from the principal axes (PCA) of the link's collision vertices;
2. for a given axis line (direction ``d``, point ``o``), the smallest capsule on that line is a
   1-D problem in the radius ``r >= max_i rho_i`` (``rho_i`` vertex distance to the line): each
   vertex at axial coordinate ``t_i`` is covered iff the segment reaches ``t_i -+ sqrt(r^2 - rho_i^2)``,
   which fixes the endpoints; ``r`` is chosen to minimise ``pi r^2 L + 4/3 pi r^3`` (on a grid
   during the search, to 1e-9 m at the end);
3. Nelder-Mead over the 4 line parameters (2 for the direction, 2 for the offset), from each PCA
   axis, keeping the smallest volume;
4. the final radius is the largest vertex distance to the segment, so every vertex is inside and
   at least one lies on the surface.

The fitted result ships as ``capsules.json`` beside this file; regenerate it with
``python -m robots.panda.capsules`` (a test checks that the file equals a fresh fit).
"""

from __future__ import annotations

import functools
import json
import math
import sys
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import BeforeValidator
from scipy.optimize import minimize, minimize_scalar
from scipy.spatial import ConvexHull

from robots.config_model import PositiveFloat, config_model
from robots.panda.description import COLLISION_LINK_NAMES
from robots.panda.errors import InvalidCapsule
from robots.panda.meshes import link_collision_points

__all__ = [
    "CAPSULES_JSON",
    "LinkCapsule",
    "capsule_volume_m3",
    "fit_capsule",
    "fit_panda_capsules",
    "panda_capsules",
    "point_segment_distance_m",
    "write_capsules_json",
]

CAPSULES_JSON = Path(__file__).with_name("capsules.json")
_FORMAT_VERSION = 1


def _invalid_capsule(field: str, reason: str) -> InvalidCapsule:
    return InvalidCapsule(f"{field}: {reason}")


def _read_only_point(value: Any) -> np.ndarray:
    """``value`` as a read-only float copy of shape (3,) with finite entries."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("must be a finite (3,) array") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"must be a finite (3,) array, got shape {arr.shape}")
    arr.setflags(write=False)
    return arr


_config = config_model(_invalid_capsule)
LinkPoint = Annotated[np.ndarray, BeforeValidator(_read_only_point)]  # (3,) [m] in the link frame


@_config
class LinkCapsule:
    """A capsule rigidly attached to a link: segment ``a_link_m``-``b_link_m`` (3,) [m] in the link
    frame, ``radius_m`` [m]. Arrays are stored read-only."""

    link_name: str
    a_link_m: LinkPoint
    b_link_m: LinkPoint
    radius_m: PositiveFloat

    @property
    def length_m(self) -> float:
        """Length of the axis segment [m]."""
        return float(np.linalg.norm(self.b_link_m - self.a_link_m))

    @property
    def volume_m3(self) -> float:
        """Enclosed volume [m^3]."""
        return capsule_volume_m3(self.radius_m, self.length_m)

    def to_json(self) -> dict:
        return {
            "link_name": self.link_name,
            "a_link_m": self.a_link_m.tolist(),
            "b_link_m": self.b_link_m.tolist(),
            "radius_m": self.radius_m,
        }

    @classmethod
    def from_json(cls, item: dict) -> LinkCapsule:
        try:
            return cls(item["link_name"], item["a_link_m"], item["b_link_m"], item["radius_m"])
        except KeyError as e:
            raise InvalidCapsule(f"capsule entry lacks field {e.args[0]!r}: {item!r}") from e
        except InvalidCapsule as e:
            raise InvalidCapsule(f"capsule of {item['link_name']!r}: {e}") from None


def capsule_volume_m3(radius_m: float, length_m: float) -> float:
    """Volume of a capsule [m^3]: cylinder ``pi r^2 L`` plus sphere ``4/3 pi r^3``."""
    return math.pi * radius_m**2 * length_m + 4.0 / 3.0 * math.pi * radius_m**3


def point_segment_distance_m(points_m: np.ndarray, a_m: np.ndarray, b_m: np.ndarray) -> np.ndarray:
    """Euclidean distance (N,) [m] of ``points_m`` (N, 3) to the segment ``a_m``-``b_m``."""
    ab = np.asarray(b_m, float) - np.asarray(a_m, float)
    ap = np.asarray(points_m, float) - a_m
    denom = float(ab @ ab)
    s = np.zeros(len(ap)) if denom == 0.0 else np.clip(ap @ ab / denom, 0.0, 1.0)
    return np.linalg.norm(ap - s[:, None] * ab, axis=1)


def _line_frame(params: np.ndarray, basis: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis direction ``d`` and point ``o`` from (u, v, s1, s2) relative to the ``basis`` rows."""
    d = basis[0] + params[0] * basis[1] + params[1] * basis[2]
    d = d / math.sqrt(float(d @ d))
    e2 = basis[1] - float(basis[1] @ d) * d
    e2 = e2 / math.sqrt(float(e2 @ e2))
    e3 = np.array([d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2], d[0] * e2[1] - d[1] * e2[0]])
    return d, centre + params[2] * e2 + params[3] * e3


# Candidate radii for the inner 1-D problem, as fractions of the axial span above the minimum
# radius; denser near the minimum radius where elongated links have their optimum.
_RADIUS_GRID = 0.5 * np.linspace(0.0, 1.0, 48) ** 2


def _axial(points: np.ndarray, d: np.ndarray, o: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rel = points - o
    t = rel @ d
    return t, np.maximum(np.einsum("ij,ij->i", rel, rel) - t * t, 0.0)


def _extent(t: np.ndarray, rho2: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment bounds (bottom, top) along the axis that cover every point at radius ``r`` (R,)."""
    h = np.sqrt(np.maximum(r[:, None] ** 2 - rho2, 0.0))  # (R, N)
    return (t + h).min(axis=1), (t - h).max(axis=1)


def _volume_on_line(points: np.ndarray, d: np.ndarray, o: np.ndarray) -> float:
    """Smallest capsule volume [m^3] with its axis on the line (o, d), over the radius grid."""
    t, rho2 = _axial(points, d, o)
    r = math.sqrt(float(rho2.max())) + float(np.ptp(t)) * _RADIUS_GRID
    bottom, top = _extent(t, rho2, r)
    return float(np.min(np.pi * r**2 * np.maximum(top - bottom, 0.0) + 4.0 / 3.0 * np.pi * r**3))


def _best_segment(points: np.ndarray, d: np.ndarray, o: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Endpoints of the smallest capsule on the line (o, d), the radius solved to 1e-9 m."""
    t, rho2 = _axial(points, d, o)
    r_min = math.sqrt(float(rho2.max()))

    def volume(r: float) -> float:
        bottom, top = _extent(t, rho2, np.array([r]))
        return capsule_volume_m3(r, max(float(top[0] - bottom[0]), 0.0))

    result = minimize_scalar(
        volume, bounds=(r_min, r_min + 0.5 * float(np.ptp(t))), method="bounded", options={"xatol": 1e-9}
    )
    r = float(result.x) if result.fun < volume(r_min) else r_min
    bottom, top = (float(x[0]) for x in _extent(t, rho2, np.array([r])))
    if top < bottom:  # a sphere suffices
        bottom = top = 0.5 * (bottom + top)
    return o + bottom * d, o + top * d


def fit_capsule(link_name: str, points_m: np.ndarray) -> LinkCapsule:
    """Tightest (minimum-volume, to the optimiser's tolerance) capsule enclosing ``points_m`` (N, 3).

    Deterministic: same points, same capsule. The result contains every point exactly (its radius
    is the largest point distance to the segment, so at least one point lies on the surface).
    """
    points = np.asarray(points_m, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) < 4:
        raise InvalidCapsule(f"{link_name}: need (N >= 4, 3) points, got shape {points.shape}")
    hull_points = points[ConvexHull(points).vertices]
    centre = hull_points.mean(axis=0)
    _, _, vt = np.linalg.svd(hull_points - centre)
    best: tuple[float, np.ndarray, np.ndarray] | None = None
    for k in range(3):  # start from each principal axis
        basis = np.roll(vt, -k, axis=0)

        def cost(params: np.ndarray, basis: np.ndarray = basis) -> float:
            return _volume_on_line(hull_points, *_line_frame(params, basis, centre))

        x = np.zeros(4)
        for _ in range(2):  # a restart re-expands a simplex that collapsed early
            x = minimize(
                cost, x, method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-12, "maxiter": 2000}
            ).x
        d, o = _line_frame(x, basis, centre)
        a, b = _best_segment(hull_points, d, o)
        radius = float(point_segment_distance_m(points, a, b).max())
        volume = capsule_volume_m3(radius, float(np.linalg.norm(b - a)))
        if best is None or volume < best[0]:
            best = (volume, a, b)
    _, a, b = best
    return LinkCapsule(link_name, a, b, float(point_segment_distance_m(points, a, b).max()))


def fit_panda_capsules() -> tuple[LinkCapsule, ...]:
    """Fit one capsule per link of ``COLLISION_LINK_NAMES`` to its URDF collision geometry."""
    return tuple(fit_capsule(name, link_collision_points(name)) for name in COLLISION_LINK_NAMES)


def write_capsules_json(path: Path = CAPSULES_JSON) -> tuple[LinkCapsule, ...]:
    """Fit the capsules and write them to ``path`` (default: the shipped ``capsules.json``)."""
    capsules = fit_panda_capsules()
    document = {
        "format_version": _FORMAT_VERSION,
        "description": "Panda link collision capsules in link frames [m], fitted by "
        "robots.panda.capsules.fit_panda_capsules to example-robot-data 6.0.0 panda.urdf collision "
        "geometry (fingers welded open). Regenerate: python -m robots.panda.capsules",
        "capsules": [c.to_json() for c in capsules],
    }
    Path(path).write_text(json.dumps(document, indent=2) + "\n")
    return capsules


@functools.cache
def _load(path: Path) -> tuple[LinkCapsule, ...]:
    try:
        document = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise InvalidCapsule(f"cannot read capsule file {path}: {e}") from e
    if document.get("format_version") != _FORMAT_VERSION:
        raise InvalidCapsule(
            f"{path}: format_version {document.get('format_version')!r} != {_FORMAT_VERSION}"
        )
    capsules = tuple(LinkCapsule.from_json(item) for item in document["capsules"])
    names = tuple(c.link_name for c in capsules)
    if names != COLLISION_LINK_NAMES:
        raise InvalidCapsule(f"{path}: capsules for {names}, expected {COLLISION_LINK_NAMES}")
    return capsules


def panda_capsules(path: Path = CAPSULES_JSON) -> tuple[LinkCapsule, ...]:
    """The shipped link capsules, in ``COLLISION_LINK_NAMES`` order (link0 .. link7, hand, fingers)."""
    return _load(Path(path))


def main() -> int:
    """Regenerate ``capsules.json`` and print each capsule [m] and its volume ratio to the hull."""
    for capsule in write_capsules_json():
        hull = ConvexHull(link_collision_points(capsule.link_name)).volume
        print(
            f"{capsule.link_name:18s} radius {capsule.radius_m:.4f} m  length {capsule.length_m:.4f} m  "
            f"volume/hull {capsule.volume_m3 / hull:.3f}"
        )
    print(f"wrote {CAPSULES_JSON}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
