"""A run stopped by SIGINT or SIGTERM ends at a tick boundary with a proper log and metrics."""

from __future__ import annotations

import json
import os
import signal

import pytest

from control.cli import main
from control.replay import replay_run_log
from control.runlog import read_run_log


@pytest.fixture(autouse=True)
def _signals_handled():
    """Python's own SIGINT and SIGTERM handling for the test (a background job ignores SIGINT)."""
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield
    for s, handler in before.items():
        signal.signal(s, handler)


def _signal_at_physics_call(monkeypatch, sig: signal.Signals, call: int) -> None:
    from robots.simulation import CellSimulator

    advance = CellSimulator.advance
    calls = {"n": 0}

    def advance_then_signal(self, n_steps):
        calls["n"] += 1
        if calls["n"] == call:
            os.kill(os.getpid(), sig)  # delivered to the loop's handler, mid-tick
        return advance(self, n_steps)

    monkeypatch.setattr(CellSimulator, "advance", advance_then_signal)


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_ends_the_run_at_a_tick_boundary(sig, status, tmp_path, monkeypatch, capsys):
    _signal_at_physics_call(monkeypatch, sig, call=10)  # during tick 9
    out = tmp_path / "out"
    assert main(["run", "walk_by", "--out", str(out), "--duration", "2", "--no-progress"]) == status
    err = capsys.readouterr().err
    assert f"interrupted by {sig.name} at t = 0.333 s" in err and "Traceback" not in err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["interrupted_by"] == sig.name and metrics["interrupted_at_s"] == pytest.approx(10 / 30)
    assert metrics["sim_duration_s"] == pytest.approx(10 / 30)
    log = read_run_log(out / "run.mcap")  # closed properly: the normal reader opens it
    assert log.interrupted == {"at_s": repr(10 / 30), "signal": sig.name}
    assert max(t for _, t, _ in log.messages) < 10 / 30 * 1e9  # ticks 0-9 only, none cut in half
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # handlers restored
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


@pytest.mark.slow
def test_an_ignored_sigint_stays_ignored(tmp_path, monkeypatch):
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # as in a background job
    _signal_at_physics_call(monkeypatch, signal.SIGINT, call=10)
    assert main(["run", "walk_by", "--out", str(tmp_path), "--duration", "1", "--no-progress"]) == 0
    assert "interrupted_by" not in json.loads((tmp_path / "metrics.json").read_text())
    assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN


@pytest.mark.slow
def test_an_interrupted_log_replays_up_to_where_it_stopped(tmp_path, monkeypatch):
    _signal_at_physics_call(monkeypatch, signal.SIGINT, call=7)
    assert main(["run", "walk_by", "--out", str(tmp_path), "--duration", "2", "--no-progress"]) == 130
    monkeypatch.undo()
    report = replay_run_log(tmp_path / "run.mcap")
    assert report.identical and report.interrupted_at_s == pytest.approx(7 / 30)
    assert "(up to its interruption at 0.233 s), all identical" in report.summary()
