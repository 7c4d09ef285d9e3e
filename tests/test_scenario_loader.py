"""Scenario files: bundled ones load and build; every kind of bad file gets one clear line."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from control.scenario import DEFAULT_SCENARIO, ScenarioError, bundled_scenarios, load_scenario
from control.scenario.build import build_world

GOOD = textwrap.dedent("""\
    format_version: 1
    name: tiny
    seed: 0
    duration_s: 1.0
    robot:
      task: {pick_m: [0.45, -0.35, 0.05], place_m: [0.45, 0.35, 0.05], cycles: 1}
    humans:
      - name: op
        start: {xy_m: [1.1, 0.0]}
        motion:
          - {intention: idle, duration_s: 1.0}
    """)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    return path


def test_bundled_scenarios_load_and_build():
    bundled = bundled_scenarios()
    assert len(bundled) >= 6 and DEFAULT_SCENARIO in bundled
    for name, path in bundled.items():
        scenario = load_scenario(path)
        assert scenario.name == name, f"{path}: name field must match the file name"
        world = build_world(scenario)
        assert set(world.motions) == {h.name for h in scenario.humans}


def test_good_minimal_file_loads(tmp_path):
    assert load_scenario(_write(tmp_path, GOOD)).humans[0].height_m == 1.75


@pytest.mark.parametrize(
    ("edit", "field", "reason"),
    [
        (("seed: 0", "seed: zero"), "seed", "valid integer"),
        (("duration_s: 1.0", "duration_s: -1.0"), "duration_s", "greater than 0"),
        (("name: tiny", "name: tiny\nspeed: 3"), "speed", "Extra inputs"),
        (
            ("intention: idle", "intention: dance"),
            "humans[0].motion[0].intention",
            "unknown intention 'dance'",
        ),
        (
            ("{intention: idle, duration_s: 1.0}", "{intention: idle, target_m: [0.5, 0.0, 0.1]}"),
            "humans[0].motion[0].target_m",
            "is not used by IDLE",
        ),
        (
            ("{intention: idle, duration_s: 1.0}", "{intention: reach}"),
            "humans[0].motion[0].target_m",
            "required",
        ),
        (("format_version: 1", "format_version: 2"), "format_version", "reads format_version 1"),
        (("pick_m: [0.45, -0.35, 0.05]", "pick_m: [0.45, -0.35]"), "robot.task.pick_m", "at least 3"),
        (("pick_m: [0.45, -0.35, 0.05]", "pick_m: [3.0, 0.0, 0.05]"), "robot.task", "IK did not converge"),
        (
            ("humans:", "cameras: [{name: c, position_m: [0, 0, 1], look_at_m: [0, 0, 1]}]\nhumans:"),
            "cameras[0].look_at_m",
            "must differ",
        ),
    ],
)
def test_bad_field_is_named(tmp_path, edit, field, reason):
    old, new = edit
    assert old in GOOD
    path = _write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ScenarioError) as info:
        build_world(load_scenario(path))
    message = str(info.value)
    assert message.startswith(f"{path}: {field}: "), message
    assert reason in message
    assert "\n" not in message


def test_perception_latency_from_a_budget_file(tmp_path):
    """`perception.budget`: the latency is the budget's perception_latency_s (the shipped Orin
    estimate for "orin"); a missing file or a budget together with latency_s is named."""
    from agorp.budget import ORIN_PAPER_BUDGET, load_budget

    orin = load_budget(ORIN_PAPER_BUDGET).perception_latency_s
    text = GOOD.replace("format_version: 1", "format_version: 1\nperception: {budget: orin}", 1)
    assert load_scenario(_write(tmp_path, text)).perception.latency_s == orin
    missing = tmp_path / "none.json"
    path = _write(tmp_path, GOOD + f"perception: {{budget: {missing}}}\n")
    with pytest.raises(ScenarioError, match=f"perception: {missing}: budget file not found"):
        load_scenario(path)
    path = _write(tmp_path, GOOD + "perception: {budget: orin, latency_s: 0.2}\n")
    with pytest.raises(ScenarioError, match="perception: budget: give either latency_s or budget"):
        load_scenario(path)


def test_yaml_syntax_error_names_line(tmp_path):
    path = _write(tmp_path, GOOD.replace("seed: 0", "seed: [0"))
    with pytest.raises(ScenarioError, match=r"line \d+, column \d+: YAML syntax error"):
        load_scenario(path)


def test_missing_file_and_top_level_list(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "nope.yaml")
    with pytest.raises(ScenarioError, match="expected a mapping"):
        load_scenario(_write(tmp_path, "- 1\n- 2\n"))


@pytest.mark.slow
@pytest.mark.parametrize("text", ["seed: [0", "format_version: 1\nname: x\nseed: 1\nduration_s: 'long'\n"])
def test_cli_reports_one_line_without_traceback(tmp_path, text):
    path = _write(tmp_path, text)
    result = subprocess.run(
        [sys.executable, "-m", "control.cli", "run", str(path), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("agorp: error: ") and str(path) in lines[0]


def test_documented_example_is_valid(tmp_path):
    """The annotated example in docs/scenario-format.md stays a valid scenario."""
    import re

    doc = Path(__file__).resolve().parents[1] / "docs" / "scenario-format.md"
    example = re.findall(r"```yaml\n(.*?)```", doc.read_text(), re.S)[0]
    build_world(load_scenario(_write(tmp_path, example)))


def test_the_documented_example_is_the_bundled_default():
    import re
    from pathlib import Path

    from control.scenario import bundled_scenarios, load_scenario, parse_scenario

    doc = (Path(__file__).parents[1] / "docs" / "scenario-format.md").read_text(encoding="utf-8")
    section = doc.split("## Complete annotated example", 1)[1]
    example = re.search(r"```yaml\n(.*?)```", section, re.S).group(1)
    documented = parse_scenario(example, "docs/scenario-format.md")
    assert documented.model_dump() == load_scenario(bundled_scenarios()["handover"]).model_dump()
