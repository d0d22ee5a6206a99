"""Typed YAML → frozen dataclasses: strict keys and types, ranged fields (``ranged``), with
errors naming the file and the key path (``sea_hil.config`` uses it for its sections)."""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import field
from typing import Any, Literal, Union, get_args, get_origin

from sea_hil.errors import ConfigError


def rng(lo: float | None = None, hi: float | None = None, *, open_lo: bool = False) -> Any:
    """Field metadata: the closed range [lo, hi] (open at lo with ``open_lo``); None: no bound."""
    return {"lo": lo, "hi": hi, "open_lo": open_lo}


def ranged(default: Any, **limits: Any) -> Any:
    """A dataclass field with a default and a range (``rng``) that ``check_ranges`` checks."""
    return field(default=default, metadata=rng(**limits))


POSITIVE = {"lo": 0.0, "open_lo": True}
NONNEG = {"lo": 0.0}


def _type_name(tp: Any) -> str:
    if get_origin(tp) is Literal:
        return " | ".join(repr(a) for a in get_args(tp))
    if get_origin(tp) in (Union, types.UnionType):
        return " or ".join("null" if a is type(None) else _type_name(a) for a in get_args(tp))
    return {float: "number", int: "integer", bool: "boolean", str: "string"}.get(
        tp, getattr(tp, "__name__", str(tp))
    )


def build(
    cls: Any, data: Any, source: str, path: str, replaced: Mapping[str, str] | None = None
) -> Any:
    """``cls`` (a dataclass) from YAML ``data`` at key ``path``, strictly typed; a key in
    ``replaced`` (dotted path → message, ``{}`` the value given) is refused with its message."""
    replaced = replaced or {}
    where = f"{source}: {path or '<top level>'}"
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in data:
        dotted = f"{path + '.' if path else ''}{key}"
        if dotted in replaced:
            raise ConfigError(f"{source}: {dotted}: {replaced[dotted].format(data[key])}")
        if key not in fields:
            known = ", ".join(fields)
            raise ConfigError(
                f"{source}: {path + '.' if path else ''}{key}: unknown key (known: {known})"
            )
    kwargs = {}
    for name, value in data.items():
        kwargs[name] = _value(
            hints[name], value, source, f"{path + '.' if path else ''}{name}", replaced
        )
    return cls(**kwargs)


def _value(tp: Any, value: Any, source: str, path: str, replaced: Mapping[str, str]) -> Any:
    where = f"{source}: {path}"
    origin = get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return build(tp, value, source, path, replaced)
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if value is None and type(None) in args:
            return None
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _value(arg, value, source, path, replaced)
            except ConfigError:
                pass
        raise ConfigError(f"{where}: expected {_type_name(tp)}, got {value!r}")
    if origin is Literal:
        if value not in get_args(tp):
            raise ConfigError(f"{where}: expected one of {_type_name(tp)}, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{where}: must be finite, got {value!r}")
        return float(value)
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a mapping, got {value!r}")
        key_tp, value_tp = get_args(tp)
        return {_value(key_tp, k, source, path, replaced):
                _value(value_tp, v, source, f"{path}.{k}", replaced)
                for k, v in value.items()}  # fmt: skip
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    raise ConfigError(f"{where}: unsupported type {tp!r}")  # pragma: no cover


def check_ranges(obj: Any, source: str, path: str = "") -> None:
    """Raise ConfigError for a field of ``obj`` (nested dataclasses too) outside its ``rng``."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        key = f"{path + '.' if path else ''}{f.name}"
        if dataclasses.is_dataclass(value):
            check_ranges(value, source, key)
            continue
        lo, hi = f.metadata.get("lo"), f.metadata.get("hi")
        if value is None or isinstance(value, (bool, str)):
            continue
        if lo is not None and (value <= lo if f.metadata.get("open_lo") else value < lo):
            op = ">" if f.metadata.get("open_lo") else "≥"
            raise ConfigError(f"{source}: {key}: must be {op} {lo:g}, got {value:g}")
        if hi is not None and value > hi:
            raise ConfigError(f"{source}: {key}: must be ≤ {hi:g}, got {value:g}")
