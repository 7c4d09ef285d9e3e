"""The robot's effective mass at a contact point along the contact normal (ISO/TS 15066 A.3.2):

    m_R = 1 / (n^T J M(q)^-1 J^T n)

with M the joint-space mass matrix (Pinocchio's CRBA on the Panda model, plus the motors'
reflected rotor inertia on the diagonal, `robots.panda.ARMATURE_KGM2`, as the simulated arm has
it: leaving it out would understate m_R and so overstate the permissible speed) and J (3, 7) the
translational Jacobian of the robot point, world frame. Masses [kg].
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from robots.panda.mujoco_model import ARMATURE_KGM2

__all__ = ["effective_mass_kg", "inverse_mass_matrix"]


def inverse_mass_matrix(
    model: pin.Model, data: pin.Data, q_rad: np.ndarray, armature_kgm2: float = ARMATURE_KGM2
) -> np.ndarray:
    """M(q)^-1 (7, 7) [1/(kg m^2)] from Pinocchio's composite rigid body algorithm, with
    `armature_kgm2` added to each joint's diagonal entry."""
    M = pin.crba(model, data, q_rad)
    M = np.triu(M) + np.triu(M, 1).T  # CRBA fills the upper triangle
    return np.linalg.inv(M + armature_kgm2 * np.eye(len(q_rad)))


def effective_mass_kg(M_inv: np.ndarray, J_point: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """m_R [kg] (K,) of K robot points with Jacobians `J_point` (K, 3, 7) along unit normals (K, 3)."""
    u = np.einsum("ki,kij->kj", normal, J_point)  # (K, 7) = J^T n
    inverse = np.einsum("kj,jl,kl->k", u, M_inv, u)
    return 1.0 / np.maximum(inverse, 1e-9)
