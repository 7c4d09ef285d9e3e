"""A campaign's aggregates per controller, with 95 % confidence intervals, its runs ranked by
minimum SSM margin, and the runs that fall short of their controller's target.

Per controller: runs; runs with an unsafe contact (Wilson score interval of the rate); unsafe
contacts, collisions and protective stops in total; SSM and PFL violation time (mean with a
percentile bootstrap interval, and the worst run); tasks completed; task time against `nominal`
on the same scenario (the mean of the ratio over the runs both finished, bootstrap interval).
The bootstrap is seeded by the campaign seed. Times [s], distances [m].

A run's target follows from its shield (``metrics.json``'s ``shield``): no unsafe contact, and
0.00 s of PFL violation under ``pfl`` or of SSM violation under ``ssm``. `nominal` (no shield) is
the reference and has none.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "REFERENCE_CONTROLLER",
    "SUMMARY_FILE",
    "format_shortfalls",
    "format_summary",
    "shortfall",
    "summarise",
    "task_time_ratio",
    "wilson_interval",
]

REFERENCE_CONTROLLER = "nominal"
SUMMARY_FILE = "summary.json"
_Z95 = 1.959963984540054
_BOOTSTRAP = 2000
WORST_RUNS = 20


def wilson_interval(successes: int, n: int) -> tuple[float, float]:
    """95 % Wilson score interval of a binomial rate (0, 0 for n = 0)."""
    if n == 0:
        return 0.0, 0.0
    p = successes / n
    centre = (p + _Z95**2 / (2 * n)) / (1 + _Z95**2 / n)
    half = _Z95 * math.sqrt(p * (1 - p) / n + _Z95**2 / (4 * n * n)) / (1 + _Z95**2 / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _mean_interval(values: list[float], rng: np.random.Generator) -> dict:
    if not values:
        return {"mean": None, "ci95": None, "n": 0}
    x = np.asarray(values, dtype=float)
    means = x[rng.integers(0, len(x), (_BOOTSTRAP, len(x)))].mean(axis=1)
    ci95 = [float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))]
    return {"mean": float(x.mean()), "ci95": ci95, "n": len(x)}


def _margin(m: dict) -> float:
    """The run's smallest SSM margin [m]; +inf where nobody came near (no margin measured)."""
    return math.inf if m["min_ssm_margin_m"] is None else m["min_ssm_margin_m"]


def shortfall(m: dict) -> list[str]:
    """What run metrics `m` miss of their controller's target (module docstring): [] if nothing."""
    missed = []
    if m["unsafe_contacts"]:
        missed.append(f"{m['unsafe_contacts']} unsafe contacts")
    violation = {"pfl": "pfl_violation_s", "ssm": "ssm_violation_s"}.get(m.get("shield"))
    if violation is not None and m[violation] > 0.0:
        missed.append(f"{violation.split('_')[0].upper()} violation {m[violation]:.2f} s")
    return missed


def _finished(m: dict) -> bool:
    return m["tasks_completed"] >= m["tasks_required"] and m["task_completion_s"] is not None


def task_time_ratio(m: dict, reference: dict) -> float | None:
    """A run's task time over the reference run's on the same scenario; None unless both finished."""
    if not (_finished(m) and _finished(reference)):
        return None
    return m["task_completion_s"] / reference["task_completion_s"]


