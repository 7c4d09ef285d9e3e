"""Franka Panda joint-space limits (Franka datasheet) and the ready pose.

Source of every number: Franka Control Interface documentation, "Robot and interface
specifications", section "Limits for Panda", joint space table
(https://frankaemika.github.io/docs/control_parameters.html#limits-for-panda).
The position limits equal those in example-robot-data's ``panda.urdf``; a test checks it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.panda.errors import InvalidJointVector

__all__ = ["HOME_Q_RAD", "PANDA_LIMITS", "PandaLimits", "as_joint_vector", "within_position_limits"]

N_ARM_JOINTS = 7


def as_joint_vector(q: np.ndarray, name: str = "q") -> np.ndarray:
    """``q`` as a finite float array of shape (7,), or :class:`InvalidJointVector`."""
    arr = np.asarray(q, dtype=float)
    if arr.shape != (N_ARM_JOINTS,) or not np.all(np.isfinite(arr)):
        raise InvalidJointVector(name, arr.shape, (N_ARM_JOINTS,))
    return arr


def _frozen(values: tuple[float, ...]) -> np.ndarray:
    arr = np.array(values, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class PandaLimits:
    """Joint-space limits of the 7 arm joints, panda_joint1..7 order. Every array is (7,), read-only.

    Build one with :meth:`checked` (the constructor stores what it is given).

    Attributes:
        q_min_rad, q_max_rad: position limits [rad].
        qd_max_radps: velocity limit magnitude [rad/s].
        qdd_max_radps2: acceleration limit magnitude [rad/s^2].
        qddd_max_radps3: jerk limit magnitude [rad/s^3].
    """

    q_min_rad: np.ndarray
    q_max_rad: np.ndarray
    qd_max_radps: np.ndarray
    qdd_max_radps2: np.ndarray
    qddd_max_radps3: np.ndarray

    @classmethod
    def checked(
        cls,
        q_min_rad: np.ndarray,
        q_max_rad: np.ndarray,
        qd_max_radps: np.ndarray,
        qdd_max_radps2: np.ndarray,
        qddd_max_radps3: np.ndarray,
    ) -> PandaLimits:
        """Limits from datasheet values: each a finite (7,) vector, stored as a read-only copy, with
        ``q_min_rad < q_max_rad`` and positive magnitudes.

        Raises:
            InvalidJointVector: a vector has the wrong shape, a non-finite entry or breaks a rule.
        """
        given = {
            "q_min_rad": q_min_rad,
            "q_max_rad": q_max_rad,
            "qd_max_radps": qd_max_radps,
            "qdd_max_radps2": qdd_max_radps2,
            "qddd_max_radps3": qddd_max_radps3,
        }
        arrays = {}
        for name, value in given.items():
            arr = as_joint_vector(value, name).copy()
            arr.setflags(write=False)
            arrays[name] = arr
        if np.any(arrays["q_min_rad"] >= arrays["q_max_rad"]):
            raise InvalidJointVector("q_min_rad < q_max_rad", arrays["q_min_rad"].shape, (N_ARM_JOINTS,))
        for name in ("qd_max_radps", "qdd_max_radps2", "qddd_max_radps3"):
            if np.any(arrays[name] <= 0.0):
                raise InvalidJointVector(f"{name} > 0", arrays[name].shape, (N_ARM_JOINTS,))
        return cls(**arrays)

    @property
    def q_mid_rad(self) -> np.ndarray:
        """Centre of the position range [rad] (7,)."""
        return 0.5 * (self.q_min_rad + self.q_max_rad)


PANDA_LIMITS = PandaLimits.checked(
    # Franka datasheet, joint space, q_max / q_min [rad].
    q_min_rad=_frozen((-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)),
    q_max_rad=_frozen((2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)),
    # Franka datasheet, joint space, dq_max [rad/s].
    qd_max_radps=_frozen((2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100)),
    # Franka datasheet, joint space, ddq_max [rad/s^2].
    qdd_max_radps2=_frozen((15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)),
    # Franka datasheet, joint space, dddq_max [rad/s^3].
    qddd_max_radps3=_frozen((7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0)),
)

# The "ready" pose of franka_ros / example-robot-data's SRDF (group_state "default") [rad] (7,).
HOME_Q_RAD = _frozen((0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4))


def within_position_limits(q: np.ndarray, limits: PandaLimits = PANDA_LIMITS, tol_rad: float = 0.0) -> bool:
    """Whether every joint of ``q`` [rad] (7,) lies in ``[q_min - tol, q_max + tol]``.

    Raises:
        InvalidJointVector: ``q`` is not a finite (7,) vector.
    """
    arr = as_joint_vector(q)
    return bool(np.all(arr >= limits.q_min_rad - tol_rad) and np.all(arr <= limits.q_max_rad + tol_rad))
