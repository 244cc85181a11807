"""Strict loading of frozen dataclass configurations from YAML files or mappings.

Every configuration of the project (``configs/<kind>/<name>.yaml``) maps one-to-one onto a frozen dataclass. The
loader rejects unknown keys, missing keys without a default, and values of the wrong type, naming the key, the
file and the expected type. Values are converted only where no information is lost (an int for a float field, a
list for a tuple field).
"""

from __future__ import annotations

import collections.abc
import dataclasses
import hashlib
import json
import math
import types
import typing
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any, Literal, TypeVar, get_args, get_origin, get_type_hints

from relopush_env.checks import as_float, check_keys, describe
from relopush_env.errors import ConfigError
from relopush_env.reading import parse_yaml, read_text

T = TypeVar("T")

#: Largest magnitude of an integer value (NumPy's int64 holds it).
MAX_INT = 2**63 - 1
#: Configuration kinds, each a folder of ``configs/``.
CONFIG_KINDS = ("robot", "planner", "env", "train", "agents", "families", "splits")


def check_range(
    owner: str,
    field: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    open_low: bool = False,
    open_high: bool = False,
    integer: bool = False,
) -> None:
    """Check one configuration value against its range; the one error format of every configuration.

    Args:
        owner: What the value belongs to (``collision``, ``robot 'mushr'``), the start of the message.
        field: The field name.
        value: The value.
        low: Least allowed value (``None``: no lower bound).
        high: Largest allowed value (``None``: no upper bound).
        open_low: Exclude ``low`` itself.
        open_high: Exclude ``high`` itself.
        integer: The value must be an integer (not a bool).

    Raises:
        ConfigError: ``"<owner>: <field> must be <expected>, got <value>"``, e.g. ``collision: sample_step must
            be a number in (0, 0.05], got 0.1``; non-finite numbers and bools are always refused.
    """
    kind = "an integer" if integer else "a number"
    if low is not None and high is not None:
        expected = f"{kind} in {'(' if open_low else '['}{low:g}, {high:g}{')' if open_high else ']'}"
    elif low is not None:
        expected = f"{kind} {'>' if open_low else '>='} {low:g}"
    elif high is not None:
        expected = f"{kind} {'<' if open_high else '<='} {high:g}"
    else:
        expected = f"a finite {kind[2:].lstrip()}" if not integer else kind
    v = as_float(value, int if integer else (int, float))
    if v is None or not (
        math.isfinite(v)
        and (low is None or (v > low if open_low else v >= low))
        and (high is None or (v < high if open_high else v <= high))
    ):
        raise ConfigError(f"{owner}: {field} must be {expected}, got {value!r}")


def check_fields(
    config: Any,
    owner: str,
    fields: tuple[str, ...],
    low: float | None = None,
    high: float | None = None,
    *,
    open_low: bool = False,
    open_high: bool = False,
    integer: bool = False,
) -> None:
    """:func:`check_range` on several fields of one configuration that share a range."""
    for name in fields:
        check_range(owner, name, getattr(config, name), low, high, open_low=open_low, open_high=open_high,
                    integer=integer)  # fmt: skip


def check_choice(owner: str, field: str, value: Any, choices: Sequence[object]) -> None:
    """Check that one configuration value is one of a few choices, in the error format of :func:`check_range`.

    For settings typed as a ``Literal``: the YAML loader checks those already, a dataclass built in Python does
    not.

    Raises:
        ConfigError: ``"<owner>: <field> must be one of <choices>, got <value>"``, e.g. ``prerelocation: mode
            must be one of none, straight, optimized, seeded, got 'sideways'``.
    """
    if isinstance(value, bool) or value not in tuple(choices):
        raise ConfigError(f"{owner}: {field} must be one of {', '.join(str(c) for c in choices)}, got {value!r}")


def config_dir(kind: str) -> Path:
    """The folder of shipped configurations of one kind (``robot``, ``planner``, ``env``, ``train``)."""
    if kind not in CONFIG_KINDS:
        raise ConfigError(f"unknown configuration kind {kind!r}; expected one of {', '.join(CONFIG_KINDS)}")
    return Path(str(resources.files("relopush_configs").joinpath(kind)))


def available_configs(kind: str) -> tuple[str, ...]:
    """Names of the shipped configurations of one kind, sorted."""
    d = config_dir(kind)
    return tuple(sorted(p.stem for p in d.glob("*.yaml"))) if d.is_dir() else ()


def resolve_config(kind: str, name_or_path: str | Path) -> Path:
    """Find a configuration file: a path to a YAML file, or the name of a shipped one (``mushr``).

    Raises:
        ConfigError: Neither a file nor a shipped name; the message lists the shipped names.
    """
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") and p.is_file():
        return p
    candidate = config_dir(kind) / f"{name_or_path}.yaml"
    if candidate.is_file():
        return candidate
    names = ", ".join(available_configs(kind)) or "none"
    raise ConfigError(f"no {kind} configuration {str(name_or_path)!r} (a YAML file, or one of: {names})")


def read_yaml_mapping(path: Path) -> dict[str, Any]:
    """Read a YAML file whose top level is a mapping (:func:`relopush_env.reading.parse_yaml`: ``1e9`` is a number).

    Raises:
        ConfigError: One line naming the file: unreadable, not UTF-8, a YAML syntax error, nesting too deep, or a
            top level that is not a mapping.
    """
    data = parse_yaml(read_text(path, ConfigError), str(path), ConfigError)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of keys to values at the top level, got {type(data).__name__}")
    return data


