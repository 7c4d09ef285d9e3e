"""Randomized safety campaigns: N scenarios from a seeded distribution
(`control.campaign.distribution`), each run with every controller asked for and with `nominal`
as the task-time reference, on a local process pool or on Ray (`control.campaign.engine`), then
aggregated (`control.campaign.summary`).

``DIR/campaign.json`` holds the campaign's parameters; ``DIR/runs/NNNNN/`` each scenario and its
results (`control.campaign.runs`); ``DIR/summary.json`` the aggregates. Run again with the same
parameters, a campaign resumes: finished runs are read, not re-run. Every run is reproducible
from (seed, index): ``agorp run DIR/runs/NNNNN/scenario.yaml --controller C``.
"""

from __future__ import annotations

import json
from pathlib import Path

from tqdm import tqdm

from agorp.files import write_text_atomically
from control.campaign.engine import ENGINES, run_jobs
from control.campaign.runs import CampaignError, JobSpec, complete, metrics_path
from control.campaign.summary import REFERENCE_CONTROLLER, SUMMARY_FILE, summarise

__all__ = ["CONTROLLER_CHOICES", "ENGINES", "CampaignError", "run_campaign"]

CONTROLLER_CHOICES = ("safe", "safe:ssm", "ssm-stop", "nominal")  # safe:ssm: the SSM shield


def _parameters(out_dir: Path, n: int, seed: int, controllers: tuple[str, ...]) -> None:
    """Write the campaign's parameters, or check them against an earlier sitting's."""
    path = out_dir / "campaign.json"
    wanted = {"seed": seed, "controllers": list(controllers)}
    if path.exists():
        earlier = json.loads(path.read_text(encoding="utf-8"))
        if {k: earlier.get(k) for k in wanted} != wanted:
            raise CampaignError(
                f"{out_dir}: holds campaign {earlier.get('seed')} with controllers "
                f"{earlier.get('controllers')}, not {seed} with {list(controllers)}: choose another --out"
            )
        n = max(n, int(earlier.get("n", n)))
    write_text_atomically(path, json.dumps({**wanted, "n": n}, indent=2) + "\n")


def _finished(out_dir: Path, index: int, controllers: tuple[str, ...]) -> dict | None:
    metrics = {}
    for name in controllers:
        path = metrics_path(out_dir, index, name)
        if not complete(path):
            return None
        metrics[name] = json.loads(path.read_text(encoding="utf-8"))
    return {"index": index, "metrics": metrics}


def run_campaign(
    *,
    n: int,
    seed: int,
    controllers: tuple[str, ...],
    engine: str,
    out_dir: Path,
    workers: int = 2,
    address: str | None = None,
    logs: bool = False,
    progress: bool = True,
) -> dict:
    """Run (or resume) the campaign; returns and writes its summary (module docstring)."""
    unknown = [c for c in controllers if c not in CONTROLLER_CHOICES]
    if unknown:
        raise CampaignError(f"controllers {unknown}: choose from {', '.join(CONTROLLER_CHOICES)}")
    wanted = tuple(dict.fromkeys([*controllers, REFERENCE_CONTROLLER]))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    _parameters(out_dir, n, seed, wanted)
    results, jobs = [], []
    for index in range(n):
        done = _finished(out_dir, index, wanted)
        if done is None:
            jobs.append(JobSpec(seed, index, wanted, str(out_dir), logs))
        else:
            results.append(done)
    bar = tqdm(total=n, initial=len(results), desc=f"campaign {seed}", unit="scenario", disable=not progress)
    with bar:
        for result in run_jobs(engine, jobs, workers, address):
            results.append(result)
            bar.update(1)
    summary = summarise(results, wanted, seed)
    summary["engine"] = engine
    summary["executed_runs"] = sum(len(r.get("ran", ())) for r in results)  # in this sitting
    write_text_atomically(out_dir / SUMMARY_FILE, json.dumps(summary, indent=2) + "\n")
    return summary
