"""The QP velocity controller's problem: `QpInputs` (one tick's data) and `build_qp` (pure).

The variable is x = qd [rad/s] (7,), the joint velocity commanded for the next tick. The cost is

    0.5 ||J_task x - twist_task||^2_W  +  0.5 w_p ||x - k_p (q_posture - q)||^2  +  0.5 lam ||x||^2

with W = diag(task_weight), i.e. 0.5 x'Px + c'x with

    P = J_task' W J_task + (w_p + lam) I                       (7, 7), positive definite (lam > 0)
    c = -(J_task' W twist_task + w_p k_p (q_posture - q))      (7,)

subject to the joint limits (`control.qp.joint_limits`, box bounds lb <= x <= ub) and one
separation row per robot-human pair (`control.qp.separation`, G x <= h). `build_qp` only
assembles matrices; it never solves and never raises for a valid `QpInputs`.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields

import numpy as np
import qpsolvers

from control.qp.errors import InvalidQpInputs
from control.qp.joint_limits import joint_velocity_bounds
from control.qp.separation import separation_rows
from robots.panda.limits import PANDA_LIMITS

__all__ = ["N_JOINTS", "QpInputs", "build_qp", "qp_objective", "uniform_braking_velocity"]

N_JOINTS = 7
_UNIT_NORMAL_TOL = 1e-6

# Field name -> trailing shape; "K" is the number of robot-human pairs.
_ARRAY_SHAPES: dict[str, tuple] = {
    "q_rad": (N_JOINTS,),
    "qd_radps": (N_JOINTS,),
    "J_task": (6, N_JOINTS),
    "twist_task": (6,),
    "q_posture_rad": (N_JOINTS,),
    "task_weight": (6,),
    "q_min_rad": (N_JOINTS,),
    "q_max_rad": (N_JOINTS,),
    "qd_max_radps": (N_JOINTS,),
    "qdd_max_radps2": (N_JOINTS,),
    "normal_world": ("K", 3),
    "J_point": ("K", 3, N_JOINTS),
    "distance_m": ("K",),
    "human_speed_toward_mps": ("K",),
    "ssm_speed_limit_mps": ("K",),
}


def _panda(name: str):
    return field(default_factory=lambda: np.array(getattr(PANDA_LIMITS, name)))


@dataclass(frozen=True)
class QpInputs:
    """Everything one tick's QP needs. Arrays are copied to read-only float64 on construction.

    Robot state and task:
        q_rad (7,) [rad], qd_radps (7,) [rad/s]: current commanded joint state.
        dt_s [s]: control period (the QP's x holds for one period).
        J_task (6,7): TCP Jacobian, LOCAL_WORLD_ALIGNED (rows v [m/rad] then w [1]), world frame.
        twist_task (6,): desired TCP twist [m/s, m/s, m/s, rad/s, rad/s, rad/s], world frame.
        q_posture_rad (7,) [rad]: posture the null space is pulled toward.
        task_weight (6,) [1]: W = diag(task_weight), >= 0.
        posture_gain_per_s [1/s]: k_p, posture velocity k_p (q_posture - q).
        posture_weight [1]: w_p >= 0.  regularisation [1]: lam > 0, keeps P positive definite.
    Joint limits (default: Franka datasheet, `robots.panda.PANDA_LIMITS`):
        q_min_rad, q_max_rad, qd_max_radps, qdd_max_radps2 (7,); position_margin_rad [rad].
    Robot-human pairs, K >= 0 (see `control.qp.separation` for the constraint):
        normal_world (K,3) unit, from the robot witness point toward the human; J_point (K,3,7)
        [m/rad] linear Jacobian of the robot witness point; distance_m (K,) [m];
        human_speed_toward_mps (K,) [m/s], >= 0 approaching; ssm_speed_limit_mps (K,) [m/s],
        the largest allowed robot speed toward the human from the SSM inversion.
    Velocity damper (Faverjon & Tournassoud; NEO / robotics-toolbox defaults, DESIGN.md):
        influence_distance_m d_i = 0.3, security_distance_m d_s = 0.05, damper_gain_mps xi = 1.0.

    Raises:
        InvalidQpInputs: a field has the wrong shape, is not finite, or is out of range.
    """

    q_rad: np.ndarray  # (7,)
    qd_radps: np.ndarray  # (7,)
    dt_s: float
    J_task: np.ndarray  # (6, 7)
    twist_task: np.ndarray  # (6,)
    q_posture_rad: np.ndarray  # (7,)
    task_weight: np.ndarray = field(default_factory=lambda: np.ones(6))  # (6,)
    posture_gain_per_s: float = 1.0
    posture_weight: float = 1e-2
    regularisation: float = 1e-4
    q_min_rad: np.ndarray = _panda("q_min_rad")  # (7,)
    q_max_rad: np.ndarray = _panda("q_max_rad")  # (7,)
    qd_max_radps: np.ndarray = _panda("qd_max_radps")  # (7,)
    qdd_max_radps2: np.ndarray = _panda("qdd_max_radps2")  # (7,)
    position_margin_rad: float = 0.05
    normal_world: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # (K, 3)
    J_point: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, N_JOINTS)))  # (K, 3, 7)
    distance_m: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (K,)
    human_speed_toward_mps: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (K,)
    ssm_speed_limit_mps: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (K,)
    influence_distance_m: float = 0.3
    security_distance_m: float = 0.05
    damper_gain_mps: float = 1.0

    def __post_init__(self) -> None:
        n_pairs = np.shape(self.distance_m)[0] if np.ndim(self.distance_m) == 1 else -1
        if n_pairs < 0:
            raise InvalidQpInputs("distance_m", f"expected shape (K,), got {np.shape(self.distance_m)}")
        for name, shape in _ARRAY_SHAPES.items():
            expected = tuple(n_pairs if s == "K" else s for s in shape)
            arr = np.array(getattr(self, name), dtype=np.float64)
            if arr.shape != expected:
                raise InvalidQpInputs(name, f"expected shape {expected}, got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise InvalidQpInputs(name, "must be finite")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        for f in fields(self):
            if f.name not in _ARRAY_SHAPES:
                value = getattr(self, f.name)
                if not (np.isscalar(value) and np.isfinite(value)):
                    raise InvalidQpInputs(f.name, f"must be a finite scalar, got {value!r}")
                object.__setattr__(self, f.name, float(value))
        self._check_ranges()

    def _check_ranges(self) -> None:
        positive = ("dt_s", "regularisation", "damper_gain_mps", "influence_distance_m")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise InvalidQpInputs(name, f"must be > 0, got {getattr(self, name)}")
        for name in ("posture_gain_per_s", "posture_weight", "position_margin_rad", "security_distance_m"):
            if not getattr(self, name) >= 0.0:
                raise InvalidQpInputs(name, f"must be >= 0, got {getattr(self, name)}")
        if not self.security_distance_m < self.influence_distance_m:
            raise InvalidQpInputs("security_distance_m", "must be < influence_distance_m")
        for name in ("task_weight", "distance_m"):
            if np.any(getattr(self, name) < 0.0):
                raise InvalidQpInputs(name, "must be >= 0")
        for name in ("qd_max_radps", "qdd_max_radps2"):
            if np.any(getattr(self, name) <= 0.0):
                raise InvalidQpInputs(name, "must be > 0")
        if np.any(self.q_max_rad - self.q_min_rad <= 2.0 * self.position_margin_rad):
            raise InvalidQpInputs("position_margin_rad", "leaves an empty position range at some joint")
        norms = np.linalg.norm(self.normal_world, axis=1)  # (K,)
        if np.any(np.abs(norms - 1.0) > _UNIT_NORMAL_TOL):
            raise InvalidQpInputs("normal_world", f"rows must be unit vectors, norms {norms}")

    @classmethod
    def unchecked(cls, **values) -> QpInputs:
        """The fields as given (defaults for the rest), neither copied nor checked: for the safety
        tick, which builds them from its own validated parts every 33 ms. `checked` runs the
        checks on such inputs (the tests do it on every tick of a run)."""
        unknown = values.keys() - _FIELD_NAMES
        if unknown:
            raise TypeError(f"QpInputs.unchecked: unknown fields {sorted(unknown)}")
        inputs = object.__new__(cls)
        state = inputs.__dict__
        for name, default in _FIELD_DEFAULTS:
            if name in values:
                state[name] = values[name]
            elif default is MISSING:
                raise TypeError(f"QpInputs.unchecked: missing field {name!r}")
            else:
                state[name] = default()
        return inputs

    def checked(self) -> QpInputs:
        """These inputs through the checks of construction (raises `InvalidQpInputs`)."""
        return type(self)(**{f.name: getattr(self, f.name) for f in fields(self)})

    @property
    def n_pairs(self) -> int:
        """K, the number of robot-human pairs."""
        return int(self.distance_m.shape[0])


def _default_of(f):
    """A field's default as a callable (MISSING where it has none)."""
    if f.default is not MISSING:
        return lambda value=f.default: value
    return f.default_factory


_FIELD_DEFAULTS = tuple((f.name, _default_of(f)) for f in fields(QpInputs))  # (name, default())
_FIELD_NAMES = frozenset(name for name, _ in _FIELD_DEFAULTS)


def qp_objective(inputs: QpInputs) -> tuple[np.ndarray, np.ndarray]:
    """(P (7,7), c (7,)) of the cost 0.5 x'Px + c'x documented in the module docstring."""
    J, w = inputs.J_task, inputs.task_weight
    JtW = J.T * w  # (7, 6)
    P = JtW @ J + (inputs.posture_weight + inputs.regularisation) * np.eye(N_JOINTS)  # (7, 7)
    qd_posture_radps = inputs.posture_gain_per_s * (inputs.q_posture_rad - inputs.q_rad)  # (7,)
    c = -(JtW @ inputs.twist_task + inputs.posture_weight * qd_posture_radps)  # (7,)
    return 0.5 * (P + P.T), c


def build_qp(inputs: QpInputs) -> qpsolvers.Problem:
    """The tick's QP in qpsolvers form: min 0.5 x'Px + c'x s.t. G x <= h, lb <= x <= ub.

    G (K,7), h (K,) are the separation rows (None when K = 0), each relaxed to at least the
    uniform braking command's speed toward the human (`uniform_braking_velocity`), so the rows
    alone never make the QP infeasible; lb, ub (7,) the joint limits.
    Pure: the same inputs give the same matrices. An empty box (lb > ub somewhere) is kept as is,
    so the solve reports it as infeasible.
    """
    P, c = qp_objective(inputs)
    lb, ub = joint_velocity_bounds(
        q_rad=inputs.q_rad,
        qd_radps=inputs.qd_radps,
        dt_s=inputs.dt_s,
        q_min_rad=inputs.q_min_rad,
        q_max_rad=inputs.q_max_rad,
        qd_max_radps=inputs.qd_max_radps,
        qdd_max_radps2=inputs.qdd_max_radps2,
        position_margin_rad=inputs.position_margin_rad,
    )
    G = h = None
    if inputs.n_pairs > 0:
        G, h_limits = separation_rows(
            normal_world=inputs.normal_world,
            J_point=inputs.J_point,
            distance_m=inputs.distance_m,
            human_speed_toward_mps=inputs.human_speed_toward_mps,
            ssm_speed_limit_mps=inputs.ssm_speed_limit_mps,
            influence_distance_m=inputs.influence_distance_m,
            security_distance_m=inputs.security_distance_m,
            damper_gain_mps=inputs.damper_gain_mps,
        )
        # never ask more than braking can give: every row admits the uniform braking command
        x_brake = uniform_braking_velocity(inputs.qd_radps, inputs.qdd_max_radps2, inputs.dt_s)  # (7,)
        h = np.maximum(h_limits, G @ x_brake)
    return qpsolvers.Problem(P, c, G, h, lb=lb, ub=ub)


def uniform_braking_velocity(qd_radps: np.ndarray, qdd_max_radps2: np.ndarray, dt_s: float) -> np.ndarray:
    """The next tick's velocity [rad/s] (7,) of the fastest uniform braking within the acceleration
    limits: (1 - beta) qd with beta = min(1, min_j qdd_max_j dt / |qd_j|), so the path is kept and
    every joint's change stays within qdd_max dt.

    A separation row whose limit the robot cannot meet within one tick (it is already moving
    toward the human faster than the limit, and cannot decelerate that much) is relaxed to this
    command's speed toward the human: the QP then brakes along those rows as hard as the limits
    allow (what a protective stop would do) instead of turning infeasible, and stays free to move
    away or sideways where the other rows allow it."""
    speed = np.abs(qd_radps)  # (7,)
    moving = speed > 0.0
    if not np.any(moving):
        return np.zeros_like(qd_radps)
    with np.errstate(over="ignore"):  # a denormal speed (a joint all but at rest) gives inf: beta = 1
        beta = min(1.0, float(np.min(qdd_max_radps2[moving] * dt_s / speed[moving])))
    return (1.0 - beta) * qd_radps
