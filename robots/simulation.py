"""MuJoCo side of the closed loop: the simulated Panda behind `RobotInterface`, and the
physics stepping of the whole cell between two control ticks.

Between ticks the physics runs at the cell's timestep (1.2 kHz by default). Each physics step
the robot's position servos get the cubic Hermite interpolation of the last two setpoints
(what the Franka's 1 kHz interface does with a 30 Hz command stream), every mannequin is
posed from its precomputed trajectory (kinematic: the robot cannot push it), and the contact
monitor scans the new contacts.

Collision reflex: when a person starts touching the arm, the arm stops where it is and holds
(the Franka's reflex on an external force: `RobotState.collision_reflex`), executing no setpoint,
until the contact has ended and `REFLEX_RECOVERY_S` has passed. A kinematic mannequin cannot be
pushed back, so while its contact lasts it passes through the stopped arm (its collisions with
the robot are off) instead of dragging the arm along at walking speed; the contact monitor still
follows the pairs that touched, and records no new ones for that person until the contact ends.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
import numpy as np

from robots.interface import JointSetpoint, RobotState, hermite_interpolate
from robots.panda import servo_command

__all__ = ["REFLEX_RECOVERY_S", "CellSimulator", "KeypointTrack", "MujocoRobot"]

# After a contact has ended, the collision reflex clears this much later [s] (the time an
# automatic error recovery of the Franka takes is of this order; our assumption).
REFLEX_RECOVERY_S = 0.5

# times (N,) [s] -> true COCO keypoints (N, 17, 3) [m] in the world frame, of one person
KeypointTrack = Callable[[np.ndarray], np.ndarray]


class MujocoRobot:
    """The Panda in the cell, driven through `RobotInterface`: reads joint state from MjData,
    takes setpoints and hands the physics loop one servo target per physics step."""

    def __init__(self, cell, data: mujoco.MjData) -> None:
        self._cell, self._data = cell, data
        self._qpos_adr = np.asarray(cell.robot_qpos_adr)
        self._dof_adr = np.asarray(cell.robot_dof_adr)
        self._actuators = np.asarray(cell.robot_actuator_ids)
        q = data.qpos[self._qpos_adr].copy()
        self._previous = self._pending = JointSetpoint(data.time, q, np.zeros(7), np.zeros(7))
        self._reflex_q: np.ndarray | None = None  # where the collision reflex stopped the arm
        data.ctrl[self._actuators] = q

    def read_state(self) -> RobotState:
        return RobotState(
            float(self._data.time),
            self._data.qpos[self._qpos_adr].copy(),
            self._data.qvel[self._dof_adr].copy(),
            self._reflex_q is not None,
        )

    @property
    def in_reflex(self) -> bool:
        return self._reflex_q is not None

    def trigger_reflex(self) -> None:
        """Stop the arm where it is now and hold it there (no-op while the reflex is active)."""
        if self._reflex_q is None:
            self._reflex_q = self._data.qpos[self._qpos_adr].copy()

    def clear_reflex(self) -> None:
        """Accept setpoints again, starting from the arm's position now (at rest)."""
        q = self._data.qpos[self._qpos_adr].copy()
        self._previous = self._pending = JointSetpoint(float(self._data.time), q, np.zeros(7), np.zeros(7))
        self._reflex_q = None

    def send(self, setpoint: JointSetpoint) -> None:
        if setpoint.stamp_s <= self._pending.stamp_s:
            raise ValueError(
                f"setpoint stamp {setpoint.stamp_s} s is not after the pending one {self._pending.stamp_s} s"
            )
        self._previous = JointSetpoint(
            float(self._data.time), self._pending.q_rad, self._pending.qd_radps, self._pending.qdd_radps2
        )
        self._pending = setpoint

    def servo_targets(self, times_s: np.ndarray) -> np.ndarray:
        """Servo `ctrl` rows (n, 7) at `times_s` (n,): the Hermite interpolation of the last two
        setpoints, with the servos' velocity feed-forward (`robots.panda.servo_command`); in the
        collision reflex, the position it stopped at."""
        start, end = self._previous, self._pending
        times_s = np.asarray(times_s, dtype=float)
        if self._reflex_q is not None:
            return servo_command(
                np.broadcast_to(self._reflex_q, (times_s.size, 7)), np.zeros((times_s.size, 7))
            )
        if end.stamp_s <= start.stamp_s:  # no new setpoint: hold the last one
            return servo_command(np.broadcast_to(end.q_rad, (times_s.size, 7)), np.zeros((times_s.size, 7)))
        q, qd = hermite_interpolate(start, end, np.minimum(times_s, end.stamp_s))
        late = times_s > end.stamp_s  # past the last setpoint (a late command): hold it at rest
        qd[late] = 0.0
        return servo_command(q, qd)

    @property
    def actuator_ids(self) -> np.ndarray:
        return self._actuators


