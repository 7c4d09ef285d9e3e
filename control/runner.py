"""`run_scenario`: a validated scenario (with its command-line overrides) run in closed loop in
MuJoCo (``control.closed_loop``: sense, decide, assess, record, advance per tick), to
``metrics.json``, ``timing.json`` and the run log (``control.run_recorder``).

SIGINT (Ctrl-C) or SIGTERM during the loop ends the run at the next tick boundary, as if its
duration had been the ticks run: the log is closed properly, with an ``interrupted`` metadata
record (``at_s``, ``signal``) that `agorp replay` replays up to, and ``metrics.json`` carries
``interrupted_at_s`` and ``interrupted_by``. A second signal during the same tick stops at once
(KeyboardInterrupt).
"""

from __future__ import annotations

import json
import platform
import signal
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from tqdm import tqdm

from agorp.files import write_text_atomically
from control.closed_loop import ClosedLoop
from control.coverage import require_coverage
from control.run_recorder import RunRecorder
from control.scenario import Scenario
from control.scenario.build import build_world
from control.scenario.loader import with_overrides, with_settings
from control.scenario.schema import PerceptionSpec

__all__ = ["RUN_FILES", "RunResult", "run_scenario"]

# what a run writes into its folder
METRICS_FILE, RUN_LOG_FILE, TIMING_FILE = "metrics.json", "run.mcap", "timing.json"
RUN_FILES = (METRICS_FILE, RUN_LOG_FILE, TIMING_FILE)

CALIBRATED_EMULATION = "emulated-calibrated"
AGORP_RATE_HZ = 15.0  # the agorp source's frame rate: its temporal half was trained on 15 Hz sequences


class _StopRequests:
    """Notes SIGINT / SIGTERM while the loop runs (the main thread only; a signal the process
    ignores, as a background job ignores SIGINT, stays ignored), for the loop to act on at its next
    tick boundary; a second one raises KeyboardInterrupt at once."""

    def __init__(self) -> None:
        self.signal: str | None = None
        self._previous: dict = {}

    def _note(self, signum, _frame) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signal.Signals(signum).name

    def install(self) -> _StopRequests:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                if signal.getsignal(sig) is not signal.SIG_IGN:  # an ignored signal stays ignored
                    self._previous[sig] = signal.signal(sig, self._note)
        return self

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


@dataclass(frozen=True)
class RunResult:
    """Metrics (also in metrics.json), the log path, wall time per loop stage [s], and the
    perception source's own per-stage wall time [s], frame count and person crops through its image
    model (sources that time themselves, e.g. `agorp`: render, detection, crops, temporal; else
    empty and 0)."""

    metrics: dict
    metrics_path: Path
    log_path: Path | None
    stage_wall_s: dict[str, float]
    perception_stage_s: dict[str, float]
    perception_frames: int
    perception_crops: int = 0


def _versions() -> dict[str, str]:
    import pinocchio
    import ruckig  # noqa: F401

    return {
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "pinocchio": pinocchio.__version__,
    }


def perception_override(scenario: Scenario, source: str) -> PerceptionSpec:
    """The scenario's perception with `source` instead of its own, keeping its camera, noise and
    dropouts. `emulated-calibrated` is the emulated source with the error model fitted to the
    shipped AGORP model (`calibration: agorp`). `agorp` runs at 15 Hz (the rate its temporal half
    was trained at) with the latency of the top-down pipeline's Orin budget (`budget:
    orin-topdown`); the others keep the scenario's rate and latency."""
    spec = scenario.perception.model_dump(exclude={"budget", "weights", "calibration"})
    if source == CALIBRATED_EMULATION:
        source, spec["calibration"] = "emulated", "agorp"
    spec["source"] = source
    if source == "agorp" and scenario.perception.source != "agorp":
        spec.pop("latency_s")
        spec.update(rate_hz=AGORP_RATE_HZ, budget="orin-topdown")
    elif scenario.perception.source == "agorp":
        spec["weights"] = scenario.perception.weights if source == "agorp" else None
    return PerceptionSpec.model_validate({k: v for k, v in spec.items() if v is not None or k == "camera"})


