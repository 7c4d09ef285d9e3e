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
from control.pfl.assessment import SSM_ONLY_MOVING_MPS, PflAssessor
from control.pfl.regions import PflParameters
from control.ssm import SsmParameters, SsmTerms, protective_separation

__all__ = ["MOVING_TOWARD_MPS", "UNPERMITTED_CONTACT_MPS", "GroundTruthSeparation", "SeparationSample"]

# The robot counts as moving toward a person above this speed of its witness point along the
# separation direction [m/s]: the floor of servo tracking noise (about 1 mrad of joint error at
# 1.2 kHz gives point speeds of a few mm/s at rest), so a robot holding still is not "moving".
MOVING_TOWARD_MPS = 0.005

# A contact with a body part no contact is permitted with (the head) counts as unsafe above this
# robot speed toward it (the contact criterion the metrics used before PFL) [m/s].
UNPERMITTED_CONTACT_MPS = 0.1

_DIST_MAX_M = 10.0  # mj_geomDistance search radius; the cell is smaller than this


@dataclass(frozen=True)
class SeparationSample:
    """Separation at one instant. Distances [m], speeds [m/s], positions in the world frame.

    `min_distance_m` is over all robot-human geom pairs; the SSM fields describe the pair with
    the smallest margin d - S_p (among the violating pairs when there are any); `violation` is
    True when any pair has d < S_p while the robot moves toward the human there (faster than
    `MOVING_TOWARD_MPS`). `pfl_violation` is True when any pair has d < S_p while the robot
    moves toward that body part faster than its permissible contact speed (`control.pfl`;
    `SSM_ONLY_MOVING_MPS` for the head), checked for each robot geom's closest body part and its
    closest head.
    """

    stamp_s: float
    min_distance_m: float
    robot_geom: str | None
    human_geom: str | None
    robot_speed_toward_mps: float
    ssm_terms: SsmTerms | None
    ssm_margin_m: float
    violation: bool
    pfl_violation: bool = False
    pfl_body_part: str | None = None  # the body part of the PFL-violating pair
    pfl_permissible_mps: float | None = None  # that pair's permissible speed
    people_within_sp: tuple[str, ...] = ()  # every person with a body part within S_p of the robot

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
            "pfl_violation": self.pfl_violation,
            "pfl_body_part": self.pfl_body_part,
            "pfl_permissible_mps": self.pfl_permissible_mps,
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
        pfl_params: PflParameters | None = None,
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
        self._person = {int(g): cell.geom_owner[int(g)].name for g in self._human}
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
        self._pfl = PflAssessor(cell, pfl_params)
        self._all_human = np.arange(self._human.size)
        self._ssm_only = np.array(
            [j for j, g in enumerate(self._human) if not self._pfl.contact_permitted(int(g))], dtype=int
        )
        self._human_part = [cell.geom_owner[int(g)].part for g in self._human]

    def _closest(self, d: mujoco.MjData, i: int, subset: np.ndarray, order: list[int], lower: list[float]):
        """Closest geom of `subset` (indices into the human geoms) to robot geom `i`, visiting
        candidates by increasing lower bound; returns (distance, human index) and leaves the
        witness segment of the best pair in `self._best_fromto[i]`."""
        best, best_j = np.inf, -1
        robot_geom, model, fromto = int(self._robot[i]), self._model, self._fromto
        for j in order:
            if lower[j] >= best:
                break
            dist = mujoco.mj_geomDistance(
                model, d, robot_geom, int(self._human[subset[j]]), _DIST_MAX_M, fromto
            )
            if dist < best:
                best, best_j = dist, int(subset[j])
                self._best_fromto[i] = fromto
        return best, best_j

    def _nearest(self, d: mujoco.MjData, subset: np.ndarray):
        """For every robot geom, the closest human geom of `subset`: distances (R,), human indices
        (R,), robot witness points (R, 3), unit directions robot -> human (R, 3)."""
        centers_r = d.geom_xpos[self._robot]  # (R, 3)
        centers_h = d.geom_xpos[self._human[subset]]  # (S, 3)
        lower = (
            np.linalg.norm(centers_r[:, None, :] - centers_h[None, :, :], axis=2)
            - self._rbound_robot[:, None]
            - self._rbound_human[subset][None, :]
        )  # (R, S)
        orders, lowers = np.argsort(lower, axis=1).tolist(), lower.tolist()
        n_robot = self._robot.size
        dist = np.empty(n_robot)
        human_index = np.empty(n_robot, dtype=int)
        for i in range(n_robot):
            dist[i], human_index[i] = self._closest(d, i, subset, orders[i], lowers[i])
        p_robot, p_human = self._best_fromto[:, :3].copy(), self._best_fromto[:, 3:]
        gap = p_human - p_robot  # (R, 3)
        norm = np.linalg.norm(gap, axis=1)
        fallback = d.geom_xpos[self._human[human_index]] - centers_r  # witness points coincide: the centres
        direction = np.where((norm > 1e-9)[:, None], gap, fallback)
        direction /= np.maximum(np.linalg.norm(direction, axis=1), 1e-9)[:, None]
        direction *= np.where(dist >= 0.0, 1.0, -1.0)[:, None]  # penetrating: the witness points swap
        return dist, human_index, p_robot, direction

    def _margins(self, d, dist, p_robot, direction, qd, q_cmd, brake):
        """Speed toward the human (R,) [m/s] at the witness points and the SSM terms of each pair."""
        for i in range(self._robot.size):
            mujoco.mj_jac(self._model, d, self._jacp, None, p_robot[i], int(self._robot_body[i]))
            self._jac[i] = self._jacp[:, self._dof_adr]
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
        return v_toward, terms

    def _pfl_excess(self, d, within, human_index, p_robot, direction, v_toward):
        """For the pairs `within` (R,) S_p: (speed toward - permissible speed) (R,) [m/s] (-inf
        elsewhere) and each pair's permissible speed (R,) (nan elsewhere)."""
        excess = np.full(len(within), -np.inf)
        permissible = np.full(len(within), np.nan)
        for i in np.flatnonzero(within & (v_toward > SSM_ONLY_MOVING_MPS)):
            geom = int(self._human[human_index[i]])
            if self._pfl.contact_permitted(geom):
                permissible[i] = self._pfl.judge(
                    d, int(self._robot_body[i]), p_robot[i], direction[i], geom
                ).permissible_speed_mps
            else:
                permissible[i] = SSM_ONLY_MOVING_MPS
            excess[i] = v_toward[i] - max(permissible[i], SSM_ONLY_MOVING_MPS)
        return excess, permissible

    def judge_contact(self, d: mujoco.MjData, event) -> dict:
        """The PFL verdict on a `robots.cell.ContactEvent`: its speed toward the person at onset
        against the touched body part's permissible speed (`UNPERMITTED_CONTACT_MPS` where no
        contact is permitted), with m_R and clamping on `d` (the state at the end of the tick the
        contact began in, at most one control period after onset)."""
        normal = event.normal_world if event.normal_world is not None else np.zeros(3)
        body = int(self._model.geom_bodyid[event.robot_geom])
        judgement = self._pfl.judge(d, body, event.position_world_m, normal, event.human_geom)
        permitted = self._pfl.contact_permitted(event.human_geom)
        permissible = judgement.permissible_speed_mps if permitted else UNPERMITTED_CONTACT_MPS
        return {
            "robot_speed_toward_mps": event.robot_speed_toward_mps,
            "permissible_speed_mps": permissible,
            "contact_permitted": permitted,
            "clamped": judgement.clamped,
            "robot_mass_kg": judgement.robot_mass_kg,
            "unsafe": bool(event.robot_speed_toward_mps > permissible),
            "robot_at_rest": bool(event.robot_speed_mps <= MOVING_TOWARD_MPS),
        }

    def sample(
        self, d: mujoco.MjData, stamp_s: float, q_cmd: np.ndarray, qd_cmd: np.ndarray, qdd_cmd: np.ndarray
    ) -> SeparationSample:
        """Separation at the current MjData state (kinematics up to date); (q, qd, qdd)_cmd (7,)
        is the commanded state the robot would brake from."""
        if self._human.size == 0:
            return SeparationSample(stamp_s, np.inf, None, None, 0.0, None, np.inf, False)
        dist, human_index, p_robot, direction = self._nearest(d, self._all_human)
        brake = brake_profile(
            q_cmd, qd_cmd, qdd_cmd, max_acceleration_radps2=self._max_acc, max_jerk_radps3=self._max_jerk
        )
        qd = d.qvel[self._dof_adr]
        v_toward, terms = self._margins(d, dist, p_robot, direction, qd, q_cmd, brake)
        margin = dist - terms.S_p  # (R,)
        violating = (margin < 0.0) & (v_toward > MOVING_TOWARD_MPS)
        violation = bool(np.any(violating))
        worst = int(np.argmin(np.where(violating, margin, np.inf))) if violation else int(np.argmin(margin))
        # PFL: every closest pair within S_p, and every robot geom's closest head within S_p
        excess, permissible = self._pfl_excess(d, margin < 0.0, human_index, p_robot, direction, v_toward)
        parts = human_index
        if self._ssm_only.size:
            dist_h, index_h, p_h, dir_h = self._nearest(d, self._ssm_only)
            v_h, terms_h = self._margins(d, dist_h, p_h, dir_h, qd, q_cmd, brake)
            excess_h, permissible_h = self._pfl_excess(d, dist_h < terms_h.S_p, index_h, p_h, dir_h, v_h)
            head_worse = excess_h > excess
            excess = np.where(head_worse, excess_h, excess)
            permissible = np.where(head_worse, permissible_h, permissible)
            parts = np.where(head_worse, index_h, human_index)
        pfl_worst = int(np.argmax(excess))
        pfl_violation = bool(excess[pfl_worst] > 0.0)
        within = sorted({self._person[int(self._human[h])] for h in human_index[margin < 0.0]})
        return SeparationSample(
            stamp_s,
            float(dist.min()),
            self._names[int(self._robot[worst])],
            self._names[int(self._human[human_index[worst]])],
            float(v_toward[worst]),
            terms.pick(worst),
            float(margin[worst]),
            violation,
            pfl_violation,
            self._human_part[int(parts[pfl_worst])] if pfl_violation else None,
            float(permissible[pfl_worst]) if pfl_violation else None,
            tuple(within),
        )
