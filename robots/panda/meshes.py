"""Collision geometry of the Panda links as point sets in their link frames.

The URDF's collision meshes are binary STL files in metres; each ``<collision>`` element places
its geometry in the link frame through its ``<origin>`` (identity for the meshes of panda.urdf,
non-identity for the fingers' boxes). Points returned here already include that transform.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from robots.panda.errors import PandaError
from robots.panda.urdf import UrdfCollision, load_urdf

__all__ = ["link_collision_points", "read_stl_triangles"]

_STL_RECORD = np.dtype([("normal", "<f4", 3), ("vertices", "<f4", (3, 3)), ("attribute", "<u2")])


@functools.cache
def _read_stl(path: Path) -> np.ndarray:
    raw = path.read_bytes()
    if len(raw) < 84:
        raise PandaError(f"{path}: too short for a binary STL")
    count = int(np.frombuffer(raw, dtype="<u4", count=1, offset=80)[0])
    if len(raw) != 84 + count * _STL_RECORD.itemsize:
        raise PandaError(f"{path}: not a binary STL ({len(raw)} bytes for {count} triangles)")
    triangles = np.frombuffer(raw, dtype=_STL_RECORD, count=count, offset=84)["vertices"].astype(float)
    triangles.setflags(write=False)
    return triangles


def read_stl_triangles(path: Path) -> np.ndarray:
    """Triangles (T, 3, 3) [m] of a binary STL file, in the file's frame (read-only, cached)."""
    return _read_stl(Path(path))


def _box_corners(size_m: np.ndarray) -> np.ndarray:
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    return 0.5 * signs * size_m  # (8, 3)


def _collision_points(collision: UrdfCollision) -> np.ndarray:
    if collision.mesh_path is not None:
        local = np.unique(read_stl_triangles(collision.mesh_path).reshape(-1, 3), axis=0)
    elif collision.box_size_m is not None:
        local = _box_corners(collision.box_size_m)
    else:
        raise PandaError("collision element has neither mesh nor box")
    T = collision.origin.transform
    return local @ T[:3, :3].T + T[:3, 3]


def link_collision_points(link_name: str) -> np.ndarray:
    """All collision-geometry vertices of ``link_name`` in its link frame [m] (N, 3).

    Mesh vertices are deduplicated; boxes contribute their 8 corners (a capsule containing the
    corners contains the box, capsules being convex).
    """
    robot = load_urdf()
    if link_name not in robot.links:
        raise PandaError(f"unknown link {link_name!r}; links: {sorted(robot.links)}")
    collisions = robot.links[link_name].collisions
    if not collisions:
        raise PandaError(f"link {link_name!r} has no collision geometry")
    return np.concatenate([_collision_points(c) for c in collisions], axis=0)
