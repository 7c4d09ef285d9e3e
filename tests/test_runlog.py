"""The MCAP run log round-trips exactly and rejects files that are not run logs."""

import json

import pytest
from mcap.reader import make_reader

from control.runlog import TOPICS, RunLogError, RunLogWriter, read_run_log


def test_roundtrip_is_exact(tmp_path):
    path = tmp_path / "run.mcap"
    value = 0.1 + 0.2  # not representable in few digits: must survive bit for bit
    with RunLogWriter(path, scenario_text="name: x\n", metadata={"seed": 3}) as log:
        log.write("/robot/state", 1 / 30, {"stamp_s": 1 / 30, "q_rad": [value] * 7, "qd_radps": [0.0] * 7})
    run = read_run_log(path)
    assert run.scenario_text == "name: x\n" and run.metadata["seed"] == "3"
    (message,) = list(run.topic("/robot/state"))
    assert message["q_rad"][0] == value and message["stamp_s"] == 1 / 30
    with path.open("rb") as f:  # self-describing: every channel carries a JSON schema
        summary = make_reader(f).get_summary()
    schemas = {s.name: json.loads(s.data) for s in summary.schemas.values()}
    assert {c.topic for c in summary.channels.values()} == set(TOPICS)
    assert all(s["type"] == "object" for s in schemas.values())


def test_not_a_run_log(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not mcap at all")
    with pytest.raises(RunLogError, match="bad.mcap"):
        read_run_log(bad)
    with pytest.raises(RunLogError, match="no such file"):
        read_run_log(tmp_path / "missing.mcap")


def test_a_flipped_bit_is_corrupt_not_a_difference(tmp_path):
    import numpy as np

    path = tmp_path / "run.mcap"
    rng = np.random.default_rng(0)
    with RunLogWriter(path, scenario_text="name: x\n", metadata={"seed": 3}) as log:
        for k in range(3000):  # enough for the chunk to hold most of the file
            q = rng.normal(size=7).tolist()
            log.write("/robot/state", k / 30, {"stamp_s": k / 30, "q_rad": q, "qd_radps": q})
    data = bytearray(path.read_bytes())
    for where in (0.3, 0.5, 0.7):  # inside the compressed chunk: zstd or the chunk's CRC notices
        flipped = bytearray(data)
        flipped[int(where * len(data))] ^= 0x04
        bad = tmp_path / f"flipped_{where}.mcap"
        bad.write_bytes(bytes(flipped))
        with pytest.raises(RunLogError, match=rf"flipped_{where}\.mcap: corrupt: the log's bytes changed"):
            read_run_log(bad)
    read_run_log(path)  # the untouched file reads
