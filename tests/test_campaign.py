"""Randomized campaigns (`agorp campaign`): the distribution, the engines, resuming."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from control.campaign import CampaignError, run_campaign
from control.campaign.distribution import draw_scenario
from control.campaign.runs import accepted_scenario
from control.campaign.summary import wilson_interval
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
