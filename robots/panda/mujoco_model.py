"""MuJoCo model of the Panda, built from the same URDF as the Pinocchio model.

The spec is assembled element by element from :mod:`robots.panda.urdf` (MuJoCo's URDF importer
cannot read the ``.dae`` visual meshes and would fuse the fixed frames we need):

- bodies ``panda_link0`` (root, at the parent frame's origin) .. ``panda_link7``, ``panda_hand``,
  ``panda_leftfinger``, ``panda_rightfinger``; URDF inertials (mass, COM, full inertia);
  ``gravcomp = 1`` on every body, so the servos only supply inertial and contact forces;
- hinge joints ``panda_joint1..7`` with the datasheet position ranges, URDF damping, armature
  ``ARMATURE_KGM2`` (reflected rotor inertia; also what keeps the stiff wrist servos stable);
- fingers welded at ``FINGER_OPENING_M`` (no finger joints);
- collision geoms: the fitted capsules (``robots.collision_groups`` ROBOT bits, group
  GROUP_COLLISION); ``panda_link0``'s capsule reaches below the table top, so it collides with the
  HUMAN only; visual geoms: the URDF collision STL meshes (contype = conaffinity = 0, GROUP_VISUAL,
  no mass);
- position actuators named like the joints, gains ``SERVO_KP``/``SERVO_KV``, ctrlrange = position
  limits, forcerange = URDF effort limits;
- sites ``panda_link8`` (on panda_link7) and ``panda_hand_tcp`` (on panda_hand) at the URDF frames;
- keyframe ``home`` = ``HOME_Q_RAD`` (qpos and ctrl).

Scenes build on this spec (``robots.cell.build_cell`` adds the furniture, people and cameras to
a fresh ``panda_spec()``) rather than attaching it, which keeps the names unprefixed without
MuJoCo 4.0.1's empty-prefix warning. ``panda_spec`` leaves ``option`` at MuJoCo defaults;
:func:`set_cell_options` sets ``TIMESTEP_S`` and ``implicitfast``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from robots import collision_groups as cg
from robots.panda.capsules import LinkCapsule, panda_capsules
from robots.panda.description import (
    ARM_JOINT_NAMES,
    FINGER_JOINT_NAMES,
    FINGER_OPENING_M,
    HAND_TCP_FRAME,
    LINK8_FRAME,
    ROBOT_LINK_NAMES,
    collision_mesh_dir,
)
from robots.panda.errors import InvalidJointVector, PandaError
from robots.panda.limits import HOME_Q_RAD, PANDA_LIMITS
from robots.panda.urdf import UrdfOrigin, UrdfRobot, load_urdf

__all__ = [
    "ARMATURE_KGM2",
    "SERVO_KP",
    "SERVO_KV",
    "TIMESTEP_S",
    "mujoco_model",
    "panda_spec",
    "servo_command",
    "set_cell_options",
]

TIMESTEP_S = 1.0 / 1200.0  # simulation step of the cell [s]
# Reflected rotor inertia added to every joint [kg m^2].
ARMATURE_KGM2 = 0.1
# Position-servo stiffness [N m/rad] and damping [N m s/rad], panda_joint1..7: damping ratio ~0.9
# at the mean joint-space inertia over random configurations (armature included: 1.56, 2.18, 0.88,
# 1.00, 0.14, 0.15, 0.11 kg m^2). The damping acts on the joint velocity itself (MuJoCo position
# actuator); servo_command() adds the feed-forward that cancels its steady lag.
SERVO_KP = np.array([6000.0, 6000.0, 5000.0, 5000.0, 2500.0, 2500.0, 2500.0])
SERVO_KV = np.array([180.0, 180.0, 130.0, 130.0, 35.0, 35.0, 30.0])
SERVO_KP.setflags(write=False)
SERVO_KV.setflags(write=False)

_CAPSULE_RGBA = (0.9, 0.4, 0.1, 0.4)
_VISUAL_RGBA = (0.95, 0.95, 0.95, 1.0)


def servo_command(q_ref_rad: np.ndarray, qd_ref_radps: np.ndarray) -> np.ndarray:
    """Actuator ``ctrl`` (..., 7) [rad] that tracks ``q_ref_rad`` moving at ``qd_ref_radps`` (..., 7).

    The position actuator's force is ``kp (ctrl - q) - kv qd``; adding the velocity feed-forward
    ``kv/kp qd_ref`` removes the damping lag ``kv qd / kp`` (30 mrad per rad/s on joint 1 without it).
    The result is clipped to the position limits (the actuators' ctrlrange). Accepts one joint
    vector or a batch (one row per physics step).
    """
    q_ref = np.asarray(q_ref_rad, dtype=float)
    qd_ref = np.asarray(qd_ref_radps, dtype=float)
    if q_ref.shape != qd_ref.shape or q_ref.shape[-1:] != (7,):
        raise InvalidJointVector("q_ref_rad/qd_ref_radps", q_ref.shape, (7,))
    if not (np.isfinite(q_ref).all() and np.isfinite(qd_ref).all()):
        raise InvalidJointVector("q_ref_rad/qd_ref_radps (non-finite)", q_ref.shape, (7,))
    return np.clip(q_ref + SERVO_KV / SERVO_KP * qd_ref, PANDA_LIMITS.q_min_rad, PANDA_LIMITS.q_max_rad)


def _set_pose(element, origin: UrdfOrigin) -> None:
    element.pos = origin.xyz_m
    element.quat = origin.quat_wxyz


def _add_inertial(body: mujoco.MjsBody, robot: UrdfRobot, link: str) -> None:
    inertial = robot.links[link].inertial
    if inertial is None or inertial.mass_kg <= 0.0:
        raise PandaError(f"link {link!r} has no positive URDF mass")
    body.explicitinertial = True
    body.mass = inertial.mass_kg
    body.ipos = inertial.origin.xyz_m
    body.iquat = inertial.origin.quat_wxyz
    body.fullinertia = inertial.inertia_kgm2


def _add_capsule(body: mujoco.MjsBody, capsule: LinkCapsule) -> None:
    conaffinity = cg.HUMAN if capsule.link_name == "panda_link0" else cg.ROBOT_CONAFFINITY
    common = dict(
        name=f"{capsule.link_name}_capsule",
        size=[capsule.radius_m, 0.0, 0.0],
        contype=cg.ROBOT_CONTYPE,
        conaffinity=conaffinity,
        group=cg.GROUP_COLLISION,
        rgba=_CAPSULE_RGBA,
        density=0.0,
    )
    if capsule.length_m > 0.0:
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[*capsule.a_link_m, *capsule.b_link_m], **common
        )
    else:
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=capsule.a_link_m, **common)


def _add_visuals(spec: mujoco.MjSpec, body: mujoco.MjsBody, robot: UrdfRobot, link: str) -> None:
    for k, collision in enumerate(robot.links[link].collisions):
        if collision.mesh_path is None:
            continue
        mesh_name = f"{link}_mesh{k}"
        spec.add_mesh(name=mesh_name, file=str(collision.mesh_path))
        geom = body.add_geom(
            name=f"{link}_visual{k}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=mesh_name,
            contype=cg.VISUAL_CONTYPE,
            conaffinity=cg.VISUAL_CONAFFINITY,
            group=cg.GROUP_VISUAL,
            rgba=_VISUAL_RGBA,
            density=0.0,
        )
        _set_pose(geom, collision.origin)


def _add_finger_visual(spec: mujoco.MjSpec, body: mujoco.MjsBody, side: int) -> None:
    """The finger's STL (the URDF uses boxes for finger collision; the STL still looks right)."""
    name = f"{body.name}_mesh"
    spec.add_mesh(name=name, file=str(collision_mesh_dir() / "finger.stl"))
    body.add_geom(
        name=f"{body.name}_visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=name,
        quat=[1.0, 0.0, 0.0, 0.0] if side > 0 else [0.0, 0.0, 0.0, 1.0],  # right finger: yaw pi
        contype=cg.VISUAL_CONTYPE,
        conaffinity=cg.VISUAL_CONAFFINITY,
        group=cg.GROUP_VISUAL,
        rgba=_VISUAL_RGBA,
        density=0.0,
    )


def panda_spec() -> mujoco.MjSpec:
    """A fresh MjSpec of the Panda (see the module docstring for its contents).

    ``option`` stays at MuJoCo defaults (the scene built on it sets them); no floor.
    """
    robot = load_urdf()
    capsules = {c.link_name: c for c in panda_capsules()}
    spec = mujoco.MjSpec()
    spec.modelname = "panda"
    spec.compiler.degree = False
    spec.compiler.autolimits = True

    bodies: dict[str, mujoco.MjsBody] = {}
    root = spec.worldbody.add_body(name="panda_link0", gravcomp=1.0)
    bodies["panda_link0"] = root
    chain = list(ARM_JOINT_NAMES)
    for i, joint_name in enumerate(chain):
        joint = robot.joints[joint_name]
        body = bodies[joint.parent].add_body(name=joint.child, gravcomp=1.0)
        _set_pose(body, joint.origin)
        body.add_joint(
            name=joint_name,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=joint.axis,
            range=[PANDA_LIMITS.q_min_rad[i], PANDA_LIMITS.q_max_rad[i]],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            armature=ARMATURE_KGM2,
            damping=joint.damping,
        )
        bodies[joint.child] = body

    # Fixed frames below panda_link7: link8 (site), hand (body), tcp (site), fingers (welded bodies).
    T_7_8 = robot.joint_to(LINK8_FRAME).origin
    bodies["panda_link7"].add_site(name=LINK8_FRAME, pos=T_7_8.xyz_m, quat=T_7_8.quat_wxyz)
    T_7_hand = T_7_8.transform @ robot.joint_to("panda_hand").origin.transform
    hand = bodies["panda_link7"].add_body(name="panda_hand", gravcomp=1.0)
    hand.pos = T_7_hand[:3, 3]
    hand.quat = _quat_wxyz(T_7_hand[:3, :3])
    bodies["panda_hand"] = hand
    tcp = robot.joint_to(HAND_TCP_FRAME).origin
    hand.add_site(name=HAND_TCP_FRAME, pos=tcp.xyz_m, quat=tcp.quat_wxyz)
    for side, joint_name in zip((1, -1), FINGER_JOINT_NAMES, strict=True):
        joint = robot.joints[joint_name]
        finger = hand.add_body(name=joint.child, gravcomp=1.0)
        finger.pos = joint.origin.xyz_m + FINGER_OPENING_M * joint.axis
        finger.quat = joint.origin.quat_wxyz
        bodies[joint.child] = finger
        _add_finger_visual(spec, finger, side)

    for link in ROBOT_LINK_NAMES:
        _add_inertial(bodies[link], robot, link)
        _add_capsule(bodies[link], capsules[link])
        _add_visuals(spec, bodies[link], robot, link)

    for i, joint_name in enumerate(ARM_JOINT_NAMES):
        effort = robot.joints[joint_name].effort
        if effort is None:
            raise PandaError(f"{joint_name} has no URDF effort limit")
        act = spec.add_actuator(name=joint_name, target=joint_name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=float(SERVO_KP[i]), kv=float(SERVO_KV[i]))
        act.ctrlrange = [PANDA_LIMITS.q_min_rad[i], PANDA_LIMITS.q_max_rad[i]]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-effort, effort]
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE

    spec.add_key(name="home", qpos=HOME_Q_RAD, ctrl=HOME_Q_RAD)
    return spec


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R, dtype=float).ravel())
    return quat


def set_cell_options(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """Set the options the servo gains were tuned for: ``TIMESTEP_S``, ``implicitfast``. Returns ``spec``."""
    spec.option.timestep = TIMESTEP_S
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    return spec


def mujoco_model() -> mujoco.MjModel:
    """The compiled standalone :func:`panda_spec` with :func:`set_cell_options` (no floor, no scene)."""
    try:
        return set_cell_options(panda_spec()).compile()
    except ValueError as e:
        raise PandaError(f"MuJoCo rejected the Panda spec: {e}") from e
