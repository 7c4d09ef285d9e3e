"""Benchmark: the whole safety tick (`SafetyLoop.step`) and each of its stages, tail latencies.

Goal (from the issue): the whole safety tick, verified shield included, median <= 0.25 ms and
p99.9 <= 1 ms on this machine's CPU.

Method:
  1. run the scenario (default `two_people`, the busiest bundled one) once in closed loop with
     the `safe` controller, without a log, recording every tick's controller inputs
     (now_s, state, humans) through a wrapper around the real `SafeController`;
  2. replay the recorded inputs into FRESH `SafeController` instances (the runner's constructor
     arguments, from `build_world`), pass after pass, until at least --ticks ticks; each `step`
     is timed with `perf_counter_ns`, and the controller's own `stage_times_s` give the stages;
     one untimed warm-up pass of 60 ticks first loads the compiled (numba) kernels;
  3. baseline in the same run, interleaved pass by pass: the `nominal` controller's `step` on
     the same inputs (the cost of the task reference alone), printed as a ratio.
Printed: median, p99 and p99.9 [us] and the share of the total time, per stage of
`control.loop.STAGES` and for the whole tick; the ticks with people within reach (non-empty
estimates), the QP pair counts (`out.info['pairs']`), and the fraction of ticks in each status.

    python bench/bench_tick.py [--scenario NAME] [--ticks N]
"""

from __future__ import annotations

import argparse
import copy
import math
import platform
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

import control.closed_loop as closed_loop
import control.runner as runner
from control.controllers import NominalController
from control.loop import STAGES
from control.scenario import load_scenario, resolve_scenario_path
from control.scenario.build import build_world

GOAL_P999_US = 1000.0
GOAL_MEDIAN_US = 250.0
PERCENTILES = (50.0, 99.0, 99.9)


