"""Check a scenario's camera with the shipped model: where the ``agorp`` source places each person.

    python -m agorp.perception.frame_check walk_by --time 2.9 [--weights PATH]

Runs the scenario's people (the robot stays at its start configuration) and the ``agorp`` source
on the scenario's camera at its frame rate up to ``--time``, then prints, for each estimate the
source delivers for that frame, the true person nearest to it and the errors [m, world frame]:
the mean joint error, the error of the mean position (x, y, z), and its depth error along the
camera's optical axis. An integrator placing a camera, or a developer changing the model, sees at
once whether the model puts people where they are (the model's own eval is on its datasets'
cameras; this is on the cell's).
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

__all__ = ["check_frame", "main"]


def check_frame(scenario_name: str, time_s: float, weights: str | None = None) -> list[dict]:
    """Per delivered estimate of the frame sensed at ``time_s`` [s]: its track, the nearest true
    person and the errors described in the module docstring."""
    import mujoco

    from agorp.perception.agorp_source import AgorpSource
    from agorp.weights import CPU_TOPDOWN_WEIGHTS
    from control.scenario import load_scenario
    from control.scenario.build import build_world
    from control.scene_view import LoopSceneView
    from robots.simulation import CellSimulator, MujocoRobot

    scenario = load_scenario(scenario_name)
    world = build_world(scenario)
    cell = world.cell
    data = cell.new_data(world.q_start_rad)
    substeps = int(round(scenario.simulation.physics_rate_hz / scenario.controller.rate_hz))
    motions = {n: m.keypoints for n, m in world.motions.items()}
    sim = CellSimulator(
        cell, data, MujocoRobot(cell, data), motions, world.contact_monitor, steps_per_tick=substeps
    )
    source = AgorpSource(weights or CPU_TOPDOWN_WEIGHTS, rate_hz=15.0, latency_s=0.0, seed=scenario.seed)
    view = LoopSceneView(cell, data, tuple(world.motions), None, world.perception_camera)
    period = 1.0 / scenario.controller.rate_hz
    frame_t, truth = None, {}
    try:
        for k in range(int(round(time_s / period)) + 1):
            t = k * period
            sim.pose_humans()
            mujoco.mj_kinematics(cell.model, data)
            truth = sim.human_keypoints()
            if source.is_frame_time(t):
                source.sense(t, view.at(t, truth, {}))
                frame_t, frame_truth = t, truth
            sim.advance(substeps)
        rows = []
        camera_axis = view.render(320, 240).T_world_camera[:3, 2]  # optical axis in the world
        for estimate in source.observe(frame_t):
            if abs(estimate.stamp_s - frame_t) > 1e-9:
                continue  # an older estimate of a person not detected in this frame
            mean = estimate.keypoints_world_m.mean(axis=0)
            name = min(frame_truth, key=lambda n: np.linalg.norm(frame_truth[n].mean(axis=0) - mean))
            true = frame_truth[name]
            offset = mean - true.mean(axis=0)
            joint_error = np.linalg.norm(estimate.keypoints_world_m - true, axis=1).mean()
            rows.append(
                {
                    "track_id": estimate.track_id,
                    "person": name,
                    "mean_joint_error_m": float(joint_error),
                    "position_error_m": offset,
                    "depth_error_m": float(offset @ camera_axis),
                }
            )
        return rows
    finally:
        view.close()


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", help="bundled scenario name or scenario file")
    parser.add_argument("--time", type=float, required=True, help="sense time of the frame to check [s]")
    parser.add_argument("--weights", default=None, help="top-down checkpoint (default: the shipped one)")
    args = parser.parse_args(argv)
    from agorp.errors import AgorpInputError
    from control.scenario.loader import ScenarioError

    try:
        rows = check_frame(args.scenario, args.time, args.weights)
    except (AgorpInputError, ScenarioError, ValueError) as e:
        print(f"frame_check: error: {e}", file=sys.stderr)
        return 2
    if not rows:
        print("no person detected in that frame")
    for r in rows:
        dx, dy, dz = r["position_error_m"]
        print(
            f"track {r['track_id']} -> {r['person']}: mean joint error {r['mean_joint_error_m']:.2f} m, "
            f"mean position off by ({dx:+.2f}, {dy:+.2f}, {dz:+.2f}) m, along the optical axis "
            f"{r['depth_error_m']:+.2f} m"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
