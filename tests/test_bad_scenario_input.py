"""Bad scenario input, from the file or the command line, is one line naming the field (issue 12)."""

from __future__ import annotations

import pytest

from control.cli import main

_BAD_RUNS = [
    (["--duration", "0"], "duration_s: Input should be greater than 0 (got 0.0)"),
    (["--duration", "-5"], "duration_s: Input should be greater than 0 (got -5.0)"),
    (["--duration", "nan"], "duration_s: Input should be a finite number (got nan)"),
    (["--duration", "inf"], "duration_s: Input should be a finite number (got inf)"),
    (["--duration", "1e9"], "duration_s: Input should be less than or equal to 600 (got 1000000000.0)"),
    (["--duration", "0.01"], "duration_s (0.01 s) is shorter than one control tick"),
    (["--seed", "-1"], "seed: Input should be greater than or equal to 0 (got -1)"),
    ([f"--seed={2**40}"], "seed: Input should be less than 4294967296"),
]


@pytest.mark.parametrize(("override", "message"), _BAD_RUNS, ids=[" ".join(o) for o, _ in _BAD_RUNS])
def test_a_bad_run_override_is_one_line_exit_2_and_writes_nothing(override, message, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "walk_by", "--out", str(out), "--no-progress", *override]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith("agorp: error: ") and "walk_by.yaml (command-line override): " in err
    assert message in err
    assert not out.exists()


def test_a_bad_compare_seed_is_refused_before_any_run(capsys):
    assert main(["compare", "--scenarios", "walk_by", "--controllers", "safe", "--seeds", "-1"]) == 2
    err = capsys.readouterr().err
    assert "seed: Input should be greater than or equal to 0 (got -1)" in err and "Traceback" not in err


def test_a_file_shorter_than_one_tick_is_refused(tmp_path, capsys):
    from control.scenario import bundled_scenarios

    text = bundled_scenarios()["walk_by"].read_text(encoding="utf-8")
    lines = [("duration_s: 0.001" if line.startswith("duration_s:") else line) for line in text.splitlines()]
    path = tmp_path / "short.yaml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    assert main(["validate", str(path)]) == 2
    assert "short.yaml: duration_s (0.001 s) is shorter than one control tick" in capsys.readouterr().err


def _walk_by_with(tmp_path, edit) -> str:
    from control.scenario import bundled_scenarios

    text = bundled_scenarios()["walk_by"].read_text(encoding="utf-8")
    path = tmp_path / "edited.yaml"
    path.write_text(edit(text), encoding="utf-8")
    return str(path)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t + "\nseed: 5\n", "YAML error: duplicate key 'seed' (each key may appear once)"),
        (
            lambda t: "\n".join(
                "duration_s: 1.0e300" if x.startswith("duration_s:") else x for x in t.splitlines()
            ),
            "duration_s: Input should be less than or equal to 600 (got 1e+300)",
        ),
    ],
    ids=["duplicate key", "1.0e300"],
)
def test_a_file_problem_is_named_as_it_is(edit, message, tmp_path, capsys):
    assert main(["validate", _walk_by_with(tmp_path, edit)]) == 2
    err = capsys.readouterr().err
    assert "edited.yaml: " in err and message in err and "Traceback" not in err


def test_a_nan_joint_is_named_not_a_type_union(tmp_path, capsys):
    from control.scenario import bundled_scenarios

    text = bundled_scenarios()["handover"].read_text(encoding="utf-8")
    path = tmp_path / "nanq.yaml"
    path.write_text(text.replace("initial_q_rad: home", "initial_q_rad: [0, .nan, 0, -2.0, 0, 2.0, 0.8]"))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "nanq.yaml: robot.initial_q_rad: joint 1 is nan: joint positions must be finite numbers" in err
    assert ".str" not in err


def test_a_directory_is_not_a_scenario_file(tmp_path, capsys):
    assert main(["run", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    assert f"{tmp_path}: is a directory, not a scenario file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            "start: {xy_m: [1.05, -0.2]}",
            "start: {xy_m: [0.0, 0.0]}",
            "overlaps the robot's",
        ),
        (
            "start: {xy_m: [2.3, -2.0], heading_rad: 1.5708}",
            "start: {xy_m: [1.1, -0.2], heading_rad: 1.5708}",
            "overlaps humans[1] (inspector)'s",
        ),
    ],
    ids=["inside the robot", "two people on one spot"],
)
def test_people_must_start_clear_of_the_robot_and_of_each_other(old, new, message, tmp_path, capsys):
    from control.scenario import bundled_scenarios

    text = bundled_scenarios()["two_people"].read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "crowded.yaml"
    path.write_text(text.replace(old, new), encoding="utf-8")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "crowded.yaml: humans[0]: at t = 0 operator's " in err and message in err, err
    assert err.strip().endswith("people must start clear of the robot and of each other")


def _handover_with_workbench_at(tmp_path, x_m: float) -> str:
    from control.scenario import bundled_scenarios

    text = bundled_scenarios()["handover"].read_text(encoding="utf-8")
    bench = f"occluders:\n  - {{kind: workbench, xy_m: [{x_m}, 0.0], yaw_rad: 0.0}}"
    assert "occluders:" in text
    path = tmp_path / "far_bench.yaml"
    path.write_text(text.replace("occluders:", bench, 1), encoding="utf-8")
    return str(path)


def test_a_workbench_1_km_away_is_refused(tmp_path, capsys):
    """Once accepted: the scene's extent made the emulated camera's near clip 2 m, and `safe`
    never saw the operator (1 unsafe contact)."""
    out = tmp_path / "out"
    assert main(["run", _handover_with_workbench_at(tmp_path, 1000.0), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "far_bench.yaml: occluders[0].xy_m: (1000.0, 0.0) lies 1000.0 m from the robot base" in err
    assert not out.exists()


@pytest.mark.slow
def test_a_far_workbench_inside_the_cell_leaves_what_the_camera_sees_unchanged(tmp_path):
    """Closed loop, 12 s of handover: a workbench 14 m away (accepted) grows the scene's extent,
    and the camera's clip planes no longer do with it: `safe` sees the operator as without it."""
    import json

    metrics = []
    for scenario in ("handover", _handover_with_workbench_at(tmp_path, 14.0)):
        out = tmp_path / f"out{len(metrics)}"
        assert main(["run", scenario, "--out", str(out), "--duration", "12", "--no-progress"]) == 0
        metrics.append(json.loads((out / "metrics.json").read_text(encoding="utf-8")))
    near, far = metrics
    assert far["collisions"] == 0 and far["ssm_violation_s"] == 0.0 and far["unperceived_s"] == 0.0
    for key in ("min_separation_m", "min_ssm_margin_m", "max_tcp_speed_mps"):
        assert far[key] == near[key], key
