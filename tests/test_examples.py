"""The numbered examples run and print what they say."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.slow
def test_kinematics_example_prints_matching_tcp_positions():
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "01_panda_kinematics.py")],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    ).stdout
    lines = [line for line in out.splitlines() if line.startswith("TCP position")]
    assert len(lines) == 2 and lines[0].split(":")[1].strip() == lines[1].split(":")[1].strip()


@pytest.mark.slow
def test_scenario_example_runs_every_controller():
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / "02_run_a_scenario.py"), "walk_by", "2"],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    ).stdout
    assert all(f"{c}:" in out for c in ("nominal", "ssm-stop", "safe"))
