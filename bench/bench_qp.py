"""Benchmark: the QP solvers on the velocity controller's own QPs.

Builds real QPs of `control.qp` for the Panda (Pinocchio model; TCP Jacobian of
`panda_hand_tcp`; 0-20 robot-human pairs whose witness points are random points on the links,
with random normals, distances, human approach speeds and SSM limits), seeded, and solves the
same set with every qpsolvers backend installed, through `control.qp.solve_qp` (so the times
include qpsolvers' conversion overhead and our checks). A second set is a slowly varying
closed-loop sequence (the state integrates the reference solution at 30 Hz), solved as well by
`NativeOsqpSolver` warm-started tick to tick.

Per solver: median and p99 wall time per solve, ratio of the median to the baseline measured in
the same run, failures (status differs from the reference's, or FAILED), max and median
constraint violation, and max |x - x_ref| against the reference solver (an exact active-set
method) over the problems both solved.

    python bench/bench_qp.py [--problems 2000] [--sequence 2000] [--seed 0] [--baseline osqp]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pinocchio as pin
import qpsolvers

from control.qp import NativeOsqpSolver, QpInputs, QpStatus, build_qp, solve_qp
from robots.panda import HAND_TCP_FRAME, HOME_Q_RAD, PANDA_LIMITS, ROBOT_LINK_NAMES, pinocchio_model

DT_S = 1.0 / 30.0
MAX_PAIRS = 20
POINT_FRAMES = ROBOT_LINK_NAMES[1:9]  # panda_link1 .. panda_hand
REFERENCE_ORDER = ("quadprog", "daqp", "proxqp", "clarabel", "piqp", "osqp")


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


class PandaKinematics:
    """Pinocchio TCP and link-point Jacobians (LOCAL_WORLD_ALIGNED) at a configuration."""

    def __init__(self) -> None:
        self.model = pinocchio_model()
        self.data = self.model.createData()
        self.tcp = self.model.getFrameId(HAND_TCP_FRAME)
        self.frames = [self.model.getFrameId(name) for name in POINT_FRAMES]

    def update(self, q_rad: np.ndarray) -> None:
        pin.computeJointJacobians(self.model, self.data, q_rad)
        pin.updateFramePlacements(self.model, self.data)

    def tcp_position_and_jacobian(self) -> tuple[np.ndarray, np.ndarray]:
        J = pin.getFrameJacobian(self.model, self.data, self.tcp, pin.LOCAL_WORLD_ALIGNED)  # (6, 7)
        return self.data.oMf[self.tcp].translation.copy(), J

    def point_jacobian(self, frame_index: int, offset_world_m: np.ndarray) -> np.ndarray:
        """Linear Jacobian (3, 7) of the point at `offset_world_m` from the frame's origin:
        v_point = v_frame + w x r = J_v x - skew(r) J_w x."""
        J = pin.getFrameJacobian(self.model, self.data, self.frames[frame_index], pin.LOCAL_WORLD_ALIGNED)
        return J[:3] - _skew(offset_world_m) @ J[3:]


def _twist_toward(p_m: np.ndarray, target_m: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    v = 2.0 * (target_m - p_m)
    speed = np.linalg.norm(v)
    if speed > 0.5:
        v *= 0.5 / speed
    return np.concatenate([v, rng.uniform(-0.3, 0.3, 3)])  # (6,) [m/s, rad/s]


def random_inputs(kin: PandaKinematics, rng: np.random.Generator) -> QpInputs:
    """One controller QP at a random state within the limits, with 0..20 random pairs."""
    lim = PANDA_LIMITS
    q = rng.uniform(lim.q_min_rad + 0.06, lim.q_max_rad - 0.06)
    qd = rng.uniform(-0.15, 0.15, 7) * lim.qd_max_radps
    kin.update(q)
    p_tcp, J_task = kin.tcp_position_and_jacobian()
    target = p_tcp + rng.normal(size=3) * 0.2
    k = int(rng.integers(0, MAX_PAIRS + 1))
    normals = rng.normal(size=(k, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    J_point = np.array(
        [kin.point_jacobian(int(rng.integers(len(kin.frames))), rng.normal(size=3) * 0.05) for _ in range(k)]
    ).reshape(k, 3, 7)
    return QpInputs(
        q_rad=q,
        qd_radps=qd,
        dt_s=DT_S,
        J_task=J_task,
        twist_task=_twist_toward(p_tcp, target, rng),
        q_posture_rad=np.array(HOME_Q_RAD),
        normal_world=normals,
        J_point=J_point,
        distance_m=rng.uniform(0.08, 0.8, k),
        human_speed_toward_mps=rng.uniform(0.0, 0.3, k) * (rng.random(k) < 0.6),
        ssm_speed_limit_mps=rng.uniform(0.0, 1.0, k) * (rng.random(k) < 0.9),
    )


def sequence_inputs(kin: PandaKinematics, rng: np.random.Generator, n_ticks: int) -> list:
    """A slowly varying closed-loop sequence: 10 fixed link points, normals and distances that
    drift, the state integrating a DAQP solution (zero velocity where it is infeasible)."""
    k = 10
    frames = rng.integers(len(kin.frames), size=k)
    offsets = rng.normal(size=(k, 3)) * 0.05
    n0 = rng.normal(size=(k, 3))
    phases = rng.uniform(0, 2 * np.pi, k)
    q, qd = np.array(HOME_Q_RAD), np.zeros(7)
    kin.update(q)
    p0, _ = kin.tcp_position_and_jacobian()
    problems = []
    for tick in range(n_ticks):
        t = tick * DT_S
        kin.update(q)
        p_tcp, J_task = kin.tcp_position_and_jacobian()
        target = p0 + 0.25 * np.array([np.cos(0.5 * t), np.sin(0.5 * t), 0.5 * np.sin(0.25 * t)])
        v = 2.0 * (target - p_tcp)
        normals = n0 + 0.3 * np.sin(0.2 * t + phases)[:, None]
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        inputs = QpInputs(
            q_rad=q,
            qd_radps=qd,
            dt_s=DT_S,
            J_task=J_task,
            twist_task=np.concatenate([v, np.zeros(3)]),
            q_posture_rad=np.array(HOME_Q_RAD),
            normal_world=normals,
            J_point=np.array([kin.point_jacobian(int(f), r) for f, r in zip(frames, offsets, strict=True)]),
            distance_m=0.35 + 0.25 * np.sin(0.3 * t + phases),
            human_speed_toward_mps=0.1 * (1 + np.sin(0.4 * t + phases)),
            ssm_speed_limit_mps=0.4 + 0.3 * np.cos(0.3 * t + phases),
        )
        problem = build_qp(inputs)
        problems.append(problem)
        outcome = solve_qp(problem, "daqp")
        x = outcome.x_radps if outcome.solved else np.clip(np.zeros(7), problem.lb, problem.ub)
        q, qd = q + x * DT_S, x
    return problems


def run_set(problems: list, solvers: list[str], native: bool, rng: np.random.Generator) -> dict:
    """Solve every problem with every solver in a shuffled order per problem (fair to noise)."""
    names = list(solvers) + (["osqp-native"] if native else [])
    results = {name: [] for name in names}
    native_solver = NativeOsqpSolver(max_pairs=MAX_PAIRS)
    for problem in problems:
        for i in rng.permutation(len(names)):
            name = names[i]
            if name == "osqp-native":
                results[name].append(native_solver.solve(problem))
            else:
                results[name].append(solve_qp(problem, name))
    return results


def report(title: str, results: dict, reference: str, baseline: str) -> None:
    ref = results[reference]
    base_median = np.median([o.solve_time_s for o in results[baseline]])
    n = len(ref)
    n_infeasible = sum(o.status is QpStatus.INFEASIBLE for o in ref)
    print(f"\n{title}: {n} problems, reference {reference} ({n_infeasible} infeasible), baseline {baseline}")
    header = (
        f"{'solver':<12} {'median us':>9} {'p99 us':>8} {'x base':>7} {'failed':>6} {'mismatch':>8} "
        f"{'max viol':>9} {'med viol':>9} {'max|x-ref|':>10}"
    )
    print(header)
    print("-" * len(header))
    for name, outcomes in results.items():
        times = np.array([o.solve_time_s for o in outcomes]) * 1e6
        failed = sum(o.status is QpStatus.FAILED for o in outcomes)
        mismatch = sum(o.status is not r.status for o, r in zip(outcomes, ref, strict=True))
        viol = np.array([o.max_violation for o in outcomes if o.solved] or [np.nan])
        dx = [
            np.max(np.abs(o.x_radps - r.x_radps))
            for o, r in zip(outcomes, ref, strict=True)
            if o.solved and r.solved
        ]
        print(
            f"{name:<12} {np.median(times):9.1f} {np.percentile(times, 99):8.1f} "
            f"{np.median(times) / (base_median * 1e6):7.3f} {failed:6d} {mismatch:8d} "
            f"{np.max(viol):9.1e} {np.median(viol):9.1e} {max(dx, default=np.nan):10.1e}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--problems", type=int, default=2000)
    parser.add_argument("--sequence", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--baseline", default="osqp")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    kin = PandaKinematics()
    solvers = sorted(qpsolvers.available_solvers)
    reference = next(s for s in REFERENCE_ORDER if s in solvers)
    baseline = args.baseline if args.baseline in solvers else reference
    print(f"qpsolvers {qpsolvers.__version__}; solvers: {', '.join(solvers)}; seed {args.seed}")

    inputs = [random_inputs(kin, rng) for _ in range(args.problems)]
    start = time.perf_counter()
    problems = [build_qp(i) for i in inputs]
    build_us = (time.perf_counter() - start) / len(problems) * 1e6
    print(f"build_qp: {build_us:.1f} us per problem (mean), pairs per problem 0..{MAX_PAIRS}")
    for name in solvers:  # warm up imports and caches
        solve_qp(problems[0], name)
    report("Random states", run_set(problems, solvers, True, rng), reference, baseline)

    sequence = sequence_inputs(kin, rng, args.sequence)
    report("Closed-loop sequence (10 pairs)", run_set(sequence, solvers, True, rng), reference, baseline)


if __name__ == "__main__":
    main()
