"""The base of every validated configuration in the stack: a frozen, strict pydantic dataclass.

Configuration (what a user, a scenario file or a checkpoint sets) is a :func:`config_model` class:
fields carry their constraints (``Field(gt=0)``, ``Literal``, ``allow_inf_nan=False``), unknown
keys are refused, ints are not taken for bools nor floats for ints. A model that breaks a rule
raises its package's own error type with one line that names the class, the field and the reason::

    OattConfig.width = 0: Input should be greater than 0

so callers keep catching ``AgorpInputError``, ``InvalidCellConfig``, ... as before. Rules across
fields are ``@model_validator(mode="after")`` methods that raise :class:`FieldError`. Hot-path
types (one per tick or frame) stay plain classes, checked where they are built.

This module sits in the lowest layer (``robots``) so that every package can use it.
"""

from __future__ import annotations

import inspect
import json
from collections.abc import Callable, Mapping
from contextvars import ContextVar
from pathlib import Path
from typing import Annotated, Any, TypeVar

import numpy as np
from pydantic import BeforeValidator, ConfigDict, Field, TypeAdapter, ValidationError
from pydantic.dataclasses import dataclass as pydantic_dataclass

__all__ = [
    "FieldError",
    "FiniteFloat",
    "IntTuple",
    "NonNegativeFloat",
    "NonNegativeInt",
    "PathValue",
    "PositiveFloat",
    "PositiveFraction",
    "PositiveInt",
    "Probability",
    "UnitInterval",
    "as_int",
    "as_tuple",
    "as_vector",
    "build",
    "config_model",
    "from_mapping",
    "named_field",
    "validated",
    "vector",
]

T = TypeVar("T")
_CONFIG = ConfigDict(extra="forbid", strict=True, arbitrary_types_allowed=True)


