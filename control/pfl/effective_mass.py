"""The robot's effective mass at a contact point along the contact normal (ISO/TS 15066 A.3.2):

    m_R = 1 / (n^T J M(q)^-1 J^T n)

with M the joint-space mass matrix (Pinocchio's CRBA on the Panda model, plus the motors'
reflected rotor inertia on the diagonal, `robots.panda.ARMATURE_KGM2`, as the simulated arm has
it: leaving it out would understate m_R and so overstate the permissible speed) and J (3, 7) the
translational Jacobian of the robot point, world frame. Masses [kg].
"""

from __future__ import annotations

import numba
import numpy as np
import pinocchio as pin

from robots.panda.mujoco_model import ARMATURE_KGM2

__all__ = ["effective_mass_kg", "inverse_mass_matrix"]


def inverse_mass_matrix(
    model: pin.Model, data: pin.Data, q_rad: np.ndarray, armature_kgm2: float = ARMATURE_KGM2
) -> np.ndarray:
    """M(q)^-1 (7, 7) [1/(kg m^2)] from Pinocchio's composite rigid body algorithm, with
    `armature_kgm2` added to each joint's diagonal entry."""
    return np.linalg.inv(_full_with_armature(pin.crba(model, data, q_rad), armature_kgm2))


@numba.njit(cache=True)
def _full_with_armature(M_upper: np.ndarray, armature_kgm2: float) -> np.ndarray:
    """The symmetric mass matrix from CRBA's upper triangle, `armature_kgm2` added on the diagonal."""
    n = M_upper.shape[0]
    M = np.empty((n, n))
    for i in range(n):
        M[i, i] = M_upper[i, i] + armature_kgm2
        for j in range(i + 1, n):
            M[i, j] = M_upper[i, j]
            M[j, i] = M_upper[i, j]
    return M


def effective_mass_kg(M_inv: np.ndarray, J_point: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """m_R [kg] (K,) of K robot points with Jacobians `J_point` (K, 3, 7) along unit normals (K, 3)."""
    return _effective_mass(
        np.ascontiguousarray(M_inv, dtype=np.float64),
        np.ascontiguousarray(J_point, dtype=np.float64),
        np.ascontiguousarray(normal, dtype=np.float64),
    )


@numba.njit(cache=True)
def _effective_mass(M_inv, J_point, normal):
    """`effective_mass_kg`: u = J^T n, then 1 / max(u^T M^-1 u, 1e-9), each sum accumulated in
    index order (the order, and so the bits, of numpy's einsum on these layouts)."""
    K, nv = J_point.shape[0], J_point.shape[2]
    out = np.empty(K)
    u = np.empty(nv)
    for k in range(K):
        for j in range(nv):
            acc = 0.0
            for i in range(3):
                acc += normal[k, i] * J_point[k, i, j]
            u[j] = acc
        inverse = 0.0
        for j in range(nv):
            for m in range(nv):
                inverse += u[j] * M_inv[j, m] * u[m]
        out[k] = 1.0 / max(inverse, 1e-9)
    return out
