"""Benchmark: the `agorp` perception source per camera frame, and the loop's real-time factor with it.

Runs one scenario (default `two_people`: two people, the most crops per frame) in closed loop
twice in one process: with the `emulated` source (the baseline: ray casts, no model) and with
the `agorp` source (render, depth sensor model, person detection + tracking, crops through the
image model, OATT + TCN + back-projection per track). Prints
  - the wall time per perception frame of each `agorp` stage on this CPU, and its share;
  - both runs' real-time factors and their ratio (agorp / emulated);
  - the Orin estimate of the whole per-frame pipeline from the shipped top-down budget
    (`agorp/budget/orin_topdown_budget.json`, an estimate) next to the paper's 31 FPS.

    python bench/bench_perception.py [SCENARIO] [--duration S] [--threads N]
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import torch

from agorp.budget import ORIN_TOPDOWN_BUDGET, PAPER_FPS
from control.runner import run_scenario
from control.scenario import load_scenario, resolve_scenario_path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="two_people")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run (default 10)")
    parser.add_argument("--controller", default="safe")
    args = parser.parse_args()
    path = resolve_scenario_path(args.scenario)
    scenario = load_scenario(path)
    text = path.read_text()
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for source in ("emulated", "agorp"):
            results[source] = run_scenario(
                scenario,
                scenario_text=text,
                out_dir=Path(tmp) / source,
                controller=args.controller,
                duration_s=args.duration,
                perception=source,
                progress=False,
                write_log=False,
            )
    agorp = results["agorp"]
    frames = max(agorp.perception_frames, 1)
    stages = agorp.perception_stage_s
    total = sum(stages.values())
    print(
        f"scenario {scenario.name}, {args.duration:.1f} s simulated, controller {args.controller}, "
        f"{frames} agorp frames at 15 Hz, torch threads {torch.get_num_threads()}"
    )
    print(f"{'agorp stage (per frame)':<28}{'ms':>9}{'share':>9}")
    for name, seconds in stages.items():
        print(f"{name:<28}{1e3 * seconds / frames:>9.1f}{100 * seconds / total:>8.1f}%")
    print(f"{'whole frame':<28}{1e3 * total / frames:>9.1f}{100.0:>8.1f}%  ({frames / total:.1f} frames/s)")
    print(
        f"person crops per frame: {agorp.perception_crops / frames:.2f} (every detection scored "
        "from 0.2 up, and every followed person)"
    )

    print(f"\n{'closed loop':<28}{'wall [s]':>10}{'real-time factor':>18}{'x emulated':>12}")
    base = results["emulated"].metrics["wall_time_s"]
    for source, result in results.items():
        wall = result.metrics["wall_time_s"]
        print(f"{'perception ' + source:<28}{wall:>10.2f}{args.duration / wall:>17.2f}x{wall / base:>11.2f}x")

    budget = json.loads(ORIN_TOPDOWN_BUDGET.read_text())
    e2e = budget["latency"]
    print(
        f"\nOrin estimate of one frame (top-down pipeline, {budget.get('people', 1)} people; "
        f"{ORIN_TOPDOWN_BUDGET.name}): {1e3 * e2e['compute_s']:.1f} ms = {e2e['compute_fps']:.1f} FPS "
        f"against the paper's {PAPER_FPS:.0f} FPS ({1e3 / PAPER_FPS:.1f} ms): "
        f"{e2e['compute_fps'] / PAPER_FPS:.2f}x; perception_latency_s = {budget['perception_latency_s']} "
        "(with the camera's 70 ms)"
    )


if __name__ == "__main__":
    main()