class FieldError(ValueError):
    """A rule across fields is broken: ``field`` (relative to the model) and why."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


def as_tuple(value: Any) -> Any:
    """A list (as JSON and YAML give sequences) as a tuple; anything else unchanged."""
    return tuple(value) if isinstance(value, list) else value


def as_int(value: Any) -> Any:
    """A numpy integer as a Python int (a count read from an array); anything else unchanged."""
    return int(value) if isinstance(value, np.integer) else value


PositiveInt = Annotated[int, BeforeValidator(as_int), Field(gt=0)]
NonNegativeInt = Annotated[int, BeforeValidator(as_int), Field(ge=0)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegativeFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Probability = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]  # [0, 1]
UnitInterval = Annotated[float, Field(gt=0.0, lt=1.0, allow_inf_nan=False)]  # (0, 1)
PositiveFraction = Annotated[float, Field(gt=0.0, le=1.0, allow_inf_nan=False)]  # (0, 1]
IntTuple = Annotated[tuple[int, ...], BeforeValidator(as_tuple)]
PathValue = Annotated[Path, Field(strict=False)]  # a path, also given as a string (as JSON has it)


def as_vector(value: Any) -> Any:
    """A list or a 1-D numpy array as a tuple (its entries as Python numbers); anything else unchanged."""
    if isinstance(value, np.ndarray):
        return tuple(value.tolist()) if value.ndim == 1 else value
    return as_tuple(value)


def vector(size: int, entry: Any = FiniteFloat) -> Any:
    """The type of a tuple of ``size`` ``entry`` values (default: finite floats, ints converted) that
    also takes a list or a 1-D numpy array: ``xy_m: vector(2)``, ``size_m: vector(3, PositiveFloat)``."""
    return Annotated[tuple[(entry,) * size], BeforeValidator(as_vector)]


# How many config_model constructors are running: pydantic calls a nested model's own __init__, and
# only the outermost one turns pydantic's error into the package's.
_constructing: ContextVar[int] = ContextVar("_constructing", default=0)


def _first_problem(owner: str, error: ValidationError) -> tuple[str, str]:
    """(``Owner.field``, reason) of the first problem pydantic found."""
    problem = error.errors(include_url=False)[0]
    cause = problem.get("ctx", {}).get("error")
    loc = ".".join(str(part) for part in problem["loc"])
    if isinstance(cause, FieldError):
        field = f"{loc}.{cause.field}" if loc else cause.field
        return f"{owner}.{field}", cause.reason
    field = f"{owner}.{loc}" if loc else owner
    if problem["type"] in ("extra_forbidden", "unexpected_keyword_argument"):
        return field, "unknown field"
    if problem["type"] in ("missing", "missing_argument", "missing_keyword_only_argument"):
        return field, "missing field"
    reason = problem["msg"].removeprefix("Value error, ")
    return f"{field} = {problem['input']!r}", reason


def config_model(
    invalid: Callable[[str, str], Exception] = FieldError,
) -> Callable[[type[T]], type[T]]:
    """Make a class a frozen, strict pydantic dataclass whose bad values raise ``invalid(field, reason)``.

    ``invalid`` is the package's error (a callable of field and reason). The class stays a
    dataclass: ``dataclasses.replace`` validates the copy, ``dataclasses.asdict`` gives plain data.
    """

    def decorate(cls: type[T]) -> type[T]:
        model = pydantic_dataclass(frozen=True, config=_CONFIG)(cls)
        validated_init = model.__init__
        positional = tuple(
            name
            for name, p in inspect.signature(model).parameters.items()
            if p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD
        )

        def __init__(self: Any, *args: Any, **kwargs: Any) -> None:
            if args and len(args) <= len(positional) and not kwargs.keys() & set(positional[: len(args)]):
                # by name, so that an error names the field (pydantic names a positional one by its index)
                kwargs = {**dict(zip(positional, args, strict=False)), **kwargs}
                args = ()
            outermost = _constructing.get() == 0
            token = _constructing.set(_constructing.get() + 1)
            try:
                validated_init(self, *args, **kwargs)
            except ValidationError as e:
                if not outermost:
                    raise
                field, reason = _first_problem(cls.__name__, e)
                raise invalid(field, reason) from None
            finally:
                _constructing.reset(token)

        __init__.__doc__ = validated_init.__doc__
        model.__init__ = __init__
        model.__config_error__ = invalid
        return model

    return decorate


def build(cls: type[T], *args: Any, **kwargs: Any) -> T:
    """``cls(*args, **kwargs)`` raising its package's error also while another model is validated: for
    a validator that turns a shorthand (a tuple) into a nested model whose own error should be kept."""
    token = _constructing.set(0)
    try:
        return cls(*args, **kwargs)
    finally:
        _constructing.reset(token)


def named_field(
    invalid: Callable[[str, str], Exception], *, owner: bool = True
) -> Callable[[str, str], Exception]:
    """``invalid`` for :func:`config_model` where callers read the error's ``field``: it is the model's
    field (``Owner.field``, or ``field`` with ``owner=False``) without the entry of a tuple it may
    point into; the value and that entry go into the reason::

        OccluderSpec.xy_m: Input should be a finite number (got xy_m[1] = nan)
    """

    def path(parts: list[str]) -> str:
        return "".join(f"[{p}]" if p.isdigit() else f".{p}" for p in parts).lstrip(".")

    def make(field: str, reason: str) -> Exception:
        place, is_value, value = field.partition(" = ")
        source, _, where = place.rpartition(": ")
        parts = where.split(".")
        cut = next((i for i, part in enumerate(parts) if i > 0 and part.isdigit()), len(parts))
        inside = path(parts[cut - 1 :]) if cut < len(parts) else ""  # e.g. "xy_m[1]"
        if is_value:
            reason = f"{reason} (got {inside} = {value})" if inside else f"{reason} (got {value})"
        elif inside:
            reason = f"{reason} (at {inside})"
        name = path(parts[:cut] if owner or cut == 1 else parts[1:cut])
        return invalid(f"{source}: {name}" if source else name, reason)

    return make


def validated(cls: type[T], data: Any) -> T:
    """A :func:`config_model` class from plain data (JSON, YAML: mappings for nested classes).

    Raises:
        FieldError: the field relative to ``cls`` (dotted) and the reason, with the value.
    """
    if not isinstance(data, Mapping):
        raise FieldError(cls.__name__, f"must be a mapping, got {type(data).__name__}")
    try:
        document = json.dumps(dict(data), allow_nan=True)
    except (TypeError, ValueError) as e:
        raise FieldError(cls.__name__, f"is not plain data ({e})") from None
    token = _constructing.set(_constructing.get() + 1)
    try:
        return TypeAdapter(cls).validate_json(document)  # JSON mode: objects for nested classes, strict
    except ValidationError as e:
        field, reason = _first_problem("", e)
        field, _, value = field.lstrip(".").partition(" = ")
        raise FieldError(field, f"{reason} (got {value})" if value else reason) from None
    finally:
        _constructing.reset(token)


def from_mapping(cls: type[T], data: Any, source: str) -> T:
    """:func:`validated`, its error as the class's own naming ``source``: ``source: Owner.field: reason``."""
    try:
        return validated(cls, data)
    except FieldError as e:
        field = e.field if e.field == cls.__name__ else f"{cls.__name__}.{e.field}"
        raise cls.__config_error__(f"{source}: {field}", e.reason) from None
