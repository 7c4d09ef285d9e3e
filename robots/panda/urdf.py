"""A small, typed reader for the parts of the Panda URDF this package uses.

Pinocchio parses the URDF itself; this reader feeds the MuJoCo model and the capsule fit, so the
two simulators see the same numbers without either one's importer quirks (MuJoCo's URDF importer
cannot read the ``.dae`` visual meshes and fuses fixed links).

Conventions follow the URDF spec: ``origin`` is the pose of the child frame in the parent frame,
``rpy`` are fixed-axis roll-pitch-yaw angles, ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from robots.panda.description import resolve_package_uri, urdf_path
from robots.panda.errors import PandaError

__all__ = [
    "UrdfCollision",
    "UrdfInertial",
    "UrdfJoint",
    "UrdfLink",
    "UrdfOrigin",
    "UrdfRobot",
    "load_urdf",
]


def _floats(text: str | None, n: int, default: float = 0.0) -> np.ndarray:
    if text is None:
        return np.full(n, default)
    values = np.array([float(v) for v in text.split()])
    if values.shape != (n,):
        raise PandaError(f"expected {n} numbers in URDF attribute, got {text!r}")
    return values


@dataclass(frozen=True)
class UrdfOrigin:
    """Pose of a child frame in its parent frame: ``xyz_m`` (3,) and fixed-axis ``rpy_rad`` (3,)."""

    xyz_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rpy_rad: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @classmethod
    def from_element(cls, element: ET.Element | None) -> UrdfOrigin:
        if element is None:
            return cls()
        return cls(_floats(element.get("xyz"), 3), _floats(element.get("rpy"), 3))

    @property
    def rotation(self) -> np.ndarray:
        """Rotation matrix (3, 3) of the child frame in the parent frame."""
        return Rotation.from_euler("xyz", self.rpy_rad).as_matrix()

    @property
    def quat_wxyz(self) -> np.ndarray:
        """Unit quaternion (4,) in MuJoCo's (w, x, y, z) order."""
        x, y, z, w = Rotation.from_euler("xyz", self.rpy_rad).as_quat()
        return np.array([w, x, y, z])

    @property
    def transform(self) -> np.ndarray:
        """Homogeneous transform (4, 4) ``T_parent_child``."""
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.xyz_m
        return T


@dataclass(frozen=True)
class UrdfInertial:
    """Mass [kg], centre of mass frame ``origin`` in the link frame, inertia [kg m^2] about the COM.

    ``inertia_kgm2`` is (6,) in MuJoCo ``fullinertia`` order: ixx, iyy, izz, ixy, ixz, iyz, expressed
    in the ``origin`` frame.
    """

    mass_kg: float
    origin: UrdfOrigin
    inertia_kgm2: np.ndarray


@dataclass(frozen=True)
class UrdfCollision:
    """One collision element in its link: a mesh file or a box of ``box_size_m`` (3,) full lengths."""

    origin: UrdfOrigin
    mesh_path: Path | None = None
    box_size_m: np.ndarray | None = None


@dataclass(frozen=True)
class UrdfLink:
    name: str
    inertial: UrdfInertial | None
    collisions: tuple[UrdfCollision, ...]


@dataclass(frozen=True)
class UrdfJoint:
    """A URDF joint. Limits: ``lower``/``upper`` [rad or m], ``effort`` [N m or N], ``velocity``."""

    name: str
    type: str
    parent: str
    child: str
    origin: UrdfOrigin
    axis: np.ndarray
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None
    damping: float = 0.0


@dataclass(frozen=True)
class UrdfRobot:
    """Links and joints by name, in file order."""

    links: dict[str, UrdfLink]
    joints: dict[str, UrdfJoint]

    def child_joints(self, link_name: str) -> tuple[UrdfJoint, ...]:
        """Joints whose parent is ``link_name``, in file order."""
        return tuple(j for j in self.joints.values() if j.parent == link_name)

    def joint_to(self, link_name: str) -> UrdfJoint:
        """The joint whose child is ``link_name``."""
        for joint in self.joints.values():
            if joint.child == link_name:
                return joint
        raise PandaError(f"no joint has child link {link_name!r}; links: {sorted(self.links)}")


def _parse_link(element: ET.Element) -> UrdfLink:
    inertial = None
    inertial_el = element.find("inertial")
    if inertial_el is not None:
        i = inertial_el.find("inertia")
        names = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
        inertia = np.array([float(i.get(n, "0")) for n in names]) if i is not None else np.zeros(6)
        mass_el = inertial_el.find("mass")
        mass = float(mass_el.get("value", "0")) if mass_el is not None else 0.0
        inertial = UrdfInertial(mass, UrdfOrigin.from_element(inertial_el.find("origin")), inertia)
    collisions = []
    for col in element.findall("collision"):
        origin = UrdfOrigin.from_element(col.find("origin"))
        mesh = col.find("geometry/mesh")
        box = col.find("geometry/box")
        if mesh is not None:
            collisions.append(UrdfCollision(origin, mesh_path=resolve_package_uri(mesh.get("filename", ""))))
        elif box is not None:
            collisions.append(UrdfCollision(origin, box_size_m=_floats(box.get("size"), 3)))
        else:
            raise PandaError(f"link {element.get('name')!r}: unsupported collision geometry")
    return UrdfLink(element.get("name", ""), inertial, tuple(collisions))


def _parse_joint(element: ET.Element) -> UrdfJoint:
    limit = element.find("limit")
    dynamics = element.find("dynamics")
    axis = element.find("axis")  # URDF default axis: (1, 0, 0)

    def lim(key: str) -> float | None:
        return None if limit is None or limit.get(key) is None else float(limit.get(key))

    return UrdfJoint(
        name=element.get("name", ""),
        type=element.get("type", ""),
        parent=element.find("parent").get("link", ""),
        child=element.find("child").get("link", ""),
        origin=UrdfOrigin.from_element(element.find("origin")),
        axis=_floats(axis.get("xyz"), 3) if axis is not None else np.array([1.0, 0.0, 0.0]),
        lower=lim("lower"),
        upper=lim("upper"),
        effort=lim("effort"),
        velocity=lim("velocity"),
        damping=float(dynamics.get("damping", "0")) if dynamics is not None else 0.0,
    )


@functools.cache
def _load(path: Path) -> UrdfRobot:
    root = ET.parse(path).getroot()
    links = {link.name: link for link in map(_parse_link, root.findall("link"))}
    joints = {joint.name: joint for joint in map(_parse_joint, root.findall("joint"))}
    return UrdfRobot(links, joints)


def load_urdf(path: Path | None = None) -> UrdfRobot:
    """Parse the Panda URDF (default: :func:`robots.panda.description.urdf_path`); cached, read-only."""
    return _load(Path(path) if path is not None else urdf_path())