def summarise(results: list[dict], controllers: tuple[str, ...], seed: int) -> dict:
    """`results`: the jobs' results (`run_job`), any order."""
    results = sorted(results, key=lambda r: r["index"])
    rng = np.random.default_rng(seed)
    per_controller = {}
    for name in controllers:
        rows = [(r["index"], r["metrics"][name]) for r in results]
        n = len(rows)
        unsafe_runs = sum(m["unsafe_contacts"] > 0 for _, m in rows)
        ratios = [
            task_time_ratio(m, r["metrics"][REFERENCE_CONTROLLER])
            for r, (_, m) in zip(results, rows, strict=True)
        ]
        ratios = [x for x in ratios if x is not None]
        ranked = sorted(rows, key=lambda row: (_margin(row[1]), row[0]))
        per_controller[name] = {
            "runs": n,
            "runs_with_unsafe_contact": unsafe_runs,
            "unsafe_contact_rate_ci95": list(wilson_interval(unsafe_runs, n)),
            "unsafe_contacts": sum(m["unsafe_contacts"] for _, m in rows),
            "collisions": sum(m["collisions"] for _, m in rows),
            "ssm_violation_s": {**_mean_interval([m["ssm_violation_s"] for _, m in rows], rng),
                                "max": max((m["ssm_violation_s"] for _, m in rows), default=0.0)},
            "pfl_violation_s": {**_mean_interval([m["pfl_violation_s"] for _, m in rows], rng),
                                "max": max((m["pfl_violation_s"] for _, m in rows), default=0.0)},
            "protective_stops": sum(m["protective_stops"] for _, m in rows),
            "runs_finished": sum(_finished(m) for _, m in rows),
            "task_time_vs_nominal": _mean_interval(ratios, rng),
            "short_of_target": [
                {"index": i, "missed": missed, "min_ssm_margin_m": m["min_ssm_margin_m"]}
                for i, m in rows
                if (missed := shortfall(m))
            ],
            "worst_by_ssm_margin": [
                {
                    "index": i,
                    "min_ssm_margin_m": m["min_ssm_margin_m"],
                    "ssm_violation_s": m["ssm_violation_s"],
                    "pfl_violation_s": m["pfl_violation_s"],
                    "unsafe_contacts": m["unsafe_contacts"],
                    "protective_stops": m["protective_stops"],
                }
                for i, m in ranked[:WORST_RUNS]
            ],
        }  # fmt: skip
    return {
        "seed": seed, "runs": len(results), "controllers": list(controllers), "per_controller": per_controller
    }  # fmt: skip


def format_summary(summary: dict) -> str:
    """The summary's per-controller table (Markdown)."""
    lines = [
        "| controller | runs | unsafe contacts (runs; 95 % CI of the rate) | collisions "
        "| SSM violation [s] mean (max) | PFL violation [s] mean (max) | protective stops | finished "
        "| task time / nominal (95 % CI) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, c in summary["per_controller"].items():
        lo, hi = c["unsafe_contact_rate_ci95"]
        r = c["task_time_vs_nominal"]
        ratio = f"{r['mean']:.3f} ({r['ci95'][0]:.3f}-{r['ci95'][1]:.3f}, n={r['n']})" if r["n"] else "–"
        ssm, pfl = c["ssm_violation_s"], c["pfl_violation_s"]
        lines.append(
            f"| {name} | {c['runs']} | {c['unsafe_contacts']} ({c['runs_with_unsafe_contact']}; "
            f"{lo:.3f}-{hi:.3f}) | {c['collisions']} | {ssm['mean']:.3f} ({ssm['max']:.2f}) "
            f"| {pfl['mean']:.3f} ({pfl['max']:.2f}) | {c['protective_stops']} "
            f"| {c['runs_finished']}/{c['runs']} | {ratio} |"
        )
    return "\n".join(lines)


def format_shortfalls(summary: dict, shown: int = 12) -> str:
    """One line per controller with a target: how many runs fall short of it, and the first `shown`."""
    lines = []
    for name, c in summary["per_controller"].items():
        if name == REFERENCE_CONTROLLER or "short_of_target" not in c:
            continue
        short = c["short_of_target"]
        listed = ", ".join(f"{r['index']:05d} ({'; '.join(r['missed'])})" for r in short[:shown])
        more = f", and {len(short) - shown} more" if len(short) > shown else ""
        lines.append(
            f"{name}: {len(short)} of {c['runs']} runs short of the target"
            + (f": {listed}{more}" if short else "")
        )
    return "\n".join(lines)
