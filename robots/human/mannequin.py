"""A kinematic human mannequin in a MuJoCo model: one mocap capsule body per body part.

The mannequin is driven kinematically: every control step the simulator writes each part's
pose into ``data.mocap_pos`` / ``data.mocap_quat`` (see :meth:`MannequinBinding.apply`). Mocap
bodies are not moved by contact forces, so the human moves exactly as its motion says and the
robot cannot push it; contacts with the robot are still detected (the capsules carry
``HUMAN_CONTYPE`` / ``HUMAN_CONAFFINITY`` from ``robots.collision_groups``), which is how
human-robot contacts are counted.

Bodies and their capsule geoms are named ``f"{prefix}/{part}"`` for ``part`` in
``BODY_PART_NAMES``. Each capsule lies along its body's local z axis, centred on the body origin,
with a fixed length from :func:`robots.human.body_parts.body_part_lengths` and the physical
(body-sized) radius ``BodyPart.body_radius_m`` unless ``radii="safety"`` is asked for.

The COCO keypoints themselves are not in the model: they come from the motion
(``MotionSequence.keypoints``), which is also what :meth:`MannequinBinding.part_poses` consumes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import mujoco
import numpy as np

from robots.collision_groups import GROUP_HUMAN, HUMAN_CONAFFINITY, HUMAN_CONTYPE
from robots.human.anthropometry import BodyDimensions
from robots.human.body_parts import BODY_PARTS, BodyPart, body_part_lengths, body_part_segments
from robots.human.errors import HumanParameterError

__all__ = [
    "DEFAULT_MANNEQUIN_RGBA",
    "MannequinLayout",
    "MannequinBinding",
    "add_mannequin",
    "segment_poses",
]

DEFAULT_MANNEQUIN_RGBA = (0.80, 0.62, 0.50, 1.0)
# Standing pose written into the spec so that a freshly compiled model shows the parts apart.
_PARK_SPACING_M = 0.5


def segment_poses(segments_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poses of capsules along local z from their segments.

    Args:
        segments_m: ``(..., 2, 3)`` proximal and distal points [m].

    Returns:
        ``pos (..., 3)``: segment midpoints [m]; ``quat (..., 4)``: unit quaternions (w, x, y, z)
        rotating the local z axis onto the proximal -> distal direction (the shortest rotation;
        for a segment pointing straight down, a half turn about x).
    """
    seg = np.asarray(segments_m, dtype=float)
    pos = 0.5 * (seg[..., 0, :] + seg[..., 1, :])
    d = seg[..., 1, :] - seg[..., 0, :]
    d = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    # q = (1 + z.d, z x d) normalised; z x d = (-dy, dx, 0).
    quat = np.stack([1.0 + d[..., 2], -d[..., 1], d[..., 0], np.zeros_like(d[..., 0])], axis=-1)
    norm = np.linalg.norm(quat, axis=-1, keepdims=True)
    flipped = norm[..., 0] < 1e-9
    quat = quat / np.maximum(norm, 1e-12)
    quat[flipped] = (0.0, 1.0, 0.0, 0.0)
    return pos, quat


@dataclass(frozen=True, eq=False)
class MannequinLayout:
    """What :func:`add_mannequin` put into a spec; bind it to the compiled model.

    Attributes:
        prefix: name prefix of the mannequin's bodies and geoms.
        dims: the person's dimensions the capsules were sized for.
        parts: the body parts, in mocap order of this mannequin.
        body_names: ``f"{prefix}/{part.name}"`` for each part.
        lengths_m: ``(P,)`` capsule segment lengths [m].
        radii_m: ``(P,)`` capsule radii [m].
    """

    prefix: str
    dims: BodyDimensions
    parts: tuple[BodyPart, ...]
    body_names: tuple[str, ...]
    lengths_m: np.ndarray
    radii_m: np.ndarray

    def bind(self, model: mujoco.MjModel) -> MannequinBinding:
        """Look up the mocap ids of this mannequin's bodies in a compiled model."""
        ids = []
        for name in self.body_names:
            body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
            if body_id < 0:
                raise HumanParameterError(
                    "model", f"has no body {name!r}; compile the spec add_mannequin edited"
                )
            mocap_id = int(model.body_mocapid[body_id])
            if mocap_id < 0:
                raise HumanParameterError("model", f"body {name!r} is not a mocap body")
            ids.append(mocap_id)
        geom_ids = tuple(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in self.body_names)
        return MannequinBinding(layout=self, mocap_ids=np.asarray(ids, dtype=np.int64), geom_ids=geom_ids)


