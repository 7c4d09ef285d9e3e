"""One campaign job: draw scenario `index` of campaign `seed` until the scenario checks accept it,
write it next to its results, and run it with each controller (`control.runner.run_scenario`).

Folder of a job: ``DIR/runs/NNNNN/scenario.yaml`` (with ``draw.json``: which draw was accepted)
and ``DIR/runs/NNNNN/<controller>/metrics.json``
(and ``run.mcap`` with `logs`). A controller whose metrics file exists is not run again, so an
interrupted campaign resumes where it stopped.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import yaml

from agorp.files import write_text_atomically
from control.campaign.distribution import draw_scenario

__all__ = [
    "MAX_ATTEMPTS",
    "SCENARIO_FILE",
    "CampaignError",
    "JobSpec",
    "accepted_scenario",
    "complete",
    "metrics_path",
    "run_controller",
    "run_dir",
    "run_job",
]

MAX_ATTEMPTS = 100
SCENARIO_FILE = "scenario.yaml"  # each run folder's scenario


class CampaignError(Exception):
    """A campaign that cannot go on; `str()` says why."""


@dataclass(frozen=True)
class JobSpec:
    """What one job needs (picklable, for the engines): the campaign `seed`, the scenario `index`,
    the `controllers` ("safe", "safe:ssm" for the SSM shield, "ssm-stop", "nominal"), the
    campaign folder `out_dir` and whether to keep run logs."""

    seed: int
    index: int
    controllers: tuple[str, ...]
    out_dir: str
    logs: bool = False


def run_dir(out_dir: Path | str, index: int) -> Path:
    return Path(out_dir) / "runs" / f"{index:05d}"


def accepted_scenario(seed: int, index: int) -> tuple[str, int]:
    """(YAML text, attempt) of the first draw of scenario `index` that the scenario checks
    (`build_world`, the camera's coverage) accept."""
    from control.coverage import require_coverage
    from control.scenario.build import build_world
    from control.scenario.loader import ScenarioError, parse_scenario

    reasons = []
    for attempt in range(MAX_ATTEMPTS):
        text = yaml.safe_dump(
            draw_scenario(seed, index, attempt), sort_keys=False, default_flow_style=None, width=110
        )
        try:
            scenario = parse_scenario(text, f"campaign {seed} scenario {index}")
            world = build_world(scenario)
            require_coverage(world, 1.0 / scenario.controller.rate_hz, allow_blind_spots=False)
        except ScenarioError as e:
            reasons.append(str(e))
            continue
        return text, attempt
    raise CampaignError(
        f"campaign {seed}: scenario {index}: no accepted draw in {MAX_ATTEMPTS} attempts "
        f"(the last refused: {reasons[-1]})"
    )


def metrics_path(out_dir: Path | str, index: int, controller: str) -> Path:
    """Where scenario `index`'s run with `controller` ("safe:ssm" in folder "safe_ssm") keeps its
    metrics."""
    return run_dir(out_dir, index) / controller.replace(":", "_") / "metrics.json"


def run_controller(scenario, text: str, controller: str, out_dir: Path, *, logs: bool) -> None:
    """Run `scenario` (YAML `text`) with a campaign controller name into `out_dir`."""
    from control.runner import run_scenario

    kind, _, shield = controller.partition(":")
    run_scenario(
        scenario, scenario_text=text, out_dir=out_dir, controller=kind, shield=shield or None,
        progress=False, write_log=logs,
    )  # fmt: skip


def complete(metrics_path: Path) -> bool:
    """A run that finished: its metrics exist and no signal cut it short."""
    if not metrics_path.exists():
        return False
    return "interrupted_by" not in json.loads(metrics_path.read_text(encoding="utf-8"))


def run_job(job: JobSpec) -> dict:
    """Run one job (module docstring); returns {"index", "attempt", "metrics": {controller: dict},
    "ran": the controllers run in this call}."""
    from control.scenario.loader import parse_scenario

    folder = run_dir(job.out_dir, job.index)
    folder.mkdir(parents=True, exist_ok=True)
    scenario_path, draw_path = folder / SCENARIO_FILE, folder / "draw.json"
    if scenario_path.exists() and draw_path.exists():
        text = scenario_path.read_text(encoding="utf-8")
        attempt = json.loads(draw_path.read_text(encoding="utf-8"))["attempt"]
    else:
        text, attempt = accepted_scenario(job.seed, job.index)
        write_text_atomically(scenario_path, text)
        draw = {"seed": job.seed, "index": job.index, "attempt": attempt}
        write_text_atomically(draw_path, json.dumps(draw) + "\n")
    scenario = parse_scenario(text, scenario_path)
    metrics, ran = {}, []
    for name in job.controllers:
        path = metrics_path(job.out_dir, job.index, name)
        if not complete(path):
            ran.append(name)
            run_controller(scenario, text, name, path.parent, logs=job.logs)
        metrics[name] = json.loads(path.read_text(encoding="utf-8"))
    return {"index": job.index, "attempt": attempt, "metrics": metrics, "ran": ran}
