"""Benchmark: wall time per call of the loop's geometric parts, against bare physics.

On one bundled scenario's cell and people (default two_people, at t = 5 s) it times
  - `mj_step` of the full cell (the baseline, measured in the same run);
  - `KeypointVisibility.visible` (the emulated source's occlusion ray casts, per person);
  - `ReachableOccupancy.volumes` (one person's reachable capsules over 0.2 s);
  - `RobotHumanDistance.query` (FCL: 11 robot links against both people's capsules);
  - `MotionSequence.keypoints` of 30 s sampled at 1.2 kHz (what a run's human motion costs);
and prints each as microseconds per call and as a multiple of one `mj_step`. These were timed
unit tests before; timings belong here, where the machine's load is in plain sight.

    python bench/bench_components.py [SCENARIO] [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
import numpy as np

from agorp.estimate import HumanEstimate
from control.scenario import load_scenario
from control.scenario.build import build_world
from planner.geometry import RobotCapsuleKinematics, RobotHumanDistance
from planner.prediction import ReachableOccupancy, SweptVolumes
from robots.cell.visibility import KeypointVisibility
from robots.simulation import CellSimulator, MujocoRobot


def per_call_us(call, n: int, repeats: int) -> float:
    """Median over ``repeats`` of the mean wall time of ``n`` calls [us] (after one warm-up call)."""
    call()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(n):
            call()
        times.append((time.perf_counter() - start) / n * 1e6)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="two_people")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    world = build_world(load_scenario(args.scenario))
    cell = world.cell
    data = cell.new_data(world.q_start_rad)
    sim = CellSimulator(
        cell,
        data,
        MujocoRobot(cell, data),
        {name: m.keypoints for name, m in world.motions.items()},
        world.contact_monitor,
    )
    t_s = 5.0
    sim.advance(int(round(t_s * 1200)))  # the people walk to where they are at t
    mujoco.mj_kinematics(cell.model, data)
    truth = sim.human_keypoints()
    names = list(truth)
    camera = world.perception_camera or cell.camera_names[0]
    visibility = world.visibility or KeypointVisibility(cell, camera)
    occupancy = ReachableOccupancy()
    estimates = [
        HumanEstimate.checked(
            t_s, truth[n], np.ones(17), np.zeros(17, bool), np.zeros((17, 3)), np.full(12, 1 / 12), i
        )
        for i, n in enumerate(names)
    ]
    volumes = SweptVolumes.concat([occupancy.volumes(e, t_s, 0.2) for e in estimates])
    kinematics = RobotCapsuleKinematics()
    kinematics.update(world.q_start_rad)
    distance = RobotHumanDistance(kinematics.link_names, kinematics.radii_m)
    motion = world.motions[names[0]]
    samples = np.arange(36_000) / 1200.0
    step_data = cell.new_data(world.q_start_rad)

    rows = [
        (
            "mj_step (full cell): baseline",
            per_call_us(lambda: mujoco.mj_step(cell.model, step_data), 1200, args.repeats),
        ),
        (
            f"KeypointVisibility.visible ({names[0]})",
            per_call_us(lambda: visibility.visible(data, truth[names[0]], names[0]), 200, args.repeats),
        ),
        (
            "ReachableOccupancy.volumes (1 person)",
            per_call_us(lambda: occupancy.volumes(estimates[0], t_s, 0.2), 500, args.repeats),
        ),
        (
            f"RobotHumanDistance.query (11 links x {len(volumes.radius_m)})",
            per_call_us(lambda: distance.query(kinematics.endpoints_world_m, volumes), 200, args.repeats),
        ),
        (
            "MotionSequence.keypoints (30 s at 1.2 kHz)",
            per_call_us(lambda: motion.keypoints(samples), 1, args.repeats),
        ),
    ]
    baseline = rows[0][1]
    print(f"{args.scenario} at t = {t_s} s, median of {args.repeats} repeats")
    print(f"{'part':48s} {'us/call':>10s} {'x mj_step':>10s}")
    for name, us in rows:
        print(f"{name:48s} {us:10.1f} {us / baseline:10.1f}")


if __name__ == "__main__":
    main()
