"""The perceiving camera's coverage of the floor within S_p of the task (`control.coverage`),
refused before a run unless allowed; guarded regions are kept free of people (issue 12)."""

from __future__ import annotations

import json

import pytest

from control.cli import main
from control.coverage import check_coverage
from control.scenario import bundled_scenarios, load_scenario
from control.scenario.build import build_world

PERIOD_S = 1.0 / 30.0


def _edited(tmp_path, name: str, edit) -> str:
    text = bundled_scenarios()[name].read_text(encoding="utf-8")
    path = tmp_path / f"{name}_edited.yaml"
    path.write_text(edit(text), encoding="utf-8")
    return str(path)


def _without_guards(text: str) -> str:
    return "\n".join(line for line in text.splitlines() if "min_xy_m" not in line and "guarded" not in line)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(bundled_scenarios()))
def test_every_bundled_camera_sees_the_floor_in_reach(name):
    coverage = check_coverage(build_world(load_scenario(name)), PERIOD_S)
    assert coverage.complete, coverage.describe()
    assert 0.9 < coverage.protective_distance_m < 1.2 and coverage.in_reach_m2 > 1.5


def test_without_its_fences_handover_has_a_blind_spot_behind_and_beside_the_robot(tmp_path):
    world = build_world(load_scenario(_edited(tmp_path, "handover", _without_guards)))
    coverage = check_coverage(world, PERIOD_S)
    assert not coverage.complete and coverage.blind_m2 > 2.0
    assert coverage.blind_xy_m[:, 0].min() < -0.5  # behind the camera, which stands behind the robot
    assert abs(coverage.blind_xy_m[:, 1]).max() > 1.0  # beside the table, outside the 75 deg view
    assert "camera cam_front does not see" in coverage.describe()


def test_a_blind_spot_is_refused_in_one_line_unless_allowed(tmp_path, capsys):
    path = _edited(tmp_path, "handover", _without_guards)
    assert main(["validate", path]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "handover_edited.yaml: cameras (cam_front): camera cam_front does not see" in err
    assert err.endswith("or pass --allow-blind-spots")
    assert main(["validate", path, "--allow-blind-spots"]) == 0
    captured = capsys.readouterr()
    assert "warning" in captured.err and captured.out.strip().endswith(": ok")


def _worker_out_of_view(text: str) -> str:
    """worker_beside with the camera of the other cells: behind the robot, looking ahead, so the
    worker at the bench beside the table (0.8 m from the robot's path) stands outside its view."""
    old = "position_m: [-0.45, -0.7, 1.5], look_at_m: [0.55, 0.7, 0.6]"
    assert old in text
    return text.replace(old, "position_m: [-0.35, 0.0, 0.95], look_at_m: [1.3, 0.0, 0.0]")


@pytest.mark.slow
def test_a_worker_outside_the_cameras_view_is_refused_before_the_run(tmp_path, capsys):
    """Closed loop: `safe` refuses to start rather than run its plan beside an unseen worker;
    allowed, it runs and reports the blind area (0.68 m^2) in metrics.json."""
    path = _edited(tmp_path, "worker_beside", _worker_out_of_view)
    out = tmp_path / "out"
    assert main(["run", path, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "cameras (cam_cell): camera cam_cell does not see" in err and not out.exists()
    args = ["run", path, "--out", str(out), "--no-progress", "--duration", "8", "--allow-blind-spots"]
    assert main(args) == 0
    assert "m^2 of the floor in reach is not seen" in capsys.readouterr().err
    metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert metrics["blind_spot_m2"] > 0.5


def test_a_person_walking_into_a_guarded_region_is_refused(tmp_path, capsys):
    fence = "  - {min_xy_m: [1.0, 0.5], max_xy_m: [2.0, 1.0], note: a fence across the aisle}\n"
    path = _edited(
        tmp_path,
        "walk_by",
        lambda t: (
            t.replace("cameras:", "guarded:\n" + fence + "cameras:", 1)
            if "guarded:" not in t
            else t.replace("guarded:", "guarded:\n" + fence.rstrip("\n"), 1)
        ),
    )
    assert main(["validate", path]) == 2
    err = capsys.readouterr().err
    assert "humans[0]: passer walks into guarded[0] (a fence across the aisle) at t = " in err
    assert err.strip().endswith("a guarded region is kept free of people")


def test_a_guarded_region_must_have_its_corners_in_order(tmp_path, capsys):
    bad = "  - {min_xy_m: [1.0, 1.0], max_xy_m: [0.0, 2.0]}"
    path = _edited(tmp_path, "handover", lambda t: t.replace("guarded:", "guarded:\n" + bad, 1))
    assert main(["validate", path]) == 2
    assert "guarded[0]: min_xy_m [1.0, 1.0] must be below max_xy_m [0.0, 2.0]" in capsys.readouterr().err
