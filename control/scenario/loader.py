"""Load and validate scenario files; every problem becomes one `ScenarioError` line.

The message names the file, the field (as a dotted path, list indices in brackets) and the
reason, e.g. ``handover.yaml: humans[0].motion[1].speed_mps: Input should be greater than 0``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from importlib import resources
from pathlib import Path

import yaml
from pydantic import ValidationError

from control.scenario.schema import FORMAT_VERSION, Scenario
from robots.config_model import FieldError

__all__ = [
    "DEFAULT_SCENARIO",
    "ScenarioError",
    "bundled_scenarios",
    "load_scenario",
    "parse_scenario",
    "resolve_scenario_path",
    "with_overrides",
    "with_settings",
]

DEFAULT_SCENARIO = "handover"
_BUNDLE = "control.scenarios"


class _ScenarioYamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader that refuses a repeated key (instead of keeping the last value) and
    reads exponent floats without a dot or an exponent sign (``1e300``, ``1.0e300``) as numbers,
    as YAML 1.2 does, instead of as strings."""


def _unique_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False) -> dict:
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (each key may appear once)", key_node.start_mark
            )
        seen.add(key)
    return loader.construct_mapping(node, deep)


_ScenarioYamlLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _unique_mapping)
_EXPONENT_FLOAT = re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")
_ScenarioYamlLoader.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789"))


class ScenarioError(Exception):
    """A scenario file is missing, unreadable or invalid; `str()` is the one-line reason."""

    def __init__(self, path: Path | str, field: str | None, reason: str):
        self.path, self.field, self.reason = Path(path), field, reason
        where = f"{self.path}: {field}: " if field else f"{self.path}: "
        super().__init__(where + reason)


def bundled_scenarios() -> dict[str, Path]:
    """Bundled scenario names mapped to their files, sorted by name."""
    folder = resources.files(_BUNDLE)
    return {
        Path(f.name).stem: Path(str(f))
        for f in sorted(folder.iterdir(), key=lambda f: f.name)
        if f.name.endswith(".yaml")
    }


def resolve_scenario_path(name_or_path: str | Path | None) -> Path:
    """A bundled scenario's name, or a path to a YAML file; None means the default scenario."""
    if name_or_path is None:
        name_or_path = DEFAULT_SCENARIO
    bundled = bundled_scenarios()
    if str(name_or_path) in bundled:
        return bundled[str(name_or_path)]
    path = Path(name_or_path)
    if path.is_dir():
        raise ScenarioError(path, None, "is a directory, not a scenario file")
    if not path.is_file():
        raise ScenarioError(path, None, f"no such file, and not a bundled scenario {sorted(bundled)}")
    return path


def _field_path(location: tuple) -> str:
    out = ""
    for part in location:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def load_scenario(name_or_path: str | Path | None = None) -> Scenario:
    """Read, parse and validate a scenario; raises `ScenarioError` with a one-line reason."""
    path = resolve_scenario_path(name_or_path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(path, None, f"cannot read: {e}") from e
    return parse_scenario(text, path)


def parse_scenario(text: str, origin: Path | str) -> Scenario:
    """Parse and validate scenario YAML `text`; `origin` names it in error messages."""
    path = Path(origin)
    try:
        document = yaml.load(text, Loader=_ScenarioYamlLoader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        kind = "YAML error" if isinstance(e, yaml.constructor.ConstructorError) else "YAML syntax error"
        raise ScenarioError(path, None, f"{where}{kind}: {problem}") from e
    if not isinstance(document, dict):
        raise ScenarioError(path, None, f"expected a mapping at the top level, got {type(document).__name__}")
    version = document.get("format_version")
    if type(version) is not int or version != FORMAT_VERSION:
        raise ScenarioError(
            path,
            "format_version",
            f"this version of the stack reads format_version {FORMAT_VERSION}, got {version!r}",
        )
    scenario = _validated(document, path)
    scenario._source = str(path)
    return scenario


def _validated(document: dict, origin: Path | str) -> Scenario:
    """``Scenario.model_validate(document)``; the first problem as a `ScenarioError` naming ``origin``."""
    try:
        return Scenario.model_validate(document)
    except ValidationError as e:
        first = e.errors()[0]
        field = _field_path(first["loc"])
        cause = first.get("ctx", {}).get("error")
        if isinstance(cause, FieldError):  # a field inside a configuration model (controller.params)
            field, reason = f"{field}.{cause.field}", cause.reason
        else:
            reason = first["msg"].removeprefix("Value error, ")
            if "input" in first and first["type"] != "missing" and not isinstance(first["input"], dict):
                reason += f" (got {first['input']!r})"
        more = f" [and {e.error_count() - 1} more problem(s)]" if e.error_count() > 1 else ""
        raise ScenarioError(origin, field or None, reason + more) from e


def with_settings(scenario: Scenario, settings: Sequence[str], origin: str = "--set") -> Scenario:
    """``scenario`` with each ``KEY=VALUE`` of ``settings`` applied: KEY a dotted path into the
    scenario document (list items by index: ``humans.0.name``), VALUE read as YAML
    (``0.05``, ``true``, ``[1, 2]``). Validated as a file is; a bad one raises `ScenarioError`."""
    document = scenario.model_dump()
    where = f"{scenario.source} ({origin})"
    for setting in settings:
        key, sep, text = setting.partition("=")
        if not sep or not key:
            raise ScenarioError(where, None, f"{setting!r}: expected KEY=VALUE, e.g. controller.rate_hz=60")
        try:
            value = yaml.load(text, Loader=_ScenarioYamlLoader)  # noqa: S506 (a SafeLoader subclass)
        except yaml.YAMLError as e:
            problem = getattr(e, "problem", None) or str(e).splitlines()[0]
            raise ScenarioError(where, key, f"{text!r} is not a YAML value ({problem})") from e
        *parents, leaf = key.split(".")
        node = document
        for depth, part in enumerate(parents):
            node = _child(node, part, ".".join(parents[: depth + 1]), where)
        if isinstance(node, list):
            _child(node, leaf, key, where)
            node[int(leaf)] = value
        elif isinstance(node, dict):
            node[leaf] = value  # a new key is refused by the validation below, naming it
        else:
            raise ScenarioError(where, key, f"{'.'.join(parents)} is a value, not a mapping")
    return _revalidated(scenario, document, where)


def _child(node: object, part: str, path: str, where: str) -> object:
    """``node[part]`` of a scenario document (a key, or an index into a list)."""
    if isinstance(node, dict):
        if node.get(part) is None:
            node[part] = {}
        return node[part]
    if isinstance(node, list) and part.isdecimal() and int(part) < len(node):
        return node[int(part)]
    raise ScenarioError(where, path, "no such field in the scenario")


def with_overrides(scenario: Scenario, overrides: dict, origin: str = "override") -> Scenario:
    """``scenario`` with top-level fields replaced by ``overrides`` (values or sub-models), validated
    exactly as a file is: a bad override (``--duration -5``, ``--seed -1``) raises `ScenarioError`
    naming ``origin`` and the field."""
    document = scenario.model_dump()
    for key, value in overrides.items():
        document[key] = value.model_dump() if hasattr(value, "model_dump") else value
    return _revalidated(scenario, document, f"{scenario.source} ({origin})")


def _revalidated(scenario: Scenario, document: dict, where: str) -> Scenario:
    """``document`` (an edited dump of ``scenario``) validated as a file is, keeping its source."""
    updated = _validated(document, where)
    updated._source = scenario.source
    return updated