@dataclass(frozen=True, eq=False)
class MannequinBinding:
    """A mannequin bound to a compiled model: turns keypoints into mocap poses and writes them.

    Attributes:
        layout: the mannequin's layout.
        mocap_ids: ``(P,)`` index of each part in ``data.mocap_pos`` / ``data.mocap_quat``.
        geom_ids: geom id of each part's capsule (for contact bookkeeping).
    """

    layout: MannequinLayout
    mocap_ids: np.ndarray
    geom_ids: tuple[int, ...]

    def part_poses(self, keypoints_world_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mocap poses for keypoints ``(N, 17, 3)`` (or ``(17, 3)``) in the world frame [m].

        Vectorised over N. Returns ``pos (N, P, 3)`` [m] and ``quat (N, P, 4)`` (w, x, y, z).
        Each capsule is centred on the midpoint of its keypoint segment and aligned with it;
        its length is fixed, so it matches the segment exactly for a rigid skeleton such as the
        one ``robots.human.motion`` produces.
        """
        segments = body_part_segments(keypoints_world_m, self.layout.dims, self.layout.parts)
        return segment_poses(segments)

    def apply(self, data: mujoco.MjData, pos: np.ndarray, quat: np.ndarray) -> None:
        """Write one frame of poses, ``pos (P, 3)`` [m] and ``quat (P, 4)`` (w, x, y, z), into ``data``."""
        data.mocap_pos[self.mocap_ids] = pos
        data.mocap_quat[self.mocap_ids] = quat


def add_mannequin(
    spec: mujoco.MjSpec,
    prefix: str,
    dims: BodyDimensions,
    rgba: Sequence[float] | Sequence[Sequence[float]] = DEFAULT_MANNEQUIN_RGBA,
    radii: Literal["body", "safety"] = "body",
    parts: tuple[BodyPart, ...] = BODY_PARTS,
) -> MannequinLayout:
    """Add one mocap capsule body per body part to ``spec.worldbody``.

    Args:
        spec: the model spec to edit (in place).
        prefix: name prefix, e.g. ``"human0"``; bodies and geoms are ``f"{prefix}/{part}"``.
        dims: the person's dimensions (capsule lengths and physical radii).
        rgba: colour of the capsules, or one colour per part of ``parts`` (an outfit's
            ``part_rgba``).
        radii: ``"body"`` (physical mannequin radii, default) or ``"safety"`` (DIN 33402-2 95th
            percentile radii, e.g. to visualise the safety capsules).
        parts: the body parts, default ``BODY_PARTS``.

    Returns:
        The layout; call ``layout.bind(model)`` after compiling.
    """
    if not prefix or "/" in prefix:
        raise HumanParameterError("prefix", f"must be a non-empty name without '/', got {prefix!r}")
    try:
        colours = np.asarray(rgba, dtype=float)
    except (TypeError, ValueError):
        colours = np.full((0,), np.nan)
    if colours.ndim == 1:
        colours = np.broadcast_to(colours, (len(parts), *colours.shape))
    if colours.shape != (len(parts), 4) or not np.all((colours >= 0.0) & (colours <= 1.0)):
        raise HumanParameterError(
            "rgba", f"must be 4 values in [0, 1], or 4 per body part ({len(parts)}), got {rgba!r}"
        )
    if radii not in ("body", "safety"):
        raise HumanParameterError("radii", f"must be 'body' or 'safety', got {radii!r}")
    lengths = body_part_lengths(dims, parts)
    radius = np.asarray([p.body_radius_m(dims) if radii == "body" else p.radius_m for p in parts])
    names = tuple(f"{prefix}/{p.name}" for p in parts)
    for i, (name, length, r, colour) in enumerate(zip(names, lengths, radius, colours, strict=True)):
        body = spec.worldbody.add_body(name=name, mocap=True, pos=[0.0, _PARK_SPACING_M * i, 0.0])
        body.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            size=[float(r), 0.5 * float(length), 0.0],
            rgba=[float(c) for c in colour],
            contype=HUMAN_CONTYPE,
            conaffinity=HUMAN_CONAFFINITY,
            group=GROUP_HUMAN,
        )
    return MannequinLayout(
        prefix=prefix,
        dims=dims,
        parts=tuple(parts),
        body_names=names,
        lengths_m=lengths,
        radii_m=radius,
    )
