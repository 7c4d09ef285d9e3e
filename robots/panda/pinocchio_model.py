"""Pinocchio model of the Panda arm: the URDF with the finger joints locked.

The model has 7 configuration variables (panda_joint1..7, radians, nq = nv = 7); its world frame
is ``panda_link0``. The fingers are locked at ``FINGER_OPENING_M``; their links stay as frames, as
do ``panda_link8`` (flange) and ``panda_hand_tcp`` (between the fingertips).
"""

from __future__ import annotations

import functools

import pinocchio as pin

from robots.panda.description import (
    ARM_JOINT_NAMES,
    FINGER_JOINT_NAMES,
    FINGER_OPENING_M,
    HAND_TCP_FRAME,
    LINK8_FRAME,
    urdf_path,
)
from robots.panda.errors import PandaError

__all__ = ["pinocchio_model"]


@functools.cache
def _reduced_model() -> pin.Model:
    full = pin.buildModelFromUrdf(str(urdf_path()))
    q_ref = pin.neutral(full)
    lock_ids = []
    for name in FINGER_JOINT_NAMES:
        joint_id = full.getJointId(name)
        q_ref[full.joints[joint_id].idx_q] = FINGER_OPENING_M
        lock_ids.append(joint_id)
    model = pin.buildReducedModel(full, lock_ids, q_ref)
    names = tuple(model.names)[1:]
    if names != ARM_JOINT_NAMES:
        raise PandaError(f"reduced Pinocchio model has joints {names}, expected {ARM_JOINT_NAMES}")
    for frame in (LINK8_FRAME, HAND_TCP_FRAME):
        if not model.existFrame(frame):
            raise PandaError(f"frame {frame!r} missing from the Pinocchio model")
    return model


def pinocchio_model() -> pin.Model:
    """A fresh copy of the Panda arm model (7 revolute joints, fingers locked open).

    The URDF is parsed once; each call returns an independent copy that the caller may modify.
    Joint limits in the model are the URDF's (equal to ``PANDA_LIMITS`` positions).
    """
    return pin.Model(_reduced_model())
