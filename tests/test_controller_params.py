"""controller.params and --set: the loop's settings from a scenario or the command line, validated
by `LoopParams` itself, a bad value in one line, and replayed as run."""

import dataclasses
import textwrap
from pathlib import Path

import pytest

from control.cli import main
from control.closed_loop import make_controller
from control.loop_params import LoopParams
from control.replay import replay_run_log
from control.runlog import read_run_log
from control.runner import run_scenario
from control.scenario import ScenarioError, load_scenario, parse_scenario, with_settings
from control.scenario.build import build_world

SCENARIO = textwrap.dedent("""\
    format_version: 1
    name: tuned
    seed: 0
    duration_s: 0.5
    robot:
      task: {pick_m: [0.45, -0.35, 0.05], place_m: [0.45, 0.35, 0.05], cycles: 1}
    controller:
      params: {creep_speed_mps: 0.05, ssm: {reaction_time_s: 0.2}}
    humans:
      - name: op
        start: {xy_m: [1.3, 0.0]}
        motion:
          - {intention: idle, duration_s: 0.5}
    """)


def test_a_scenario_sets_the_loop_params_and_keeps_the_other_defaults():
    world = build_world(parse_scenario(SCENARIO, "tuned.yaml"))
    expected = dataclasses.replace(
        LoopParams(), creep_speed_mps=0.05, ssm=dataclasses.replace(LoopParams().ssm, reaction_time_s=0.2)
    )
    assert world.loop_params == expected
    controller = make_controller("safe", world, 1.0 / 30.0)
    assert controller.params == expected


@pytest.mark.parametrize(
    ("params", "field", "reason"),
    [
        ("{creep_speed_mps: -1.0}", "controller.params.creep_speed_mps", "greater than 0 (got -1.0)"),
        ("{creep_speed_mps: fast}", "controller.params.creep_speed_mps", "valid number"),
        ("{max_ssm_pairs: 2.5}", "controller.params.max_ssm_pairs", "valid integer"),
        ("{creep_sped_mps: 0.05}", "controller.params.creep_sped_mps", "unknown field"),
        ("{ssm: {reaction_time_s: -0.1}}", "controller.params.ssm.reaction_time_s", "(got -0.1)"),
    ],
)
def test_a_bad_param_is_one_line_naming_it(params, field, reason):
    text = SCENARIO.replace("{creep_speed_mps: 0.05, ssm: {reaction_time_s: 0.2}}", params)
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, "tuned.yaml")
    message = str(info.value)
    assert info.value.field == field and reason in message and "\n" not in message


def test_settings_override_any_field_and_are_validated():
    scenario = parse_scenario(SCENARIO, "tuned.yaml")
    settings = ["controller.params.creep_speed_mps=0.08", "humans.0.start.xy_m=[1.4, 0.1]"]
    tuned = with_settings(scenario, settings)
    assert tuned.controller.params == {"creep_speed_mps": 0.08, "ssm": {"reaction_time_s": 0.2}}
    assert tuned.humans[0].start.xy_m == [1.4, 0.1]
    bad = {
        "controller.params.creep_speed_mps=0": "controller.params.creep_speed_mps",
        "controller.rate_hz": None,  # no '='
        "humans.3.name=x": "humans.3",
        "controller.rate_hz.x=1": "controller.rate_hz.x",
    }
    for setting, field in bad.items():
        with pytest.raises(ScenarioError) as info:
            with_settings(scenario, [setting])
        assert info.value.field == field and "(--set)" in str(info.value)
    for setting in ("controller.rate_hz=[", "humans.\u00b2=1", "a..b=1", "humans.-1.name=x"):
        with pytest.raises(ScenarioError) as info:
            with_settings(scenario, [setting])
        assert "\n" not in str(info.value), setting


@pytest.mark.slow
def test_the_cli_set_runs_logs_and_replays_identically(tmp_path, capsys):
    scenario = tmp_path / "tuned.yaml"
    scenario.write_text(SCENARIO)
    out = tmp_path / "run"
    setting = "controller.params.creep_speed_mps=0.07"
    assert main(["run", str(scenario), "--out", str(out), "--set", setting, "--no-progress"]) == 0
    assert read_run_log(out / "run.mcap").metadata["settings"] == f'["{setting}"]'
    assert replay_run_log(out / "run.mcap").identical
    capsys.readouterr()
    bad_setting = "controller.params.creep_speed_mps=-1"
    bad = ["run", str(scenario), "--out", str(tmp_path / "bad"), "--set", bad_setting]
    assert main(bad) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "controller.params.creep_speed_mps: Input should be greater than 0" in err
    assert not (tmp_path / "bad").exists()


def test_an_explicit_argument_wins_over_a_setting_of_its_field(tmp_path):
    scenario = parse_scenario(SCENARIO, "tuned.yaml")
    result = run_scenario(
        scenario, scenario_text=SCENARIO, out_dir=tmp_path, duration_s=0.1, settings=["duration_s=0.3"],
        progress=False, write_log=False,
    )  # fmt: skip
    assert result.metrics["sim_duration_s"] == pytest.approx(0.1)


def test_every_bundled_scenario_still_has_the_default_params():
    for name in ("handover", "walk_by"):
        assert build_world(load_scenario(name)).loop_params == LoopParams()


def test_every_loop_param_is_documented():
    """Each LoopParams field can be set, so docs/scenario-format.md lists each."""
    doc = (Path(__file__).parents[1] / "docs" / "scenario-format.md").read_text()
    for f in dataclasses.fields(LoopParams):
        assert f"`{f.name}`" in doc, f"docs/scenario-format.md does not document controller.params.{f.name}"