class RecordingController:
    """Wraps the runner's controller; stores a copy of every (now_s, state, humans) and the output."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.name = inner.name
        self.inputs: list[tuple] = []
        self.outputs: list = []

    def step(self, now_s, state, humans):
        self.inputs.append((now_s, copy.deepcopy(state), copy.deepcopy(humans)))
        out = self.inner.step(now_s, state, humans)
        self.outputs.append(out)
        return out


def record(scenario, text: str) -> RecordingController:
    """One closed-loop run of `scenario` with the `safe` controller; returns the recorder."""
    made: list[RecordingController] = []
    original = closed_loop.make_controller

    def recording_make_controller(name, world, period_s):
        made.append(RecordingController(original(name, world, period_s)))
        return made[-1]

    closed_loop.make_controller = recording_make_controller
    try:
        with tempfile.TemporaryDirectory() as tmp:
            runner.run_scenario(
                scenario,
                scenario_text=text,
                out_dir=Path(tmp),
                controller="safe",
                progress=False,
                write_log=False,
            )
    finally:
        closed_loop.make_controller = original
    return made[0]


def replay(make, inputs) -> tuple[np.ndarray, np.ndarray, list]:
    """Every input into a fresh `make()`: whole-tick wall times [us] (T,), stage times [us]
    (T, len(STAGES)) (NaN where a tick recorded none, i.e. it raised inside) and the outputs."""
    ctrl = make()
    stages = getattr(ctrl, "stage_times_s", None)
    whole = np.empty(len(inputs))
    per_stage = np.full((len(inputs), len(STAGES)), np.nan)
    outputs = []
    clock = time.perf_counter_ns
    for k, (now_s, state, humans) in enumerate(inputs):
        n_before = len(stages) if stages is not None else 0
        t0 = clock()
        out = ctrl.step(now_s, state, humans)
        t1 = clock()
        whole[k] = (t1 - t0) * 1e-3
        if stages is not None and len(stages) > n_before:
            per_stage[k] = stages[-1] * 1e6
        outputs.append(out)
    return whole, per_stage, outputs


def pct(values: np.ndarray) -> list[float]:
    return [float(np.nanpercentile(values, q)) for q in PERCENTILES]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="two_people")
    parser.add_argument("--ticks", type=int, default=10_000, help="at least this many timed ticks")
    args = parser.parse_args()
    path = resolve_scenario_path(args.scenario)
    scenario = load_scenario(path)
    text = path.read_text()

    wall0 = time.perf_counter()
    recorder = record(scenario, text)
    record_s = time.perf_counter() - wall0
    inputs = recorder.inputs
    n_rec = len(inputs)

    world = build_world(scenario)
    period_s = 1.0 / scenario.controller.rate_hz
    kwargs = dict(
        period_s=period_s,
        speed_scale=scenario.robot.task.speed_scale,
        perception_latency_s=world.perception.latency_s,
    )

    def make_safe():  # as the runner makes it: the scenario's shield and the cell's fixed surfaces
        return closed_loop.make_controller("safe", world, period_s)

    def make_nominal():
        return NominalController(world.task, world.q_start_rad, **kwargs)

    # warm-up, untimed: the compiled kernels (numba, cached on disk) are loaded on their first call
    # in a process, as at a controller's start-up before it is enabled
    replay(make_safe, inputs[:60])
    passes = max(1, math.ceil(args.ticks / n_rec))
    safe_whole, safe_stages, nominal_whole = [], [], []
    replay_outputs = None
    wall1 = time.perf_counter()
    for i in range(passes):  # interleaved, so both see the same machine conditions
        whole, stages, outputs = replay(make_safe, inputs)
        safe_whole.append(whole)
        safe_stages.append(stages)
        if i == 0:
            replay_outputs = outputs
        nominal_whole.append(replay(make_nominal, inputs)[0])
    replay_s = time.perf_counter() - wall1
    whole = np.concatenate(safe_whole)
    stages = np.concatenate(safe_stages)
    nominal = np.concatenate(nominal_whole)
    n = len(whole)

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    print(
        f"safety tick benchmark: scenario {scenario.name}, controller safe, "
        f"{scenario.controller.rate_hz:.0f} Hz"
    )
    print(
        f"goal (issue): the whole safety tick, shield included, median <= {GOAL_MEDIAN_US:.0f} us and "
        f"p99.9 <= {GOAL_P999_US:.0f} us on this machine's CPU"
    )
    print(f"CPU: {cpu}, Python {platform.python_version()}")
    print(
        f"recorded {n_rec} ticks in closed loop ({record_s:.1f} s), replayed {passes} passes into fresh "
        f"controllers: {n} ticks timed ({replay_s:.1f} s, nominal baseline interleaved)"
    )

    matches = sum(a.status == b.status for a, b in zip(recorder.outputs, replay_outputs, strict=True))
    print(f"replay reproduces the closed loop's status on {matches} of {n_rec} ticks")

    with_people = sum(1 for _, _, humans in inputs if len(humans))
    pairs = np.array([(o.info or {}).get("pairs", 0) for o in replay_outputs])
    active = pairs[pairs > 0]
    print(f"\nticks with people within reach (non-empty estimates): {with_people} of {n_rec}")
    if active.size:
        print(
            f"ticks with QP pairs: {active.size} of {n_rec}; pairs per such tick: "
            f"median {np.median(active):.0f}, p99 {np.percentile(active, 99):.0f}, max {active.max()}"
        )
    else:
        print(f"ticks with QP pairs: 0 of {n_rec}")
    statuses = Counter(o.status for o in replay_outputs)
    print("status share: " + ", ".join(f"{s} {100 * c / n_rec:.1f} %" for s, c in statuses.most_common()))
    raised = int(np.isnan(stages[:, 0]).sum())
    if raised:
        print(f"ticks that raised inside (no stage times): {raised} of {n}")

    total_us = float(whole.sum())
    print(f"\nper stage over {n} ticks [us] (share: of the total whole-tick time)")
    print(f"{'stage':<24}{'median':>10}{'p99':>10}{'p99.9':>10}{'share':>10}")
    for j, stage in enumerate(STAGES):
        col = stages[:, j]
        p50, p99, p999 = pct(col)
        share = 100 * np.nansum(col) / total_us
        print(f"{stage:<24}{p50:>10.1f}{p99:>10.1f}{p999:>10.1f}{share:>9.1f}%")
    outside = whole - np.nansum(stages, axis=1)
    p50, p99, p999 = pct(outside)
    share = 100 * outside.sum() / total_us
    print(f"{'(outside the stages)':<24}{p50:>10.1f}{p99:>10.1f}{p999:>10.1f}{share:>9.1f}%")
    w50, w99, w999 = pct(whole)
    print(f"{'whole tick':<24}{w50:>10.1f}{w99:>10.1f}{w999:>10.1f}{100.0:>9.1f}%")
    n50, n99, n999 = pct(nominal)
    print(f"{'nominal step (baseline)':<24}{n50:>10.1f}{n99:>10.1f}{n999:>10.1f}")
    print(
        f"{'whole / nominal':<24}{w50 / n50:>9.1f}x{w99 / n99:>9.1f}x{w999 / n999:>9.1f}x"
        f"   mean {whole.mean() / nominal.mean():.1f}x"
    )
    over = int((whole > GOAL_P999_US).sum())
    print(f"max whole tick: {whole.max():.1f} us; ticks over {GOAL_P999_US:.0f} us: {over} of {n}")

    for name, value, goal in (("median", w50, GOAL_MEDIAN_US), ("p99.9", w999, GOAL_P999_US)):
        print(
            f"goal {name} <= {goal:.0f} us: {'MET' if value <= goal else 'NOT MET'} "
            f"({name} = {value:.1f} us, {value / goal:.2f}x the budget)"
        )


if __name__ == "__main__":
    main()
