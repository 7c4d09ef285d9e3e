"""The run log: every tick of a closed-loop run in MCAP (the ROS 2 default container).

Self-describing: each channel carries a JSON Schema (``control.log_messages``), messages are
JSON (written by orjson, whose shortest round-trip float formatting gives every float64 back
exactly; numpy arrays are written as nested lists and NaN as null), the scenario file is
attached verbatim and the run's seed, controller and package versions are stored as metadata.
Together they are enough to re-run the scenario and check every logged tick bit for bit
(`agorp replay`).

Time: MCAP `log_time` is the simulation time in integer nanoseconds.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import orjson
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from agorp.files import PARTIAL_SUFFIX
from control.log_messages import TOPICS

__all__ = ["TOPICS", "RunLog", "RunLogError", "RunLogWriter", "read_run_log"]


class RunLogError(Exception):
    """A file is not a readable agorp run log; `str()` names the file and the reason."""


SCENARIO_ATTACHMENT = "scenario.yaml"
_ORJSON_OPTIONS = orjson.OPT_SERIALIZE_NUMPY


def _log_time_ns(stamp_s: float) -> int:
    return int(round(stamp_s * 1e9))


class RunLogWriter:
    """Writes one run; use as a context manager or call `close()`. The log is written to `path`
    + ".partial" and renamed to `path` once its footer is written, so a log under its own name is
    always whole (a run killed outright leaves only the partial file)."""

    def __init__(self, path: Path, *, scenario_text: str, metadata: dict[str, str]):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._partial = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        self._file = self._partial.open("wb")
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="agorp-hri")
        self._channels: dict[str, int] = {}
        for topic, schema in TOPICS.items():
            schema_id = self._writer.register_schema(
                name=topic.strip("/").replace("/", "."),
                encoding="jsonschema",
                data=json.dumps(
                    {"$schema": "https://json-schema.org/draft/2020-12/schema", **schema}
                ).encode(),
            )
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="json", schema_id=schema_id
            )
        self._writer.add_attachment(
            create_time=0,
            log_time=0,
            name=SCENARIO_ATTACHMENT,
            media_type="application/yaml",
            data=scenario_text.encode("utf-8"),
        )
        self._writer.add_metadata("run", {k: str(v) for k, v in metadata.items()})
        self._sequence = 0

    def write(self, topic: str, stamp_s: float, message: dict) -> None:
        t = _log_time_ns(stamp_s)
        self._writer.add_message(
            channel_id=self._channels[topic],
            log_time=t,
            publish_time=t,
            sequence=self._sequence,
            data=orjson.dumps(message, option=_ORJSON_OPTIONS),
        )
        self._sequence += 1

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        """One more MCAP metadata record (e.g. ``interrupted``), before `close()`."""
        self._writer.add_metadata(name, {k: str(v) for k, v in values.items()})

    def close(self) -> None:
        if self._file.closed:
            return
        self._writer.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        os.replace(self._partial, self.path)

    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class RunLog:
    """A run log read back: the scenario text, the run metadata and the messages in order."""

    scenario_text: str
    metadata: dict[str, str]
    messages: tuple[tuple[str, int, dict], ...]  # (topic, log_time_ns, message)
    interrupted: dict[str, str] | None = None  # {"at_s", "signal"} of a run stopped by a signal

    def topic(self, name: str) -> Iterator[dict]:
        return (m for t, _, m in self.messages if t == name)


def read_run_log(path: Path) -> RunLog:
    """Read a run log written by `RunLogWriter` (raises `RunLogError` naming the file if it is not one)."""
    path = Path(path)
    if not path.is_file():
        raise RunLogError(f"{path}: no such file")
    with path.open("rb") as f:
        try:
            reader = make_reader(f, validate_crcs=True)  # every chunk and attachment against its CRC
            attachments = {a.name: a.data for a in reader.iter_attachments()}
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            messages = tuple(
                (channel.topic, message.log_time, json.loads(message.data))
                for _, channel, message in reader.iter_messages(log_time_order=False)
            )
        except Exception as e:  # the mcap reader raises several unrelated types on corrupt input
            if type(e).__name__ == "CRCValidationError" or "corruption" in str(e).lower():
                raise RunLogError(
                    f"{path}: corrupt: the log's bytes changed after it was written ({e})"
                ) from e
            raise RunLogError(f"{path}: not a readable MCAP run log ({e})") from e
    if SCENARIO_ATTACHMENT not in attachments or "run" not in metadata:
        raise RunLogError(f"{path}: MCAP file has no embedded scenario or run metadata; not an agorp run log")
    return RunLog(
        attachments[SCENARIO_ATTACHMENT].decode("utf-8"),
        metadata["run"],
        messages,
        metadata.get("interrupted"),
    )
