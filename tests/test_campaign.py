"""Randomized campaigns (`agorp campaign`): the distribution, the engines, resuming."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from control.campaign import CampaignError, run_campaign
from control.campaign.distribution import draw_scenario
from control.campaign.runs import accepted_scenario
from control.campaign.summary import format_shortfalls, shortfall, summarise, wilson_interval
from control.cli import main
from control.scenario.loader import parse_scenario

WALL_CLOCK = {"wall_time_s", "realtime_factor"}


def _metrics(folder: Path) -> dict:
    runs = {}
    for path in sorted(folder.glob("runs/*/*/metrics.json")):
        metrics = json.loads(path.read_text())
        runs[str(path.relative_to(folder))] = {k: v for k, v in metrics.items() if k not in WALL_CLOCK}
    return runs


@pytest.mark.slow
def test_a_draw_depends_on_seed_and_index_alone_and_covers_the_distribution():
    assert draw_scenario(5, 3) == draw_scenario(5, 3)
    assert draw_scenario(5, 3) != draw_scenario(5, 4) != draw_scenario(6, 4)
    docs = [draw_scenario(11, i) for i in range(200)]
    people = [len(d["humans"]) for d in docs]
    assert set(people) == {0, 1, 2, 3}
    intentions = {s["intention"] for d in docs for h in d["humans"] for s in h["motion"]}
    assert len(intentions) == 12
    kinds = {f["kind"] for d in docs for f in d["perception"]["faults"]}
    assert kinds == {"dropout", "latency", "noise", "ghost", "nonfinite", "frozen"}
    speeds = [s["speed_mps"] for d in docs for h in d["humans"] for s in h["motion"] if "speed_mps" in s]
    assert max(speeds) <= 2.0 and max(speeds) > 1.8  # up to ISO 13855's hand speed
    text, attempt = accepted_scenario(11, 0)
    assert (text, attempt) == accepted_scenario(11, 0)
    assert parse_scenario(text, "x").name == "campaign_11_00000"
    assert yaml.safe_load(text) == draw_scenario(11, 0, attempt)


def test_wilson_interval():
    lo, hi = wilson_interval(0, 1000)
    assert lo == pytest.approx(0.0, abs=1e-12) and hi == pytest.approx(0.00383, abs=1e-5)
    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4) and hi == pytest.approx(0.5962, abs=1e-4)


def _run_metrics(shield, unsafe=0, pfl_s=0.0, ssm_s=0.0) -> dict:
    return {
        "shield": shield, "unsafe_contacts": unsafe, "pfl_violation_s": pfl_s, "ssm_violation_s": ssm_s,
        "collisions": 0, "protective_stops": 0, "min_ssm_margin_m": 0.1, "tasks_completed": 1,
        "tasks_required": 1, "task_completion_s": 10.0,
    }  # fmt: skip


def test_a_run_falls_short_of_the_target_of_its_own_shield():
    assert shortfall(_run_metrics("pfl", ssm_s=2.0)) == []  # PFL may move within S_p
    assert shortfall(_run_metrics("pfl", pfl_s=0.0333)) == ["PFL violation 0.03 s"]
    assert shortfall(_run_metrics("ssm", pfl_s=0.1)) == []
    assert shortfall(_run_metrics("ssm", unsafe=1, ssm_s=0.1)) == [
        "1 unsafe contacts",
        "SSM violation 0.10 s",
    ]
    assert shortfall(_run_metrics(None, unsafe=3, pfl_s=1.0, ssm_s=1.0)) == ["3 unsafe contacts"]
    results = [
        {"index": i, "metrics": {"safe": _run_metrics("pfl", pfl_s=p), "nominal": _run_metrics(None)}}
        for i, p in enumerate((0.0, 0.0333, 0.0, 0.0667))
    ]
    summary = summarise(results, ("safe", "nominal"), seed=1)
    assert [r["index"] for r in summary["per_controller"]["safe"]["short_of_target"]] == [1, 3]
    assert format_shortfalls(summary, shown=1) == (
        "safe: 2 of 4 runs short of the target: 00001 (PFL violation 0.03 s), and 1 more"
    )


@pytest.mark.slow
def test_local_and_ray_give_the_same_metrics_and_a_campaign_resumes(tmp_path: Path):
    kw = dict(n=2, seed=3, controllers=("safe",), workers=2, progress=False)
    local = run_campaign(engine="local", out_dir=tmp_path / "local", **kw)
    ray = run_campaign(engine="ray", out_dir=tmp_path / "ray", **kw)
    runs = _metrics(tmp_path / "local")
    assert len(runs) == 4  # 2 scenarios x (safe, nominal)
    assert runs == _metrics(tmp_path / "ray")
    assert local["per_controller"] == ray["per_controller"]
    # an interrupted campaign: one run's results missing, one cut short by a signal
    (tmp_path / "local/runs/00001/safe/metrics.json").unlink()
    cut = tmp_path / "local/runs/00000/nominal/metrics.json"
    cut.write_text(json.dumps({**json.loads(cut.read_text()), "interrupted_by": "SIGINT"}))
    resumed = run_campaign(engine="local", out_dir=tmp_path / "local", **kw)
    assert resumed["executed_runs"] == 2 and resumed["per_controller"] == local["per_controller"]
    assert local["executed_runs"] == 4
    assert _metrics(tmp_path / "local") == runs


def test_a_folder_of_another_campaign_is_refused(tmp_path: Path, capsys):
    earlier = {"seed": 1, "controllers": ["safe", "nominal"], "n": 5}
    (tmp_path / "campaign.json").write_text(json.dumps(earlier))
    with pytest.raises(CampaignError, match="holds campaign 1 with controllers"):
        run_campaign(n=1, seed=2, controllers=("safe",), engine="local", out_dir=tmp_path, progress=False)
    assert main(["campaign", "--n", "0", "--seed", "1", "--out", str(tmp_path / "x")]) == 2
    assert "--n and --workers must be at least 1" in capsys.readouterr().err
