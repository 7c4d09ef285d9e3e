"""Benchmark: real-time factor of the closed loop and where its wall time goes.

Runs a scenario (default: the default scenario) several times in one process and prints
  - the median real-time factor with the MCAP log, and without it;
  - the baseline measured in the same run: bare `mj_step` of the same compiled cell for the
    same number of physics steps (the floor any Python loop around MuJoCo sits on), and each
    configuration's wall time as a ratio of it;
  - the wall time per loop stage (from the runner's stage clock), as seconds and shares.
No images are rendered (the ground-truth perception source needs none).

    python bench/bench_run.py [SCENARIO] [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import mujoco

from control.runner import run_scenario
from control.scenario import DEFAULT_SCENARIO, load_scenario, resolve_scenario_path
from control.scenario.build import build_world


def bare_physics_s(scenario) -> float:
    """Wall time [s] of the run's physics steps alone: `mj_step` on the same cell, robot at home."""
    world = build_world(scenario)
    data = world.cell.new_data(world.q_start_rad)
    n_steps = int(round(scenario.duration_s * scenario.simulation.physics_rate_hz))
    start = time.perf_counter()
    for _ in range(n_steps):
        mujoco.mj_step(world.cell.model, data)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default=DEFAULT_SCENARIO)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--controller",
        default="nominal",
        help="controller to run (default: nominal, the "
        "loop without the safety layer; `safe` adds the safety tick, see bench_tick.py)",
    )
    args = parser.parse_args()
    path = resolve_scenario_path(args.scenario)
    scenario = load_scenario(path)
    text = path.read_text()
    sim_s = scenario.duration_s

    bare = statistics.median(bare_physics_s(scenario) for _ in range(args.repeats))
    runs: dict[str, list] = {"with log": [], "without log": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeats):
            for label, write_log in (("with log", True), ("without log", False)):
                result = run_scenario(
                    scenario,
                    scenario_text=text,
                    out_dir=Path(tmp) / f"{i}{write_log}",
                    controller=args.controller,
                    progress=False,
                    write_log=write_log,
                )
                runs[label].append(result)

    print(
        f"scenario {scenario.name}: {sim_s:.1f} s simulated, physics at "
        f"{scenario.simulation.physics_rate_hz:.0f} Hz, control at {scenario.controller.rate_hz:.0f} Hz, "
        f"controller {args.controller}, perception {scenario.perception.source}, "
        f"median of {args.repeats} runs, no rendering"
    )
    print(f"{'configuration':<28}{'wall [s]':>10}{'real-time factor':>18}{'x bare physics':>16}")
    print(f"{'bare mj_step (baseline)':<28}{bare:>10.3f}{sim_s / bare:>17.1f}x{1.0:>15.2f}x")
    for label, results in runs.items():
        wall = statistics.median(r.metrics["wall_time_s"] for r in results)
        print(f"{'closed loop, ' + label:<28}{wall:>10.3f}{sim_s / wall:>17.1f}x{wall / bare:>15.2f}x")

    print("\nwhere the wall time goes (closed loop with log, median per stage):")
    stages = runs["with log"][0].stage_wall_s.keys()
    medians = {s: statistics.median(r.stage_wall_s[s] for r in runs["with log"]) for s in stages}
    total = sum(medians.values())
    per_tick_us = 1e6 / (sim_s * scenario.controller.rate_hz)
    for stage, seconds in sorted(medians.items(), key=lambda kv: -kv[1]):
        share = 100 * seconds / total
        print(f"  {stage:<20}{seconds:>8.3f} s {share:>6.1f} %  {seconds * per_tick_us:>8.0f} us/tick")


if __name__ == "__main__":
    main()