def load_config(cls: type[T], kind: str, name_or_path: str | Path, **overrides: Any) -> T:
    """Load a configuration dataclass from a shipped name or a YAML file.

    Args:
        cls: The frozen dataclass to build.
        kind: The configuration kind (folder of ``configs/``).
        name_or_path: A shipped configuration name or a path to a YAML file.
        **overrides: Keys that replace values of the file (checked like the file's).

    Returns:
        The dataclass instance.

    Raises:
        ConfigError: The file is missing or malformed, or a key is unknown or of the wrong type.
    """
    path = resolve_config(kind, name_or_path)
    data = read_yaml_mapping(path)
    data.update(overrides)
    return from_mapping(cls, data, where=config_origin(path, overrides))


def config_origin(path: Path, overrides: Mapping[str, Any]) -> str:
    """Where a configuration's values come from, for its error messages: the file, and the keys given beside it.

    A bad value of a keyword argument is then not blamed on the file alone (``configs/env/rearrange.yaml with
    keyword arguments ['max_boxes']``).
    """
    return f"{path}" + (f" with keyword arguments {sorted(overrides)}" if overrides else "")


def from_mapping(cls: type[T], data: Mapping[str, Any], where: str = "<mapping>") -> T:
    """Build a dataclass from a mapping, rejecting unknown keys and mistyped values.

    Args:
        cls: A dataclass type. Nested dataclass fields are built from nested mappings.
        data: Keys and values, e.g. parsed YAML.
        where: Where the mapping comes from (a file name), for error messages.

    Returns:
        The dataclass instance; ``__post_init__`` validation of the class runs as usual.

    Raises:
        ConfigError: Naming the key, ``where`` and the expected type.
    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected a mapping for {cls.__name__}, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    # Missing keys are checked field by field below, so that a bad value of an earlier field is reported first.
    check_keys(data, where, sorted(fields), (), ConfigError, of=f" for {cls.__name__}", shown=repr)
    hints = get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for name, f in fields.items():
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{where}: missing key {name!r} for {cls.__name__}")
            continue
        kwargs[name] = _convert(data[name], hints[name], f"{where}: key {name!r}")
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        # The class's own checks (``__post_init__``) name the field; this names the file it came from.
        raise ConfigError(f"{where}: {exc}") from None


def config_digest(obj: Any) -> str:
    """A short hash of a configuration's values: the identity of a configuration in result tables."""
    return hashlib.sha256(json.dumps(to_mapping(obj), sort_keys=True).encode()).hexdigest()[:16]


def to_mapping(obj: Any) -> dict[str, Any]:
    """A dataclass as a plain mapping of YAML/JSON-able values (tuples become lists)."""

    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, tuple | list):
            return [plain(x) for x in v]
        return v

    out = plain(obj)
    assert isinstance(out, dict)
    return out


def type_name(tp: Any) -> str:
    """A field type as configuration files spell it and the loader's messages name it (``float or null``)."""
    origin = get_origin(tp)
    if origin is Literal:
        return " or ".join(repr(a) for a in get_args(tp))
    if origin in (typing.Union, types.UnionType):
        return " or ".join(type_name(a) for a in get_args(tp))
    if origin is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"list of {type_name(args[0])}"
        return f"list of {len(args)} values ({', '.join(type_name(a) for a in args)})"
    if tp is type(None):
        return "null"
    if origin in (dict, collections.abc.Mapping):
        return "mapping"
    return getattr(tp, "__name__", str(tp))


def _convert(value: Any, tp: Any, where: str) -> Any:
    origin = get_origin(tp)
    expected = f"{where}: expected {type_name(tp)}, got {describe(value)}"
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        others = [a for a in get_args(tp) if a is not type(None)]
        if value is not None and len(others) == 1 and dataclasses.is_dataclass(others[0]):
            # An optional section given: its own error (a bad key inside it) says more than "expected X or null".
            return _convert(value, others[0], where)
        for arg in get_args(tp):
            try:
                return _convert(value, arg, where)
            except ConfigError:
                continue
        raise ConfigError(expected)
    if tp is type(None):
        if value is None:
            return None
        raise ConfigError(expected)
    if origin is Literal:
        if value in get_args(tp) and not isinstance(value, bool):
            return value
        raise ConfigError(expected)
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(expected)
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            if not -MAX_INT <= value <= MAX_INT:
                raise ConfigError(f"{where}: expected an integer of magnitude below 2**63, got {describe(value)}")
            return value
        raise ConfigError(expected)
    if tp is float:
        v = as_float(value, (int, float))
        if v is None:
            raise ConfigError(expected)
        if not math.isfinite(v):
            raise ConfigError(f"{where}: expected a finite number, got {describe(value)}")
        return v
    if tp is str:
        if isinstance(value, str):
            return value
        raise ConfigError(expected)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(expected)
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(expected)
        return tuple(_convert(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(expected)
        return from_mapping(tp, value, where=where)  # type: ignore[arg-type]
    if origin in (dict, collections.abc.Mapping):
        if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
            raise ConfigError(expected)
        value_type = get_args(tp)[1] if get_args(tp) else Any
        return {k: _convert(v, value_type, f"{where}.{k}") for k, v in value.items()}
    raise TypeError(f"{where}: unsupported field type {tp!r}")
