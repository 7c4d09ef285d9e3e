"""Damped least-squares inverse kinematics of the Panda TCP on Pinocchio (offline use only).

Used to turn the task's Cartesian waypoints into joint targets before the run starts; the
30 Hz loop never calls it. Converges in SE(3) (pose of `panda_hand_tcp` in the world frame)
and keeps every iterate inside the datasheet position limits.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planner.errors import IkNotConverged
from robots.panda import PANDA_LIMITS, pinocchio_model

__all__ = ["solve_tcp_ik"]

TCP_FRAME = "panda_hand_tcp"


def solve_tcp_ik(
    T_world_tcp: pin.SE3,
    q_seed_rad: np.ndarray,
    *,
    model: pin.Model | None = None,
    position_tol_m: float = 1e-5,
    rotation_tol_rad: float = 1e-4,
    max_iterations: int = 1000,
    damping: float = 1e-4,
    max_position_step_m: float = 0.05,
    max_rotation_step_rad: float = 0.2,
    limit_margin_rad: float = 0.05,
) -> np.ndarray:
    """Joint positions [rad] (7,) that put the TCP at `T_world_tcp`, starting from `q_seed_rad`.

    Each iteration asks for at most `max_position_step_m` / `max_rotation_step_rad` of the
    remaining error (so far targets do not make the linearisation overshoot), solved by damped
    least squares. The iterate is clipped `limit_margin_rad` inside the position limits, so the
    result leaves room for the controller. Raises `IkNotConverged` when the tolerance is not met.
    """
    model = pinocchio_model() if model is None else model
    data = model.createData()
    frame_id = model.getFrameId(TCP_FRAME)
    lower = PANDA_LIMITS.q_min_rad + limit_margin_rad
    upper = PANDA_LIMITS.q_max_rad - limit_margin_rad
    q = np.clip(np.asarray(q_seed_rad, dtype=np.float64), lower, upper)
    error = np.full(6, np.inf)
    for _ in range(max_iterations):
        pin.framesForwardKinematics(model, data, q)
        T_tcp_target = data.oMf[frame_id].actInv(T_world_tcp)
        error = pin.log6(T_tcp_target).vector  # (6,) in the TCP frame: [v (m), w (rad)]
        if np.linalg.norm(error[:3]) < position_tol_m and np.linalg.norm(error[3:]) < rotation_tol_rad:
            return q
        J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL)  # (6, 7)
        J = pin.Jlog6(T_tcp_target.inverse()) @ J
        request = error.copy()
        request[:3] *= min(1.0, max_position_step_m / max(np.linalg.norm(error[:3]), 1e-12))
        request[3:] *= min(1.0, max_rotation_step_rad / max(np.linalg.norm(error[3:]), 1e-12))
        step = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), request)
        q = np.clip(pin.integrate(model, q, step), lower, upper)
    raise IkNotConverged(
        T_world_tcp.translation, float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))
    )
