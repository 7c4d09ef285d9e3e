"""Where a campaign's jobs run: `local` (a process pool on this machine) or `ray` (Ray tasks, on an
embedded local Ray by default, or on the cluster at `address`). Both run the same pure job
(`control.campaign.runs.run_job`), so the metrics do not depend on the engine; results come back
in completion order and are sorted by index by the caller.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed

from control.campaign.runs import JobSpec, run_job

__all__ = ["ENGINES", "run_jobs"]

ENGINES = ("local", "ray")


def _local(jobs: list[JobSpec], workers: int, address: str | None) -> Iterator[dict]:
    if address is not None:
        raise ValueError("--address joins a Ray cluster: it needs --engine ray")
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_job, job) for job in jobs]
        for future in as_completed(futures):
            yield future.result()


def _ray(jobs: list[JobSpec], workers: int, address: str | None) -> Iterator[dict]:
    import ray

    os.environ.setdefault("RAY_ACCEPT_CLUSTER_RESOURCES", "1")
    started = not ray.is_initialized()
    if started:
        if address is None:  # an embedded local Ray with `workers` CPUs, no dashboard
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, configure_logging=False)
        else:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
    try:
        remote = ray.remote(num_cpus=1, max_retries=2)(run_job)
        pending = [remote.remote(job) for job in jobs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        if started:
            ray.shutdown()


def run_jobs(engine: str, jobs: list[JobSpec], workers: int, address: str | None = None) -> Iterator[dict]:
    """Run `jobs` on `engine` with `workers` parallel processes; yields each job's result."""
    engines: dict[str, Callable] = {"local": _local, "ray": _ray}
    if engine not in engines:
        raise ValueError(f"engine {engine!r}: choose one of {', '.join(ENGINES)}")
    if not jobs:
        return iter(())
    return engines[engine](jobs, workers, address)