def run_scenario(
    scenario: Scenario,
    *,
    scenario_text: str,
    out_dir: Path,
    controller: str | None = None,
    seed: int | None = None,
    duration_s: float | None = None,
    progress: bool = True,
    write_log: bool = True,
    perception: str | None = None,
    shield: str | None = None,
    settings: Sequence[str] = (),
    allow_blind_spots: bool = False,
) -> RunResult:
    """Run `scenario` in closed loop; writes `out_dir/metrics.json` and `out_dir/run.mcap`.

    `controller`, `seed`, `duration_s`, `perception` (a source name, see `perception_override`)
    and `shield` ("ssm" or "pfl", the `safe` controller's) override the scenario's own values, and
    so does each ``KEY=VALUE`` of `settings` (`with_settings`: ``controller.params.creep_speed_mps=0.05``;
    applied first, so an explicit argument wins; logged, so a replay applies them too).
    A perceiving camera that leaves part of the floor in reach unseen (`control.coverage`) refuses
    the run (`ScenarioError`) unless `allow_blind_spots`; the blind area is in the metrics.
    """
    if settings:  # first: an explicit flag (--seed, --duration, ...) wins over a --set of its field
        scenario = with_settings(scenario, settings, origin="command-line --set")
    overrides = {}
    if seed is not None:
        overrides["seed"] = seed
    if duration_s is not None:
        overrides["duration_s"] = duration_s
    controller_update = {"kind": controller, "shield": shield}
    controller_update = {k: v for k, v in controller_update.items() if v is not None}
    if controller_update:
        overrides["controller"] = {**scenario.controller.model_dump(), **controller_update}
    perception_override_name = perception or ""
    if perception is not None:
        overrides["perception"] = perception_override(scenario, perception)
    scenario = with_overrides(scenario, overrides, origin="command-line override")
    world = build_world(scenario)  # a scenario refused here leaves nothing on disk
    period_s = 1.0 / scenario.controller.rate_hz
    coverage = require_coverage(world, period_s, allow_blind_spots)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    n_ticks = int(round(scenario.duration_s / period_s))
    loop = ClosedLoop(world, period_s)
    if write_log:
        loop.recorder = RunRecorder(
            out_dir / RUN_LOG_FILE,
            scenario_text=scenario_text,
            metadata={
                "scenario": scenario.name,
                "seed": scenario.seed,
                "controller": loop.controller.name,
                "shield": loop.shield,
                "duration_s": scenario.duration_s,
                "perception": scenario.perception.source,
                "perception_override": perception_override_name,
                "format": "agorp-run-log/1",
                **_versions(),
                **({"settings": json.dumps(list(settings))} if settings else {}),
            },
        )
    else:  # the run is built: no earlier log stays beside this run's metrics
        (out_dir / RUN_LOG_FILE).unlink(missing_ok=True)
    wall_start = time.perf_counter()
    ticks = tqdm(
        range(n_ticks), desc=scenario.name, unit="tick", disable=not progress, mininterval=0.5, leave=False
    )
    ticks_run = n_ticks
    stop = _StopRequests().install()
    try:
        for k in ticks:
            if stop.signal is not None and k > 0:  # at a tick boundary, after at least one tick
                ticks_run = k
                break
            loop.tick(k * period_s)
    finally:
        stop.restore()
        ticks.close()
        loop.close()
        if loop.recorder is not None:
            if stop.signal is not None:
                loop.recorder.interrupted(ticks_run * period_s, stop.signal)
            loop.recorder.close()
    wall_time_s = time.perf_counter() - wall_start
    ran_s = ticks_run * period_s
    result = loop.results(ran_s, wall_time_s)
    # floor in reach the perceiving camera does not see [m^2] (None: no camera; control.coverage)
    result["blind_spot_m2"] = None if coverage is None else coverage.blind_m2
    result["perception_first_fault"] = loop.perception_faults[0] if loop.perception_faults else None
    if stop.signal is not None:
        result["interrupted_at_s"] = ran_s
        result["interrupted_by"] = stop.signal
    metrics_path = out_dir / METRICS_FILE
    write_text_atomically(metrics_path, json.dumps(result, indent=2) + "\n")
    stage_wall_s = loop.clock.as_dict()
    perception_stage_s = dict(getattr(world.perception, "stage_seconds", {}))
    perception_frames = int(getattr(world.perception, "frames_sensed", 0))
    perception_crops = int(getattr(world.perception, "crops_run", 0))
    timing = {"wall_time_s": wall_time_s, "stages_s": stage_wall_s}
    if perception_stage_s:
        timing["perception_stages_s"] = perception_stage_s
        timing["perception_frames"] = perception_frames
        timing["perception_crops"] = perception_crops
    write_text_atomically(out_dir / TIMING_FILE, json.dumps(timing, indent=2) + "\n")
    log_path = loop.recorder.path if loop.recorder is not None else None
    return RunResult(
        result, metrics_path, log_path, stage_wall_s, perception_stage_s, perception_frames, perception_crops
    )
