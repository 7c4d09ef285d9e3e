"""Human-robot and robot-scene contact monitoring: distinct contacts, not physics-step counts.

Call ``ContactMonitor.update(data)`` after every ``mj_step``. It scans the ``data.ncon`` active
contacts (vectorised over the geom-kind table of the ``Cell``) and keeps one *event* per contact
episode:

- a human-robot event starts when any geom of a person touches any robot geom and ends when every
  geom pair that touched during the event is apart by more than ``release_distance_m``; so a link
  grazing a hand, whose contact flickers on and off at micrometre depth, is one contact, and an arm
  that hits a person with two links at once is one contact (``robot_links`` lists both);
- a robot-scene event is the same per scene object (work table, each occluder, the floor).

Each event records the onset (time, world position, robot speed, penetration, the first body part
and robot link) and, while it lasts, the maxima of robot speed and penetration and every body part
and link involved.

Robot speed at a contact: the linear speed [m/s] of the robot link's material point at the contact
position, ``|v_c + omega x (p - c)|`` with ``(omega, v_c)`` from ``mj_objectVelocity`` at the link's
centre of mass ``c`` (world orientation); equal to ``|J_p(p) qvel|``. Timing: after ``mj_step``,
``data.contact`` and the body velocities describe the state at the *start* of the step
(``data.time - dt``); events are stamped with ``data.time`` unless ``stamp_s`` is given, i.e. one
step (0.83 ms at 1200 Hz) late.

Real-time path: ``update`` never raises on contact data; it returns the human events that started.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from robots.cell import _validation as check
from robots.cell.cell import Cell, GeomKind
from robots.cell.errors import InvalidCellConfig

__all__ = ["ContactEvent", "ContactMonitor", "SceneContactEvent"]

# plain ints: comparing numpy arrays with IntEnum members goes through slow enum lookups
_ROBOT, _HUMAN, _SCENE = int(GeomKind.ROBOT), int(GeomKind.HUMAN), int(GeomKind.SCENE)


@dataclass(frozen=True)
class ContactEvent:
    """One distinct human-robot contact (episode).

    Attributes:
        stamp_s: time the person started touching the robot [s].
        human: human name (mannequin prefix).
        body_part: the body part that touched first (``robots.human`` part name).
        robot_link: the robot link (body) that touched first.
        position_world_m: (3,) contact position at onset, world frame [m].
        robot_speed_mps: robot speed at the contact point at onset [m/s].
        penetration_m: penetration depth at onset [m] (>= 0).
        max_robot_speed_mps: largest robot speed at a contact point during the event [m/s].
        max_penetration_m: largest penetration during the event [m].
        body_parts: every body part that touched the robot during the event.
        robot_links: every robot link that touched the person during the event.
        end_s: time of the last step in contact or within the release distance [s]; ``None``
            while the event lasts.
        robot_speed_toward_mps: at onset, the robot point's speed along the contact normal toward
            the person [m/s] (negative: moving away).
        normal_world: (3,) at onset, the unit contact normal from the robot into the person.
        human_geom, robot_geom: at onset, the touched mannequin geom and robot geom (ids).
    """

    stamp_s: float
    human: str
    body_part: str
    robot_link: str
    position_world_m: np.ndarray
    robot_speed_mps: float
    penetration_m: float
    max_robot_speed_mps: float
    max_penetration_m: float
    body_parts: frozenset[str]
    robot_links: frozenset[str]
    end_s: float | None = None
    robot_speed_toward_mps: float = 0.0
    normal_world: np.ndarray | None = None
    human_geom: int = -1
    robot_geom: int = -1


@dataclass(frozen=True)
class SceneContactEvent:
    """One distinct contact of the robot with a scene object (furniture, glass, floor).

    Attributes as in ``ContactEvent``; ``scene_object`` is the asset's body name (or ``"floor"``).
    """

    stamp_s: float
    scene_object: str
    robot_link: str
    position_world_m: np.ndarray
    robot_speed_mps: float
    penetration_m: float
    max_robot_speed_mps: float
    max_penetration_m: float
    robot_links: frozenset[str]
    end_s: float | None = None


@dataclass(eq=False)
class _Open:
    """Mutable record of an event in progress."""

    start_s: float
    part: str
    link: str
    position_world_m: np.ndarray
    speed_mps: float
    penetration_m: float
    max_speed_mps: float
    max_penetration_m: float
    last_s: float
    speed_toward_mps: float = 0.0
    normal_world: np.ndarray | None = None
    other_geom: int = -1
    robot_geom: int = -1
    parts: set[str] = field(default_factory=set)
    links: set[str] = field(default_factory=set)
    pairs: set[tuple[int, int]] = field(default_factory=set)  # (robot geom, other geom)


# One contact point: (robot geom, other geom, part, link, position (3,), speed, penetration,
# speed along the normal into the other geom, that normal (3,)).
_Point = tuple[int, int, str, str, np.ndarray, float, float, float, np.ndarray]


@dataclass
class _Tracker:
    """Opens, extends and closes the events of one family (per human, or per scene object)."""

    make: Callable[[str, _Open, float | None], object]
    open: dict[str, _Open] = field(default_factory=dict)
    closed: list[object] = field(default_factory=list)

    def step(self, stamp_s: float, seen: dict[str, list[_Point]], apart: Callable[[int, int], bool]) -> list:
        started = []
        for key, points in seen.items():
            rec = self.open.get(key)
            if rec is None:
                g_r, g_o, part, link, pos, speed, pen, toward, normal = max(points, key=lambda p: p[6])
                rec = _Open(
                    stamp_s, part, link, pos, speed, pen, speed, pen, stamp_s, toward, normal, g_o, g_r
                )
                self.open[key] = rec
                started.append(key)
            for g_r, g_o, part, link, _, speed, pen, _, _ in points:
                rec.max_speed_mps = max(rec.max_speed_mps, speed)
                rec.max_penetration_m = max(rec.max_penetration_m, pen)
                rec.parts.add(part)
                rec.links.add(link)
                rec.pairs.add((g_r, g_o))
            rec.last_s = stamp_s
        for key in [k for k in self.open if k not in seen]:
            rec = self.open[key]
            if all(apart(g_r, g_o) for g_r, g_o in rec.pairs):
                del self.open[key]
                self.closed.append(self.make(key, rec, rec.last_s))
            else:  # within the release distance (or passing through with collisions off): touching
                rec.last_s = stamp_s
        return [self.make(k, self.open[k], None) for k in started]

    def events(self) -> tuple:
        ongoing = [self.make(k, r, None) for k, r in self.open.items()]
        return tuple(sorted((*self.closed, *ongoing), key=lambda e: e.stamp_s))

    def count(self) -> int:
        return len(self.closed) + len(self.open)


class ContactMonitor:
    """Counts distinct human-robot and robot-scene contacts of a ``Cell`` (see module docstring).

    Args:
        cell: the cell whose geoms are classified.
        release_distance_m: an event ends once every geom pair that touched is farther apart than
            this [m] (hysteresis against contact flicker; default 5 mm).
    """

    def __init__(self, cell: Cell, release_distance_m: float = 0.005) -> None:
        release = check.finite_scalar("release_distance_m", release_distance_m)
        if release < 0.0:
            raise InvalidCellConfig("release_distance_m", f"must be >= 0, got {release}")
        self._release_m = release
        self._model = cell.model
        self._kind = np.asarray(cell.geom_kind)  # (ngeom,)
        self._owner = cell.geom_owner
        self._body = cell.model.geom_bodyid
        self._vel = np.zeros(6)
        self._lever = np.zeros(3)
        self._spin = np.zeros(3)
        self._data: mujoco.MjData | None = None
        self._human = _Tracker(self._make_human)
        self._scene = _Tracker(self._make_scene)

    @staticmethod
    def _make_human(key: str, rec: _Open, end_s: float | None) -> ContactEvent:
        return ContactEvent(
            rec.start_s, key, rec.part, rec.link, rec.position_world_m, rec.speed_mps, rec.penetration_m,
            rec.max_speed_mps, rec.max_penetration_m, frozenset(rec.parts), frozenset(rec.links), end_s,
            rec.speed_toward_mps, rec.normal_world, rec.other_geom, rec.robot_geom,
        )  # fmt: skip

    @staticmethod
    def _make_scene(key: str, rec: _Open, end_s: float | None) -> SceneContactEvent:
        return SceneContactEvent(
            rec.start_s, key, rec.link, rec.position_world_m, rec.speed_mps, rec.penetration_m,
            rec.max_speed_mps, rec.max_penetration_m, frozenset(rec.links), end_s,
        )  # fmt: skip

    def point_velocity_mps(self, data: mujoco.MjData, body_id: int, point_world_m: np.ndarray) -> np.ndarray:
        """Linear velocity [m/s] (3,) of the material point of body ``body_id`` at ``point_world_m``."""
        mujoco.mj_objectVelocity(self._model, data, mujoco.mjtObj.mjOBJ_BODY, body_id, self._vel, 0)
        np.subtract(point_world_m, data.xipos[body_id], out=self._lever)
        mujoco.mju_cross(self._spin, self._vel[:3], self._lever)  # omega x (p - c)
        return self._vel[3:] + self._spin

    def point_speed_mps(self, data: mujoco.MjData, body_id: int, point_world_m: np.ndarray) -> float:
        """Linear speed [m/s] of the material point of body ``body_id`` at ``point_world_m`` (3,)."""
        return float(np.linalg.norm(self.point_velocity_mps(data, body_id, point_world_m)))

    def _apart(self, geom_a: int, geom_b: int) -> bool:
        dist = mujoco.mj_geomDistance(self._model, self._data, geom_a, geom_b, self._release_m + 1e-3, None)
        return dist > self._release_m

    def update(self, data: mujoco.MjData, stamp_s: float | None = None) -> tuple[ContactEvent, ...]:
        """Scan ``data``'s contacts (after ``mj_step``); return the human contacts that started now."""
        stamp = float(data.time if stamp_s is None else stamp_s)
        human_seen: dict[str, list[_Point]] = {}
        scene_seen: dict[str, list[_Point]] = {}
        n = data.ncon
        if n:
            contact = data.contact
            geom = contact.geom[:n]  # (n, 2)
            kind = self._kind[geom]  # (n, 2)
            robot_first = kind[:, 0] == _ROBOT
            other = np.where(robot_first, kind[:, 1], kind[:, 0])  # (n,)
            has_robot = robot_first | (kind[:, 1] == _ROBOT)
            relevant = has_robot & ((other == _HUMAN) | (other == _SCENE)) & (contact.dist[:n] <= 0.0)
            for i in np.flatnonzero(relevant):
                g_r, g_o = (
                    (int(geom[i, 0]), int(geom[i, 1]))
                    if robot_first[i]
                    else (int(geom[i, 1]), int(geom[i, 0]))
                )
                pos = np.array(contact.pos[i])
                velocity = self.point_velocity_mps(data, int(self._body[g_r]), pos)
                # the contact normal points from the pair's first geom to its second
                normal = np.array(contact.frame[i][:3]) * (1.0 if robot_first[i] else -1.0)
                owner = self._owner[g_o]
                point = (
                    g_r, g_o, owner.part, self._owner[g_r].name, pos, float(np.linalg.norm(velocity)),
                    float(-contact.dist[i]), float(velocity @ normal), normal,
                )  # fmt: skip
                seen = human_seen if other[i] == _HUMAN else scene_seen
                seen.setdefault(owner.name, []).append(point)
        self._data = data
        started = self._human.step(stamp, human_seen, self._apart)
        self._scene.step(stamp, scene_seen, self._apart)
        return tuple(started)

    def reset(self) -> None:
        """Forget every event (e.g. between runs)."""
        self._human = _Tracker(self._make_human)
        self._scene = _Tracker(self._make_scene)

    @property
    def human_contact_count(self) -> int:
        """Number of distinct human-robot contacts so far (ongoing ones included)."""
        return self._human.count()

    @property
    def scene_contact_count(self) -> int:
        """Number of distinct robot-scene contacts so far (ongoing ones included)."""
        return self._scene.count()

    @property
    def events(self) -> tuple[ContactEvent, ...]:
        """Every human-robot contact, by onset time; ongoing ones have ``end_s = None``."""
        return self._human.events()

    @property
    def scene_events(self) -> tuple[SceneContactEvent, ...]:
        """Every robot-scene contact, by onset time; ongoing ones have ``end_s = None``."""
        return self._scene.events()

    @property
    def tracking(self) -> bool:
        """Whether any contact episode (human or scene) is open: `update` must then run every step."""
        return bool(self._human.open or self._scene.open)

    @property
    def in_contact(self) -> bool:
        """Whether a human-robot contact is ongoing."""
        return bool(self._human.open)
