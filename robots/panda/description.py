"""Where the Panda description lives and what it is called.

The single source of truth for the robot is the Franka Panda URDF shipped by
``example-robot-data`` (PyPI, 6.0.0: a cmeel package without a Python loader). This module finds
that file under the installed prefix and names the joints, links and collision meshes; the
Pinocchio model, the collision capsules and the MuJoCo model are all derived from it.

Finger welding: the gripper is modelled rigid, both fingers at ``FINGER_OPENING_M`` (the
prismatic ``panda_finger_joint1/2`` value, metres per finger, measured from the hand's centre
plane). Pinocchio locks them at this value and MuJoCo welds the finger bodies there.
"""

from __future__ import annotations

import functools
import importlib.metadata
import os
import sys
from pathlib import Path

from robots.panda.errors import DescriptionNotFound

__all__ = [
    "ARM_JOINT_NAMES",
    "COLLISION_LINK_NAMES",
    "FINGER_JOINT_NAMES",
    "FINGER_LINK_NAMES",
    "FINGER_OPENING_M",
    "HAND_TCP_FRAME",
    "LINK8_FRAME",
    "ROBOT_LINK_NAMES",
    "collision_mesh_dir",
    "description_dir",
    "resolve_package_uri",
    "urdf_path",
]

ARM_JOINT_NAMES: tuple[str, ...] = tuple(f"panda_joint{i}" for i in range(1, 8))
FINGER_JOINT_NAMES: tuple[str, ...] = ("panda_finger_joint1", "panda_finger_joint2")
FINGER_LINK_NAMES: tuple[str, ...] = ("panda_leftfinger", "panda_rightfinger")
# Links with mass and collision geometry, root first (the bodies of the MuJoCo model).
ROBOT_LINK_NAMES: tuple[str, ...] = (
    *(f"panda_link{i}" for i in range(8)),
    "panda_hand",
    *FINGER_LINK_NAMES,
)
# Links that get a collision capsule (all of them: the fingers' URDF collision boxes too).
COLLISION_LINK_NAMES: tuple[str, ...] = ROBOT_LINK_NAMES
LINK8_FRAME = "panda_link8"  # flange frame, 0.107 m along panda_link7's z axis
HAND_TCP_FRAME = "panda_hand_tcp"  # 0.1034 m along panda_hand's z axis, between the fingertips
# Finger opening at which the gripper is welded [m per finger] (URDF range 0 .. 0.04): fully open,
# so the fixed collision geometry covers every opening the real gripper can take.
FINGER_OPENING_M = 0.04

_PACKAGE = "example-robot-data"
_RELATIVE_URDF = Path("robots/panda_description/urdf/panda.urdf")
_SHARE = Path("share/example-robot-data")


def _candidates() -> list[Path]:
    """Candidate ``share/example-robot-data`` directories, most specific first."""
    found: list[Path] = []
    try:
        dist = importlib.metadata.distribution(_PACKAGE)
    except importlib.metadata.PackageNotFoundError:
        dist = None
    if dist is not None:
        for file in dist.files or ():
            if Path(str(file)).as_posix().endswith(_RELATIVE_URDF.as_posix()):
                found.append(Path(str(dist.locate_file(file))).parents[3])
                break
        found.append(Path(str(dist.locate_file("cmeel.prefix"))) / _SHARE)
    for prefix in (sys.prefix, sys.base_prefix):
        found.append(Path(prefix) / _SHARE)
        found.extend(Path(p) / "cmeel.prefix" / _SHARE for p in sys.path if p)
    found.extend(Path(p) / _SHARE for p in os.environ.get("CMAKE_PREFIX_PATH", "").split(os.pathsep) if p)
    return list(dict.fromkeys(found))


@functools.cache
def urdf_path() -> Path:
    """Absolute path of example-robot-data's ``panda.urdf``.

    The environment variable ``PANDA_URDF`` overrides the search (it must name an existing file).

    Raises:
        DescriptionNotFound: with the list of locations searched.
    """
    override = os.environ.get("PANDA_URDF")
    if override:
        path = Path(override).expanduser().resolve()
        if path.is_file():
            return path
        raise DescriptionNotFound([path])
    searched = []
    for share in _candidates():
        path = share / _RELATIVE_URDF
        searched.append(path)
        if path.is_file():
            return path.resolve()
    raise DescriptionNotFound(searched)


def description_dir() -> Path:
    """The ``panda_description`` directory (holds ``urdf/`` and ``meshes/``)."""
    return urdf_path().parents[1]


def collision_mesh_dir() -> Path:
    """Directory of the collision STL meshes (metres, in their link frames)."""
    return description_dir() / "meshes" / "collision"


def resolve_package_uri(uri: str) -> Path:
    """Turn a URDF mesh ``filename`` (``package://example-robot-data/...`` or a path) into a path."""
    prefix = f"package://{_PACKAGE}/"
    if uri.startswith(prefix):
        return urdf_path().parents[3] / uri[len(prefix) :]
    path = Path(uri)
    return path if path.is_absolute() else urdf_path().parent / path
