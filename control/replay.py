"""`agorp replay`: re-run a logged scenario and compare every logged message bit for bit.

The log carries the scenario file verbatim and the run's seed, controller, shield, duration and
perception override (`--perception`), so the
run can be repeated from the log alone; a run stopped by a signal is replayed up to where it
stopped (its ``interrupted`` metadata). Messages are compared as decoded JSON (exact float64
values), topic by topic and tick by tick; the first difference is reported.

`counterfactual_run` re-runs a logged run with one change (`agorp replay LOG --controller C`).
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

from control.pfl import SHIELDS
from control.runlog import read_run_log
from control.scenario import parse_scenario

__all__ = ["COUNTERFACTUAL_FILE", "ReplayReport", "counterfactual_run", "replay_run_log"]

COUNTERFACTUAL_FILE = "counterfactual.json"  # beside a counterfactual's metrics: what it changed


@dataclass(frozen=True)
class ReplayReport:
    log_path: Path
    messages: int
    identical: bool
    first_difference: str | None
    interrupted_at_s: float | None = None  # the logged run was stopped by a signal here

    def summary(self) -> str:
        if self.identical:
            upto = (
                ""
                if self.interrupted_at_s is None
                else f" (up to its interruption at {self.interrupted_at_s:.3f} s)"
            )
            return f"{self.log_path}: replayed {self.messages} messages{upto}, all identical"
        return f"{self.log_path}: replay differs: {self.first_difference}"


def _first_difference(a: tuple, b: tuple) -> str | None:
    for (topic_a, t_a, msg_a), (topic_b, t_b, msg_b) in zip(a, b, strict=False):
        if (topic_a, t_a) != (topic_b, t_b):
            return f"message order differs at {topic_a} t={t_a} ns vs {topic_b} t={t_b} ns"
        if msg_a != msg_b:
            keys = [k for k in msg_a if msg_a.get(k) != msg_b.get(k)]
            return f"{topic_a} at t={t_a * 1e-9:.6f} s differs in {keys}"
    if len(a) != len(b):
        return f"logged {len(a)} messages, replay produced {len(b)}"
    return None


def _logged_run(log_path: Path):
    """The scenario of a run log and the run_scenario arguments it was run with."""
    original = read_run_log(log_path)
    scenario = parse_scenario(original.scenario_text, f"{log_path}:scenario.yaml")
    meta = original.metadata
    at_s = float(original.interrupted["at_s"]) if original.interrupted else None  # stopped by a signal
    arguments = {
        "controller": meta["controller"],
        "seed": int(meta["seed"]),
        "duration_s": at_s if at_s is not None else float(meta["duration_s"]),
        "perception": meta.get("perception_override") or None,
        "shield": meta.get("shield") if meta.get("shield") in SHIELDS else None,
        "settings": tuple(json.loads(meta.get("settings", "[]"))),
    }
    return original, scenario, arguments, at_s


def counterfactual_run(
    log_path: Path,
    out_dir: Path,
    *,
    controller: str | None = None,
    perception: str | None = None,
    shield: str | None = None,
    progress: bool = False,
):
    """Re-run the run logged at `log_path` with one thing changed (its controller, perception
    source or shield; the same scenario, seed and duration) into `out_dir`, which also gets
    ``COUNTERFACTUAL_FILE`` naming the original, so `agorp report out_dir` draws the two side by
    side. Returns the `RunResult`."""

    from agorp.files import write_text_atomically
    from control.runner import run_scenario

    original, scenario, arguments, _ = _logged_run(log_path)
    changes = {"controller": controller, "perception": perception, "shield": shield}
    changes = {k: v for k, v in changes.items() if v is not None}
    result = run_scenario(
        scenario,
        scenario_text=original.scenario_text,
        out_dir=out_dir,
        progress=progress,
        allow_blind_spots=True,  # the same cell the logged run was judged in
        **{**arguments, **changes},
    )
    was = {k: arguments[k] or "the scenario's" for k in changes}
    what = ", ".join(f"{k} {was[k]} -> {v}" for k, v in changes.items())
    info = {"original_run": str(Path(log_path).resolve().parent), "change": what}
    write_text_atomically(Path(out_dir) / COUNTERFACTUAL_FILE, json.dumps(info, indent=2) + "\n")
    return result


def replay_run_log(log_path: Path, progress: bool = False) -> ReplayReport:
    """Re-run the run logged at `log_path` and compare its log with the original (`progress`: a
    progress bar of the re-run on stderr)."""
    from control.runner import run_scenario

    original, scenario, arguments, at_s = _logged_run(log_path)
    with tempfile.TemporaryDirectory(prefix="agorp-replay-") as tmp:
        result = run_scenario(
            scenario,
            scenario_text=original.scenario_text,
            out_dir=Path(tmp),
            progress=progress,
            allow_blind_spots=True,  # reproduce what ran: its coverage was judged when it did
            **arguments,
        )
        replayed = read_run_log(result.log_path)
    difference = _first_difference(original.messages, replayed.messages)
    return ReplayReport(Path(log_path), len(original.messages), difference is None, difference, at_s)
