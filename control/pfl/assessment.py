"""The assessor's PFL judgement on the simulator's true state: the permissible contact speed of a
robot point against a mannequin geom, as ISO/TS 15066 Annex A gives it (`control.pfl.regions`).

The robot's effective mass comes from MuJoCo's own mass matrix of the simulated arm (fingers
included), m_R = 1 / (n^T J M^-1 J^T n); a body part counts as clamped when its mannequin geom
is within `PflParameters.clamp_margin_m` of a fixed scene geom (table, furniture, glass, floor),
measured with `mj_geomDistance`. Speeds [m/s], masses [kg], world frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from control.pfl.regions import PermissibleSpeeds, PflParameters

__all__ = ["ContactJudgement", "PflAssessor", "SSM_ONLY_MOVING_MPS"]

# A body part no contact is permitted with may not be approached at all: faster than this along
# the separation direction counts (the floor of servo tracking noise, as MOVING_TOWARD_MPS).
SSM_ONLY_MOVING_MPS = 0.005


@dataclass(frozen=True)
class ContactJudgement:
    """The permissible speed [m/s] of one robot point against one body part, the region set it
    was taken from (`CAPSULE_REGIONS` key), whether the part was clamped, m_R [kg]."""

    permissible_speed_mps: float
    body_part: str
    clamped: bool
    robot_mass_kg: float


class PflAssessor:
    """Permissible speeds on a cell's MjData (see the module docstring)."""

    def __init__(self, cell, params: PflParameters | None = None) -> None:
        self.params = params or PflParameters()
        self._speeds = PermissibleSpeeds(self.params)
        self._model = cell.model
        self._part = {int(g): cell.geom_owner[int(g)].part for g in cell.human_geom_ids}
        self._scene = np.array(sorted(cell.scene_geom_ids), dtype=int)
        self._jacp = np.zeros((3, cell.model.nv))
        self._x = np.zeros((1, cell.model.nv))
        self._mass_stamp: float | None = None

    def contact_permitted(self, human_geom: int) -> bool:
        return bool(self._speeds.contact_permitted[self._speeds.index[self._part[human_geom]]])

    def clamped(self, data: mujoco.MjData, human_geom: int) -> bool:
        margin = self.params.clamp_margin_m
        for g in self._scene:
            if mujoco.mj_geomDistance(self._model, data, human_geom, int(g), margin, None) < margin:
                return True
        return False

    def robot_mass_kg(
        self, data: mujoco.MjData, body: int, point_world_m: np.ndarray, normal: np.ndarray
    ) -> float:
        """m_R [kg] of the point of robot body `body` at `point_world_m` (3,) along unit `normal` (3,)."""
        if self._mass_stamp != data.time:  # the mass matrix of this state, factorised once
            mujoco.mj_crb(self._model, data)
            mujoco.mj_factorM(self._model, data)
            self._mass_stamp = data.time
        mujoco.mj_jac(self._model, data, self._jacp, None, point_world_m, body)
        u = (self._jacp.T @ normal)[None, :]  # (1, nv)
        mujoco.mj_solveM(self._model, data, self._x, u)
        return 1.0 / max(float(u[0] @ self._x[0]), 1e-9)

    def judge(
        self, data: mujoco.MjData, body: int, point_world_m: np.ndarray, normal: np.ndarray, human_geom: int
    ) -> ContactJudgement:
        """The permissible speed of robot body `body`'s point at `point_world_m` moving along unit
        `normal` (robot toward person) into mannequin geom `human_geom`."""
        part = self._part[human_geom]
        m_r = self.robot_mass_kg(data, body, np.asarray(point_world_m, float), np.asarray(normal, float))
        clamped = self.clamped(data, human_geom)
        index = np.array([self._speeds.index[part]])
        speed = float(self._speeds.speed_mps(index, np.array([m_r]), np.array([clamped]))[0])
        return ContactJudgement(speed, part, clamped, m_r)
