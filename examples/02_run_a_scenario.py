"""Example 2: run a bundled scenario for a few seconds under each controller and compare.

python examples/02_run_a_scenario.py [SCENARIO] [DURATION_S]
"""

import sys
import tempfile
from pathlib import Path

from control.runner import run_scenario
from control.scenario import load_scenario, resolve_scenario_path

name = sys.argv[1] if len(sys.argv) > 1 else "shared_reach"
duration_s = float(sys.argv[2]) if len(sys.argv) > 2 else 10.0
path = resolve_scenario_path(name)
scenario = load_scenario(path)
with tempfile.TemporaryDirectory() as tmp:
    for controller in ("nominal", "ssm-stop", "safe"):
        m = run_scenario(
            scenario,
            scenario_text=path.read_text(),
            out_dir=Path(tmp) / controller,
            controller=controller,
            duration_s=duration_s,
            progress=False,
            write_log=False,
        ).metrics
        print(
            f"{name} {duration_s:.0f} s, {controller:>8}: contacts {m['collisions']}, "
            f"min separation {m['min_separation_m']:.3f} m, SSM violation {m['ssm_violation_s']:.2f} s, "
            f"protective stops {m['protective_stops']}, tasks {m['tasks_completed']}/{m['tasks_required']}"
        )
