"""Typed, validated configuration: dataclass fields with help and bounds, and `--set key=value` parsing.

Every algorithm config is a frozen dataclass whose fields are declared with `param`; the default in
that declaration is the only default there is, and the resolved config is stored with every run.
"""

from __future__ import annotations

import ast
import dataclasses
import math
import types
import typing
from typing import Any, ClassVar, Literal, Protocol

from suite.core.errors import UsageError, shown, unknown


class Config(Protocol):
    """An algorithm's config: a frozen dataclass whose fields are declared with `param` (its `Agent.Config`)."""

    __dataclass_fields__: ClassVar[dict[str, Any]]


def param(default: Any, help: str, *, low: float | None = None, high: float | None = None,
          low_open: bool = False) -> Any:
    """A config field: its default, what it means, and the closed range [low, high] it must lie in
    (`low_open` makes the lower bound strict)."""
    metadata = {"help": help, "low": low, "high": high, "low_open": low_open}
    if isinstance(default, (list, dict, set)):
        raise TypeError("use a tuple for sequence defaults so configs stay immutable")
    return dataclasses.field(default=default, metadata=metadata)


def _hints(cls) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _coerce(key: str, hint: Any, value: Any) -> Any:
    """Bring `value` (a string from the command line, or a JSON-loaded value) to the field's type."""
    origin = typing.get_origin(hint)
    if origin is Literal:
        choices = typing.get_args(hint)
        if value not in choices:
            raise UsageError(f"{key}={shown(value)} is not allowed; valid choices: {', '.join(map(str, choices))}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
            return None
        return _coerce(key, args[0], value)
    if origin is tuple:
        item = typing.get_args(hint)[0]
        if isinstance(value, str):
            value = _literal(key, value)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = (value,)
        if not isinstance(value, (list, tuple)):
            raise UsageError(f"{key}={shown(value)} must be a list such as [4] or [8,4,2,1]")
        if not value:
            raise UsageError(f"{key}={shown(value)} must not be empty: give at least one value, e.g. [4]")
        return tuple(_coerce(key, item, v) for v in value)
    if hint is bool:
        if isinstance(value, bool):
            return value
        text = str(value).lower()
        if text in ("true", "1", "yes", "on"):
            return True
        if text in ("false", "0", "no", "off"):
            return False
        raise UsageError(f"{key}={shown(value)} must be true or false")
    if hint is int:
        if isinstance(value, bool):
            raise UsageError(f"{key}={shown(value)} must be an integer")
        if isinstance(value, str):
            try:
                value = float(value.replace("_", "")) if any(c in value for c in ".eE") else int(value)
            except ValueError:
                raise UsageError(f"{key}={shown(value)} must be an integer") from None
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if not isinstance(value, int):
            raise UsageError(f"{key}={shown(value)} must be an integer")
        return value
    if hint is float:
        if isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                raise UsageError(f"{key}={shown(value)} must be a number") from None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise UsageError(f"{key}={shown(value)} must be a number")
        if not math.isfinite(value):
            raise UsageError(f"{key}={shown(value)} must be a finite number")
        return float(value)
    if hint is str:
        return str(value)
    raise TypeError(f"config field {key} has unsupported type {hint}")


def _literal(key: str, text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        raise UsageError(f"{key}={shown(text)} cannot be read as a value") from None


def _check_bounds(key: str, meta: dict, value: Any) -> None:
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            continue
        low, high = meta.get("low"), meta.get("high")
        if low is not None and (v < low or (meta.get("low_open") and v == low)):
            op = ">" if meta.get("low_open") else ">="
            raise UsageError(f"{key}={shown(value)} is out of range: it must be {op} {low}")
        if high is not None and v > high:
            raise UsageError(f"{key}={shown(value)} is out of range: it must be <= {high}")


def validate(config) -> None:
    """Check types and bounds of every field; raise UsageError naming the first bad one."""
    hints = _hints(type(config))
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        coerced = _coerce(f.name, hints[f.name], value)
        _check_bounds(f.name, f.metadata, coerced)
    check = getattr(config, "check", None)
    if check is not None:
        check()


def parse_assignments(assignments: list[str]) -> dict[str, str]:
    parsed = {}
    for item in assignments:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--set expects key=value, got {shown(item)}")
        if key.strip() in parsed:
            raise UsageError(f"{shown(key.strip())} is given twice ({shown(key.strip() + '=' + parsed[key.strip()])} "
                             f"and {shown(item)}): give each key once")
        parsed[key.strip()] = value.strip()
    return parsed


def with_overrides(config, overrides: dict[str, Any]):
    """A copy of `config` with `overrides` applied, coerced to the field types and validated."""
    hints = _hints(type(config))
    names = {f.name for f in dataclasses.fields(config)}
    changes = {}
    for key, value in overrides.items():
        if key not in names:
            raise unknown(f"config key for {type(config).__name__}", key, names)
        changes[key] = _coerce(key, hints[key], value)
    updated = dataclasses.replace(config, **changes)
    validate(updated)
    return updated


def to_dict(config) -> dict[str, Any]:
    return {f.name: _jsonable(getattr(config, f.name)) for f in dataclasses.fields(config)}


def describe(cls) -> list[tuple[str, str, Any, str]]:
    """(name, type, default, help) for every field, for `suite list algos`."""
    hints = _hints(cls)
    rows = []
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        if typing.get_origin(hint) is Literal:
            name = " | ".join(map(str, typing.get_args(hint)))
        else:
            name = getattr(hint, "__name__", None) or str(hint).replace("typing.", "")
        rows.append((f.name, name, f.default, f.metadata.get("help", "")))
    return rows


def _jsonable(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value
