"""`agorp compare`: run scenarios under several controllers and seeds, and tabulate the outcome.

One row per scenario and controller, aggregated over the seeds: the worst case for safety
(most contacts, smallest separation, longest SSM violation) and the mean for the task.
"""

from __future__ import annotations

import statistics
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from control.runner import run_scenario
from control.scenario import load_scenario, resolve_scenario_path

__all__ = ["ComparisonRow", "compare", "format_table"]


@dataclass(frozen=True)
class ComparisonRow:
    scenario: str
    controller: str
    perception: str  # the source the controller was told about the people by
    seeds: tuple[int, ...]
    contacts: int  # worst seed: contacts faster than 0.1 m/s at the contact point
    contacts_any_speed: int  # worst seed
    unsafe_contacts: int  # worst seed: faster toward the person than the touched region permits
    pfl_violation_s: float  # longest over the seeds
    min_separation_m: float  # smallest over the seeds
    ssm_violation_s: float  # longest over the seeds
    protective_stops: int  # most over the seeds
    tasks_completed: str  # e.g. "2/2" (worst seed)
    task_completion_s: float | None  # mean over the seeds; None if any seed did not finish
    reaction_lead_s: float | None  # mean over the seeds' hand entries the robot yielded for; None: none
    yield_misses: int  # hand entries over the seeds the robot did not yield for (lead null)


def compare(
    scenarios: list[str],
    controllers: list[str],
    seeds: list[int] | None = None,
    progress: bool = False,
    perception: list[str] | None = None,
    shields: list[str] | None = None,
    allow_blind_spots: bool = False,
    settings: Sequence[str] = (),
) -> list[ComparisonRow]:
    """Run every scenario x controller (x shield, for `safe`) x perception source x seed (no logs)
    and aggregate per scenario x controller x shield x source. `seeds=None` uses each scenario's
    own seed; `perception=None` each scenario's own source (else each source in the list overrides
    it); `shields=None` each scenario's own shield; `allow_blind_spots` and `settings` (``KEY=VALUE``
    scenario settings for every run) as `run_scenario`'s."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="agorp-compare-") as tmp:
        for name in scenarios:
            path = resolve_scenario_path(name)
            scenario = load_scenario(path)
            text = path.read_text(encoding="utf-8")
            variants = [
                (c, sh, p)
                for c in controllers
                for sh in (shields or [None] if c == "safe" else [None])
                for p in (perception or [None])
            ]
            for controller, shield, source in variants:
                runs = []
                for seed in seeds or [scenario.seed]:
                    result = run_scenario(
                        scenario,
                        scenario_text=text,
                        out_dir=Path(tmp) / "run",
                        controller=controller,
                        seed=seed,
                        perception=source,
                        shield=shield,
                        progress=progress,
                        write_log=False,
                        settings=settings,
                        allow_blind_spots=allow_blind_spots,
                    )
                    if result.metrics.get("interrupted_by"):
                        raise KeyboardInterrupt  # a signal stops the whole comparison
                    runs.append(result.metrics)
                done = [m["task_completion_s"] for m in runs]
                leads = [lead for m in runs for lead in m["reaction_lead_s"]]
                yielded = [lead for lead in leads if lead is not None]
                worst_tasks = min(runs, key=lambda m: m["tasks_completed"])
                rows.append(
                    ComparisonRow(
                        scenario=scenario.name,
                        controller=controller + (f" ({runs[0]['shield']})" if runs[0]["shield"] else ""),
                        perception=source or scenario.perception.source,
                        seeds=tuple(m["seed"] for m in runs),
                        contacts=max(m["collisions_above_0p1_mps"] for m in runs),
                        contacts_any_speed=max(m["collisions"] for m in runs),
                        unsafe_contacts=max(m["unsafe_contacts"] for m in runs),
                        pfl_violation_s=max(m["pfl_violation_s"] for m in runs),
                        min_separation_m=min(m["min_separation_m"] for m in runs),
                        ssm_violation_s=max(m["ssm_violation_s"] for m in runs),
                        protective_stops=max(m["protective_stops"] for m in runs),
                        tasks_completed=f"{worst_tasks['tasks_completed']}/{worst_tasks['tasks_required']}",
                        task_completion_s=None if None in done else statistics.fmean(done),
                        reaction_lead_s=statistics.fmean(yielded) if yielded else None,
                        yield_misses=len(leads) - len(yielded),
                    )
                )
    return rows


def format_table(rows: list[ComparisonRow]) -> str:
    """A markdown table of the rows."""
    lines = [
        "| scenario | controller | perception | seeds | contacts >0.1 m/s (any) | unsafe contacts | "
        "min separation [m] | SSM violation [s] | PFL violation [s] | protective stops | tasks | "
        "task completion [s] | reaction lead [s] (missed) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        completion = "not finished" if r.task_completion_s is None else f"{r.task_completion_s:.2f}"
        lead = "–" if r.reaction_lead_s is None else f"{r.reaction_lead_s:.2f}"
        lines.append(
            f"| {r.scenario} | {r.controller} | {r.perception} | {len(r.seeds)} | {r.contacts} "
            f"({r.contacts_any_speed}) | {r.unsafe_contacts} | {r.min_separation_m:.3f} | "
            f"{r.ssm_violation_s:.2f} | {r.pfl_violation_s:.2f} | "
            f"{r.protective_stops} | {r.tasks_completed} | {completion} | {lead} ({r.yield_misses}) |"
        )
    return "\n".join(lines)
