"""Typed configs: dataclasses loaded strictly from YAML-style dicts.

A typo in a YAML file or a ``--set`` override is an error that names the bad key and the closest valid
choices, raised at load time, before anything is built or written.
"""

from __future__ import annotations

import dataclasses
import difflib
import re
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

from tron1_env.utils.files import atomic_write

T = TypeVar("T")
FLOAT_WITH_EXPONENT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


class ConfigError(ValueError):
    """A config key or value that does not fit its typed structure."""


def suggest(name: str, choices) -> str:
    """A ' (did you mean ...?)' hint naming the closest valid choices, and the full list."""
    choices = sorted(choices)
    close = difflib.get_close_matches(name, choices, n=3, cutoff=0.5)
    hint = f" Did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    return f"{hint} Valid choices: {', '.join(choices)}."


def _is_dataclass_type(tp) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _convert(value: Any, tp, path: str):
    """Convert ``value`` to the annotated type ``tp`` (recursively for dataclasses and containers)."""
    origin = typing.get_origin(tp)
    if tp is Any:
        return value
    if _is_dataclass_type(tp):
        if isinstance(value, tp):
            return value
        if not isinstance(value, dict):
            raise ConfigError(f"'{path}' must be a mapping for {tp.__name__}, got {value!r}.")
        return from_dict(tp, value, path)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, path)
            except ConfigError as err:
                errors.append(str(err))
        errors = list(dict.fromkeys(errors))  # e.g. tuple[int, ...] | list[int] both say "must be a list"
        if len(errors) == 1:
            raise ConfigError(errors[0])
        raise ConfigError(f"'{path}' = {value!r} fits none of {tp}: {'; '.join(errors)}")
    if origin is typing.Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            raise ConfigError(f"'{path}' = {value!r} is not allowed.{suggest(str(value), map(str, choices))}")
        return value
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            example = f"[{value}]" if isinstance(value, str) and "," in value else "[1, 2]"
            raise ConfigError(f"'{path}' must be a list, got {value!r}: write it in brackets, e.g. {example}.")
        (item_tp, *_) = typing.get_args(tp) or (Any,)
        items = [_convert(v, item_tp, f"{path}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items  # YAML gives lists: a tuple field stays a tuple
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"'{path}' must be a mapping, got {value!r}.")
        _, val_tp = typing.get_args(tp) or (str, Any)
        return {str(k): _convert(v, val_tp, f"{path}.{k}") for k, v in value.items()}
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"'{path}' must be a number, got {value!r}.")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"'{path}' must be an integer, got {value!r}.")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"'{path}' must be true or false, got {value!r}.")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"'{path}' must be a string, got {value!r}.")
        return value
    return value


def from_dict(cls: type[T], data: dict, path: str = "") -> T:
    """Build dataclass ``cls`` from ``data``; unknown keys and wrong types raise :class:`ConfigError`."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    kwargs = {}
    for key, value in data.items():
        key_path = f"{path}.{key}" if path else key
        if key not in fields:
            raise ConfigError(f"Unknown config key '{key_path}'.{suggest(key, fields)}")
        kwargs[key] = _convert(value, hints[key], key_path)
    return cls(**kwargs)


def to_dict(cfg) -> dict:
    """A plain (YAML-serialisable) dict of a dataclass config: tuples become lists, as YAML writes them."""
    return _plain(dataclasses.asdict(cfg))


def _plain(node: Any) -> Any:
    if isinstance(node, dict):
        return {k: _plain(v) for k, v in node.items()}
    if isinstance(node, (list, tuple)):
        return [_plain(v) for v in node]
    return node


def merge(cfg: T, updates: dict, path: str = "") -> T:
    """A copy of dataclass ``cfg`` with a nested dict of ``updates`` applied (strictly checked).

    Nested dataclasses merge field by field; a plain-dict field (e.g. reward weights) gains or replaces keys.
    """
    hints = typing.get_type_hints(type(cfg))
    fields = {f.name for f in dataclasses.fields(cfg) if f.init}
    changes = {}
    for key, value in updates.items():
        key_path = f"{path}.{key}" if path else key
        if key not in fields:
            raise ConfigError(f"Unknown config key '{key_path}'.{suggest(key, fields)}")
        current = getattr(cfg, key)
        if dataclasses.is_dataclass(current) and isinstance(value, dict):
            changes[key] = merge(current, value, key_path)
        elif isinstance(current, dict) and isinstance(value, dict):
            changes[key] = {**current, **_convert(value, hints[key], key_path)}
        else:
            changes[key] = _convert(value, hints[key], key_path)
    return dataclasses.replace(cfg, **changes)


def dotted_to_nested(overrides: dict[str, Any]) -> dict:
    """``{"a.b": 1}`` -> ``{"a": {"b": 1}}``."""
    nested: dict = {}
    for dotted, value in overrides.items():
        node = nested
        *parents, leaf = dotted.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return nested


def parse_assignment(text: str) -> tuple[str, Any]:
    """Parse ``key.path=value`` with the value read as YAML (``1e-3``, ``[1, 2]``, ``true``...)."""
    if "=" not in text:
        raise ConfigError(f"Override '{text}' must look like key.path=value.")
    key, raw = text.split("=", 1)
    value = yaml.safe_load(raw)
    if isinstance(value, str) and FLOAT_WITH_EXPONENT.match(value):
        value = float(value)  # YAML 1.1 reads 1e-3 (no dot) as a string
    return key.strip(), value


def load_yaml(path: str | Path) -> dict:
    """The mapping in the YAML file ``path``; a missing file or a syntax error is a :class:`ConfigError` naming the
    file (and the line)."""
    try:
        with open(path) as f:
            data = yaml.safe_load(f) or {}
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file.") from None
    except IsADirectoryError:
        raise ConfigError(f"{path} is a directory, not a YAML file.") from None
    except yaml.YAMLError as err:
        raise ConfigError(yaml_error_message(path, err)) from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path} must hold a mapping at its top level.")
    return data


def yaml_error_message(path: str | Path, err: yaml.YAMLError) -> str:
    """``<path>, line <n>: YAML syntax error (<problem>): fix that line.``"""
    mark = getattr(err, "problem_mark", None)
    where = f"{path}, line {mark.line + 1}" if mark is not None else str(path)
    problem = getattr(err, "problem", None) or str(err).splitlines()[0]
    return f"{where}: YAML syntax error ({problem}): fix that line."


def save_yaml(data: dict, path: str | Path) -> None:
    """Write ``data`` to ``path`` atomically: a full disk or a kill leaves the previous file, never a cut-off one."""
    atomic_write(path, lambda f: yaml.safe_dump(data, f, sort_keys=False))
