"""Output folders and sizes: `--out` of `agorp run` and `agorp export` is never silently mixed with an
earlier output; `agorp datagen` says when its frame count leaves a split empty."""

from __future__ import annotations

import json

import pytest

from control.cli import main


def _setup(tmp_path, kind: str):
    """An --out of each kind; returns (path, what is in it before)."""
    out = tmp_path / "out"
    if kind == "a file":
        out.write_text("x")
    elif kind == "an earlier run":
        out.mkdir()
        for name in ("metrics.json", "run.mcap", "timing.json"):
            (out / name).write_text("earlier")
    elif kind == "an earlier run and notes":
        _setup(tmp_path, "an earlier run")
        (out / "notes.txt").write_text("mine")
    return out, sorted(p.name for p in out.iterdir()) if out.is_dir() else None


_REFUSED = [
    ("a file", [], "out: --out must be a directory, this is a file"),
    ("an earlier run", [], "--out already holds metrics.json, run.mcap, timing.json; pass --overwrite"),
    (
        "an earlier run and notes",
        ["--overwrite"],
        "--overwrite replaces only this command's own files (metrics.json, run.mcap, timing.json, "
        "report.html); the folder also holds notes.txt",
    ),
]


@pytest.mark.parametrize(("kind", "extra", "message"), _REFUSED, ids=[k for k, _, _ in _REFUSED])
def test_a_run_into_an_unsuitable_out_is_one_line_exit_2_and_touches_nothing(
    kind, extra, message, tmp_path, capsys
):
    out, before = _setup(tmp_path, kind)
    assert main(["run", "walk_by", "--out", str(out), "--duration", "0.1", "--no-progress", *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("agorp: error: ") and message in err
    after = sorted(p.name for p in out.iterdir()) if out.is_dir() else None
    assert after == before
    if out.is_dir():
        assert (out / "metrics.json").read_text() == "earlier"


def test_overwrite_replaces_an_earlier_run_and_leaves_no_old_log(tmp_path):
    out, _ = _setup(tmp_path, "an earlier run")
    (out / "report.html").write_text("earlier")
    args = ["run", "walk_by", "--out", str(out), "--duration", "0.1", "--no-progress", "--overwrite"]
    assert main([*args, "--no-log"]) == 0
    # no stale run.mcap, nor the report of it
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "timing.json"]
    assert json.loads((out / "metrics.json").read_text())["scenario"] == "walk_by"


def test_an_export_into_an_earlier_run_is_refused_before_exporting(tmp_path, capsys):
    out, before = _setup(tmp_path, "an earlier run")
    assert main(["export", "--config", "tiny", "--out", str(out)]) == 2
    assert "--out already holds metrics.json" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == before


def test_datagen_says_when_a_split_would_be_empty_and_how_many_frames_fill_it(tmp_path, capsys):
    args = ["datagen", "--frames", "16", "--keypoints-only", "--no-progress", "--workers", "1"]
    assert main([*args, "--out", str(tmp_path / "small")]) == 0
    err = capsys.readouterr().err
    assert "1 sequence(s) of 16 frames leave the val and test splits empty" in err
    assert "--frames 48 (3 sequences) gives every split at least one" in err
    assert main([*args[:2], "48", *args[3:], "--out", str(tmp_path / "enough")]) == 0
    assert "empty" not in capsys.readouterr().err


def test_a_run_refused_at_build_time_keeps_the_earlier_log(tmp_path, capsys):
    from control.scenario import bundled_scenarios

    out, _ = _setup(tmp_path, "an earlier run")
    text = bundled_scenarios()["handover"].read_text(encoding="utf-8")
    crowded = tmp_path / "crowded.yaml"
    crowded.write_text(text.replace("start: {xy_m: [1.1, 0.0]}", "start: {xy_m: [0.0, 0.0]}"))
    args = ["run", str(crowded), "--out", str(out), "--no-progress", "--overwrite", "--no-log"]
    assert main(args) == 2
    assert "people must start clear of the robot" in capsys.readouterr().err
    assert (out / "run.mcap").read_text() == "earlier"


@pytest.mark.slow
def test_a_log_appears_under_its_name_only_once_whole(tmp_path):
    """The run log is written as run.mcap.partial and renamed when its footer is written; a
    folder left with a partial log (a run killed outright) is an earlier output `--overwrite`
    replaces."""
    from control.runlog import RunLogWriter, read_run_log

    path = tmp_path / "run.mcap"
    writer = RunLogWriter(path, scenario_text="name: x\n", metadata={"seed": "1"})
    writer.write("/robot/state", 0.0, {"stamp_s": 0.0, "q_rad": [0.0] * 7, "qd_radps": [0.0] * 7})
    assert not path.exists() and (tmp_path / "run.mcap.partial").exists()
    writer.close()
    assert path.exists() and not (tmp_path / "run.mcap.partial").exists()
    assert len(read_run_log(path).messages) == 1

    out = tmp_path / "out"
    out.mkdir()
    (out / "run.mcap.partial").write_bytes(b"half a log")
    assert (
        main(["run", "walk_by", "--out", str(out), "--duration", "0.5", "--no-progress", "--overwrite"]) == 0
    )
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "report.html", "run.mcap", "timing.json"]


def test_an_out_that_cannot_be_written_is_one_line(tmp_path, monkeypatch, capsys):
    """A read-only --out (simulated: this suite may run as root, which writes anywhere), and a
    file-system error later on, are one line and exit 2, never a traceback."""
    import os

    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access
    monkeypatch.setattr(
        os, "access", lambda p, mode: False if str(p) == str(locked) else real_access(p, mode)
    )
    assert main(["run", "walk_by", "--out", str(locked / "new"), "--duration", "0.1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"agorp: error: {locked / 'new'}: --out cannot be created: {locked} is not writable"
    assert main(["run", "walk_by", "--out", str(locked), "--duration", "0.1", "--no-progress"]) == 2
    assert capsys.readouterr().err.strip() == f"agorp: error: {locked}: --out is not writable"
    monkeypatch.undo()

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("control.runner.write_text_atomically", full_disk)
    assert main(["run", "walk_by", "--out", str(tmp_path / "o"), "--duration", "0.1", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "agorp: error: [Errno 28] No space left on device" and "Traceback" not in err
