"""The Franka Panda: description, datasheet limits, Pinocchio model, collision capsules, MuJoCo model.

Everything derives from one source, example-robot-data's ``panda.urdf`` (see ``description``).
"""

from robots.panda.capsules import LinkCapsule, fit_panda_capsules, panda_capsules
from robots.panda.description import (
    ARM_JOINT_NAMES,
    COLLISION_LINK_NAMES,
    FINGER_JOINT_NAMES,
    FINGER_LINK_NAMES,
    FINGER_OPENING_M,
    HAND_TCP_FRAME,
    LINK8_FRAME,
    ROBOT_LINK_NAMES,
    collision_mesh_dir,
    urdf_path,
)
from robots.panda.errors import DescriptionNotFound, InvalidCapsule, InvalidJointVector, PandaError
from robots.panda.limits import HOME_Q_RAD, PANDA_LIMITS, PandaLimits, within_position_limits
from robots.panda.mujoco_model import (
    SERVO_KP,
    SERVO_KV,
    TIMESTEP_S,
    mujoco_model,
    panda_spec,
    servo_command,
    set_cell_options,
)
from robots.panda.pinocchio_model import pinocchio_model

__all__ = [
    "ARM_JOINT_NAMES",
    "COLLISION_LINK_NAMES",
    "FINGER_JOINT_NAMES",
    "FINGER_LINK_NAMES",
    "FINGER_OPENING_M",
    "HAND_TCP_FRAME",
    "HOME_Q_RAD",
    "LINK8_FRAME",
    "PANDA_LIMITS",
    "ROBOT_LINK_NAMES",
    "SERVO_KP",
    "SERVO_KV",
    "TIMESTEP_S",
    "DescriptionNotFound",
    "InvalidCapsule",
    "InvalidJointVector",
    "LinkCapsule",
    "PandaError",
    "PandaLimits",
    "collision_mesh_dir",
    "fit_panda_capsules",
    "mujoco_model",
    "panda_capsules",
    "panda_spec",
    "pinocchio_model",
    "servo_command",
    "set_cell_options",
    "urdf_path",
    "within_position_limits",
]
