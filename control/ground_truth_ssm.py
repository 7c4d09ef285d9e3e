"""The assessor's view of separation: exact robot-human distances from the simulator and the
ISO/TS 15066 check against them, independent of what the controller was told.

For every robot collision geom the closest human geom is found with MuJoCo's own geometry
(`mj_geomDistance`), after a bounding-sphere lower bound has ruled out the pairs that cannot
be closest. The separation check uses the witness points: the robot's speed toward the human
at its witness point, its braking trajectory from the commanded state (Ruckig, within the
datasheet limits), and ISO 13855's human approach speed (the true human speed is not used, so
the check is the standard's, not an optimistic one).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from control.braking import brake_profile
from control.ssm import SsmParameters, SsmTerms, protective_separation

__all__ = ["MOVING_TOWARD_MPS", "GroundTruthSeparation", "SeparationSample"]

# The robot counts as moving toward a person above this speed of its witness point along the
# separation direction [m/s]: the floor of servo tracking noise (about 1 mrad of joint error at
# 1.2 kHz gives point speeds of a few mm/s at rest), so a robot holding still is not "moving".
MOVING_TOWARD_MPS = 0.005

_DIST_MAX_M = 10.0  # mj_geomDistance search radius; the cell is smaller than this


@dataclass(frozen=True)
class SeparationSample:
    """Separation at one instant. Distances [m], speeds [m/s], positions in the world frame.

    `min_distance_m` is over all robot-human geom pairs; the SSM fields describe the pair with
    the smallest margin d - S_p (among the violating pairs when there are any); `violation` is
    True when any pair has d < S_p while the robot moves toward the human there (faster than
    `MOVING_TOWARD_MPS`).
    """

    stamp_s: float
    min_distance_m: float
    robot_geom: str | None
    human_geom: str | None
    robot_speed_toward_mps: float
    ssm_terms: SsmTerms | None
    ssm_margin_m: float
    violation: bool

    def to_dict(self) -> dict:
        terms = (
            None
            if self.ssm_terms is None
            else {
                "S_h": self.ssm_terms.S_h,
                "S_r": self.ssm_terms.S_r,
                "S_s": self.ssm_terms.S_s,
                "C": self.ssm_terms.C,
                "Z_d": self.ssm_terms.Z_d,
                "Z_r": self.ssm_terms.Z_r,
                "S_p": self.ssm_terms.S_p,
            }
        )
        finite = np.isfinite(self.min_distance_m)
        return {
            "stamp_s": self.stamp_s,
            "min_distance_m": self.min_distance_m if finite else _DIST_MAX_M,
            "robot_geom": self.robot_geom,
            "human_geom": self.human_geom,
            "robot_speed_toward_mps": self.robot_speed_toward_mps,
            "ssm_terms_m": terms,
            "ssm_margin_m": self.ssm_margin_m if np.isfinite(self.ssm_margin_m) else _DIST_MAX_M,
            "ssm_violation": self.violation,
        }


class GroundTruthSeparation:
    """Evaluates `SeparationSample`s on a cell's MjData.

    `reaction_time_s` is the loop's total reaction time T_r [s]; `max_acceleration_radps2` and
    `max_jerk_radps3` (7,) bound the braking trajectory.
    """

    def __init__(
        self,
        cell,
        *,
        reaction_time_s: float,
        max_acceleration_radps2: np.ndarray,
        max_jerk_radps3: np.ndarray,
        params: SsmParameters | None = None,
    ) -> None:
        m = cell.model
        self._model = m
        # collision geometry only: the robot's visual meshes neither collide nor count
        self._robot = np.array(
            sorted(g for g in cell.robot_geom_ids if m.geom_contype[g] or m.geom_conaffinity[g]), dtype=int
        )
        self._human = np.array(
            sorted(g for g in cell.human_geom_ids if m.geom_contype[g] or m.geom_conaffinity[g]), dtype=int
        )
        self._names = {
            int(g): mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(g)) or f"geom{g}"
            for g in np.concatenate([self._robot, self._human])
        }
        self._rbound_robot = m.geom_rbound[self._robot]
        self._rbound_human = m.geom_rbound[self._human]
        self._robot_body = m.geom_bodyid[self._robot]
        self._dof_adr = np.asarray(cell.robot_dof_adr)
        self._reaction_time_s = reaction_time_s
        self._max_acc = np.asarray(max_acceleration_radps2, float)
        self._max_jerk = np.asarray(max_jerk_radps3, float)
        self._params = params or SsmParameters()
        self._fromto = np.zeros(6)
        self._best_fromto = np.zeros((self._robot.size, 6))
        self._jacp = np.zeros((3, m.nv))
        self._jac = np.zeros((self._robot.size, 3, self._dof_adr.size))  # (R, 3, 7)

    def _closest(self, d: mujoco.MjData, i: int, order: list[int], lower: list[float]) -> tuple[float, int]:
        """Closest human geom to robot geom `i`, visiting candidates by increasing lower bound;
        leaves the witness segment of the best pair in `self._best_fromto[i]`."""
        best, best_j = np.inf, -1
        robot_geom, model, fromto = int(self._robot[i]), self._model, self._fromto
        for j in order:
            if lower[j] >= best:
                break
            dist = mujoco.mj_geomDistance(model, d, robot_geom, int(self._human[j]), _DIST_MAX_M, fromto)
            if dist < best:
                best, best_j = dist, j
                self._best_fromto[i] = fromto
        return best, best_j

    def sample(
        self, d: mujoco.MjData, stamp_s: float, q_cmd: np.ndarray, qd_cmd: np.ndarray, qdd_cmd: np.ndarray
    ) -> SeparationSample:
        """Separation at the current MjData state (kinematics up to date); (q, qd, qdd)_cmd (7,)
        is the commanded state the robot would brake from."""
        if self._human.size == 0:
            return SeparationSample(stamp_s, np.inf, None, None, 0.0, None, np.inf, False)
        centers_r = d.geom_xpos[self._robot]  # (R, 3)
        centers_h = d.geom_xpos[self._human]  # (H, 3)
        lower = (
            np.linalg.norm(centers_r[:, None, :] - centers_h[None, :, :], axis=2)
            - self._rbound_robot[:, None]
            - self._rbound_human[None, :]
        )  # (R, H)
        orders, lowers = np.argsort(lower, axis=1).tolist(), lower.tolist()
        n_robot = self._robot.size
        dist = np.empty(n_robot)
        human_index = np.empty(n_robot, dtype=int)
        for i in range(n_robot):
            dist[i], human_index[i] = self._closest(d, i, orders[i], lowers[i])
        p_robot, p_human = self._best_fromto[:, :3], self._best_fromto[:, 3:]
        gap = p_human - p_robot  # (R, 3)
        norm = np.linalg.norm(gap, axis=1)
        fallback = centers_h[human_index] - centers_r  # witness points coincide: use the centres
        direction = np.where((norm > 1e-9)[:, None], gap, fallback)
        direction /= np.maximum(np.linalg.norm(direction, axis=1), 1e-9)[:, None]
        direction *= np.where(dist >= 0.0, 1.0, -1.0)[:, None]  # penetrating: the witness points swap
        for i in range(n_robot):
            mujoco.mj_jac(self._model, d, self._jacp, None, p_robot[i], int(self._robot_body[i]))
            self._jac[i] = self._jacp[:, self._dof_adr]
        brake = brake_profile(
            q_cmd, qd_cmd, qdd_cmd, max_acceleration_radps2=self._max_acc, max_jerk_radps3=self._max_jerk
        )
        qd = d.qvel[self._dof_adr]
        v_toward = np.einsum("rk,rkj,j->r", direction, self._jac, qd)  # (R,) [m/s]
        stopping = np.maximum(np.einsum("rk,rkj,j->r", direction, self._jac, brake.q_stop_rad - q_cmd), 0.0)
        terms = protective_separation(
            distance_m=np.maximum(dist, 0.0),
            robot_speed_toward_mps=v_toward,
            stopping_distance_m=stopping,
            stopping_time_s=brake.duration_s,
            reaction_time_s=self._reaction_time_s,
            params=self._params,
        )
        margin = dist - terms.S_p  # (R,)
        violating = (margin < 0.0) & (v_toward > MOVING_TOWARD_MPS)
        violation = bool(np.any(violating))
        worst = int(np.argmin(np.where(violating, margin, np.inf))) if violation else int(np.argmin(margin))
        return SeparationSample(
            stamp_s,
            float(dist.min()),
            self._names[int(self._robot[worst])],
            self._names[int(self._human[human_index[worst]])],
            float(v_toward[worst]),
            terms.pick(worst),
            float(margin[worst]),
            violation,
        )