class CellSimulator:
    """Steps the cell's physics from one control tick to the next.

    `human_motions` give each mannequin's keypoints (by human name) at any time. The motion is
    evaluated at `pose_rate_hz` (default 300 Hz), in blocks of about `block_s` seconds that start
    on a control tick (`steps_per_tick` physics steps per tick), and the mocap
    poses are interpolated to every physics step (positions linearly, orientations by normalised
    lerp) and laid out in MuJoCo's mocap order, so a physics step poses every mannequin with one
    array copy. The interpolation error is below a_max dt^2 / 8 = 0.07 mm for a body part
    accelerating at 50 m/s^2 (SaRA's hand bound) at 300 Hz.
    """

    def __init__(
        self,
        cell,
        data: mujoco.MjData,
        robot: MujocoRobot,
        human_motions: dict[str, KeypointTrack],
        contact_monitor,
        *,
        block_s: float = 1.0,
        pose_rate_hz: float = 300.0,
        steps_per_tick: int = 1,
    ) -> None:
        self.cell, self.data, self.robot = cell, data, robot
        self.model = cell.model
        self.dt_s = float(self.model.opt.timestep)
        decimation = 1.0 / (pose_rate_hz * self.dt_s)
        if decimation < 1.0 - 1e-9 or abs(decimation - round(decimation)) > 1e-6:
            raise ValueError(f"pose_rate_hz {pose_rate_hz} must divide the physics rate {1.0 / self.dt_s} Hz")
        self._decimation = int(round(decimation))
        self._motions = human_motions
        self._bindings = [cell.mannequins[name] for name in human_motions]
        self._contacts = contact_monitor
        # blocks start on a pose-rate sample and on a control tick, so `pose_humans()` at a tick
        # does all of a block's motion evaluation
        unit = math.lcm(self._decimation, int(steps_per_tick))
        self._block_steps = unit * max(1, int(round(block_s / self.dt_s / unit)))
        self._block_start = -1
        self._keypoints: list[np.ndarray] = []  # per human, (n_coarse + 1, 17, 3) at the pose rate
        self._mocap_pos = np.array(data.mocap_pos)[None]  # (n, nmocap, 3) at the physics rate
        self._mocap_quat = np.array(data.mocap_quat)[None]  # (n, nmocap, 4)
        actuators = np.asarray(robot.actuator_ids)
        contiguous = np.array_equal(actuators, np.arange(actuators[0], actuators[0] + actuators.size))
        self._ctrl = slice(int(actuators[0]), int(actuators[-1]) + 1) if contiguous else actuators
        self.steps = 0
        self._ghosts: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}  # collisions off
        self._reflex_clear_step: int | None = None

    def _compute_block(self, start: int) -> None:
        n_coarse = self._block_steps // self._decimation
        coarse_t = (start + self._decimation * np.arange(n_coarse + 1)) * self.dt_s  # includes the block end
        pos = np.broadcast_to(
            np.asarray(self.data.mocap_pos), (n_coarse + 1, *self.data.mocap_pos.shape)
        ).copy()
        quat = np.broadcast_to(
            np.asarray(self.data.mocap_quat), (n_coarse + 1, *self.data.mocap_quat.shape)
        ).copy()
        self._keypoints = []
        for binding, motion in zip(self._bindings, self._motions.values(), strict=True):
            keypoints = motion(coarse_t)  # (n_coarse + 1, 17, 3)
            pos[:, binding.mocap_ids], quat[:, binding.mocap_ids] = binding.part_poses(keypoints)
            self._keypoints.append(keypoints)
        # interpolate to the physics steps of the block
        k = np.arange(self._block_steps)
        lo, w = k // self._decimation, ((k % self._decimation) / self._decimation)[:, None, None]
        q0, q1 = quat[lo], quat[lo + 1]
        q1 = np.where((np.sum(q0 * q1, axis=-1) < 0.0)[..., None], -q1, q1)  # same hemisphere
        q = (1.0 - w) * q0 + w * q1
        self._mocap_quat = q / np.linalg.norm(q, axis=-1, keepdims=True)
        self._mocap_pos = (1.0 - w) * pos[lo] + w * pos[lo + 1]
        self._block_start = start

    def _block_index(self, step: int) -> int:
        start = (step // self._block_steps) * self._block_steps
        if start != self._block_start:
            self._compute_block(start)
        return step - start

    def pose_humans(self) -> None:
        """Pose every mannequin for the current physics step (time `steps * dt_s`)."""
        i = self._block_index(self.steps)
        self.data.mocap_pos[:] = self._mocap_pos[i]
        self.data.mocap_quat[:] = self._mocap_quat[i]

    def human_keypoints(self) -> dict[str, np.ndarray]:
        """True keypoints (17, 3) [m, world] of each human at the current step's time (exact on
        the pose-rate grid, linearly interpolated between its samples otherwise)."""
        i = self._block_index(self.steps)
        lo, frac = divmod(i, self._decimation)
        w = frac / self._decimation
        return {
            name: kp[lo] if frac == 0 else (1.0 - w) * kp[lo] + w * kp[lo + 1]
            for name, kp in zip(self._motions, self._keypoints, strict=True)
        }

    def advance(self, n_steps: int) -> None:
        """Run `n_steps` physics steps: servo targets, human poses, `mj_step`, contact scan."""
        m, d = self.model, self.data
        times = (self.steps + 1 + np.arange(n_steps)) * self.dt_s
        targets = self.robot.servo_targets(times)  # (n, 7)
        ctrl, contacts = self._ctrl, self._contacts
        holding = self.robot.in_reflex
        for i in range(n_steps):
            d.ctrl[ctrl] = targets[i]
            j = self._block_index(self.steps)
            d.mocap_pos[:] = self._mocap_pos[j]
            d.mocap_quat[:] = self._mocap_quat[j]
            mujoco.mj_step(m, d)
            self.steps += 1
            if d.ncon or contacts.tracking:
                # contacts after mj_step describe the start of the step
                for event in contacts.update(d, (self.steps - 1) * self.dt_s):
                    self._reflex(event.human)
            if self.robot.in_reflex:
                self._recover()
            if self.robot.in_reflex != holding:  # the reflex began or cleared: new servo targets
                holding = self.robot.in_reflex
                targets[i + 1 :] = self.robot.servo_targets(times[i + 1 :])

    def _reflex(self, human: str) -> None:
        """A contact with `human` began: the arm's reflex, and that person's collisions off."""
        self.robot.trigger_reflex()
        self._reflex_clear_step = None
        if human not in self._ghosts and human in self.cell.mannequins:
            geoms = np.asarray(self.cell.mannequins[human].geom_ids)
            self._ghosts[human] = (
                geoms,
                self.model.geom_contype[geoms].copy(),
                self.model.geom_conaffinity[geoms].copy(),
            )
            self.model.geom_contype[geoms] = 0
            self.model.geom_conaffinity[geoms] = 0

    def _recover(self) -> None:
        """Clear the reflex `REFLEX_RECOVERY_S` after every contact has ended; collisions back on."""
        if self._contacts.in_contact:
            self._reflex_clear_step = None
            return
        if self._reflex_clear_step is None:
            self._reflex_clear_step = self.steps + int(round(REFLEX_RECOVERY_S / self.dt_s))
        if self.steps >= self._reflex_clear_step:
            for geoms, contype, conaffinity in self._ghosts.values():
                self.model.geom_contype[geoms] = contype
                self.model.geom_conaffinity[geoms] = conaffinity
            self._ghosts.clear()
            self.robot.clear_reflex()
            self._reflex_clear_step = None
