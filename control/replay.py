"""`agorp replay`: re-run a logged scenario and compare every logged message bit for bit.

The log carries the scenario file verbatim and the run's seed, controller, shield, duration and
perception override (`--perception`), so the
run can be repeated from the log alone; a run stopped by a signal is replayed up to where it
stopped (its ``interrupted`` metadata). Messages are compared as decoded JSON (exact float64
values), topic by topic and tick by tick; the first difference is reported.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from control.pfl import SHIELDS
from control.runlog import read_run_log
from control.scenario import parse_scenario

__all__ = ["ReplayReport", "replay_run_log"]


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


def replay_run_log(log_path: Path, progress: bool = False) -> ReplayReport:
    """Re-run the run logged at `log_path` and compare its log with the original (`progress`: a
    progress bar of the re-run on stderr)."""
    from control.runner import run_scenario

    original = read_run_log(log_path)
    scenario = parse_scenario(original.scenario_text, f"{log_path}:scenario.yaml")
    meta = original.metadata
    at_s = float(original.interrupted["at_s"]) if original.interrupted else None  # stopped by a signal
    with tempfile.TemporaryDirectory(prefix="agorp-replay-") as tmp:
        result = run_scenario(
            scenario,
            scenario_text=original.scenario_text,
            out_dir=Path(tmp),
            controller=meta["controller"],
            seed=int(meta["seed"]),
            duration_s=at_s if at_s is not None else float(meta["duration_s"]),
            perception=meta.get("perception_override") or None,
            shield=meta.get("shield") if meta.get("shield") in SHIELDS else None,
            progress=progress,
            allow_blind_spots=True,  # reproduce what ran: its coverage was judged when it did
        )
        replayed = read_run_log(result.log_path)
    difference = _first_difference(original.messages, replayed.messages)
    return ReplayReport(Path(log_path), len(original.messages), difference is None, difference, at_s)
