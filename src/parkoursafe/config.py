"""Typed configuration: YAML files loaded into (nested) dataclasses.

Every config is a frozen dataclass. A field may carry ``metadata={"range": (lo, hi)}``
(inclusive, either end ``None``) or ``metadata={"choices": (...)}``. Loading rejects
unknown keys, wrong types and out-of-range values with a :class:`ConfigError` that names
the file and the dotted key, so a typo in a YAML file never silently becomes a default.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


class ConfigError(ValueError):
  """A config value is missing, unknown, of the wrong type or out of range."""

  def __init__(self, source: str, key: str, message: str):
    self.source, self.key = source, key
    super().__init__(f"{source}: key '{key}': {message}")


def bounded(default: Any, lo: float | None = None, hi: float | None = None, **kw) -> Any:
  """A dataclass field with an inclusive numeric range checked on load and construction."""
  return dataclasses.field(default=default, metadata={"range": (lo, hi)}, **kw)


def choice(default: str, choices: tuple[str, ...]) -> Any:
  return dataclasses.field(default=default, metadata={"choices": tuple(choices)})


def _type_name(tp: Any) -> str:
  return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _convert(value: Any, tp: Any, source: str, key: str) -> Any:
  """Converts a YAML value to the annotated type, or raises ConfigError."""
  origin = typing.get_origin(tp)
  args = typing.get_args(tp)
  if tp is Any:
    return value
  if origin in (typing.Union, types.UnionType):
    if value is None and type(None) in args:
      return None
    errors = []
    for arg in args:
      if arg is type(None):
        continue
      try:
        return _convert(value, arg, source, key)
      except ConfigError as e:
        errors.append(str(e))
    raise ConfigError(source, key, f"expected {_type_name(tp)}, got {value!r}")
  if dataclasses.is_dataclass(tp):
    if not isinstance(value, dict):
      raise ConfigError(source, key, f"expected a mapping for {tp.__name__}, got {type(value).__name__}")
    return _from_dict(tp, value, source, key + ".")
  if origin in (tuple, list):
    if not isinstance(value, (list, tuple)):
      raise ConfigError(source, key, f"expected a list, got {type(value).__name__} {value!r}")
    if origin is tuple and args and args[-1] is not Ellipsis:
      if len(value) != len(args):
        raise ConfigError(source, key, f"expected {len(args)} items, got {len(value)}")
      items = [_convert(v, a, source, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args))]
    else:
      item_tp = args[0] if args else Any
      items = [_convert(v, item_tp, source, f"{key}[{i}]") for i, v in enumerate(value)]
    return tuple(items) if origin is tuple else items
  if origin is dict:
    if not isinstance(value, dict):
      raise ConfigError(source, key, f"expected a mapping, got {type(value).__name__}")
    kt, vt = args if args else (Any, Any)
    return {_convert(k, kt, source, key): _convert(v, vt, source, f"{key}.{k}") for k, v in value.items()}
  if tp is bool:
    if not isinstance(value, bool):
      raise ConfigError(source, key, f"expected a bool, got {value!r}")
    return value
  if tp is int:
    if isinstance(value, bool) or not isinstance(value, int):
      raise ConfigError(source, key, f"expected an int, got {value!r}")
    return value
  if tp is float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
      raise ConfigError(source, key, f"expected a number, got {value!r}")
    return float(value)
  if tp is str:
    if not isinstance(value, str):
      raise ConfigError(source, key, f"expected a string, got {value!r}")
    return value
  raise ConfigError(source, key, f"unsupported annotation {_type_name(tp)}")


def _check_field(f: dataclasses.Field, value: Any, source: str, key: str) -> None:
  rng = f.metadata.get("range")
  if rng is not None and value is not None:
    lo, hi = rng
    vals = value if isinstance(value, (tuple, list)) else (value,)
    for v in vals:
      if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ConfigError(source, key, f"value {value!r} outside the allowed range [{lo}, {hi}]")
  choices = f.metadata.get("choices")
  if choices is not None and value not in choices:
    raise ConfigError(source, key, f"value {value!r} is not one of {list(choices)}")


def _from_dict(cls: type[T], data: dict, source: str, prefix: str = "") -> T:
  hints = typing.get_type_hints(cls)
  fields = {f.name: f for f in dataclasses.fields(cls)}
  for k in data:
    if k not in fields:
      raise ConfigError(source, prefix + str(k), f"unknown key for {cls.__name__}; known keys: {sorted(fields)}")
  kwargs = {}
  for name, f in fields.items():
    key = prefix + name
    if name in data:
      kwargs[name] = _convert(data[name], hints[name], source, key)
    elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
      raise ConfigError(source, key, "required key is missing")
  try:
    obj = cls(**kwargs)
  except ConfigError:
    raise
  except ValueError as e:  # __post_init__ cross-field checks
    raise ConfigError(source, prefix.rstrip(".") or cls.__name__, str(e)) from None
  validate(obj, source, prefix)
  return obj


def validate(obj: Any, source: str = "<config>", prefix: str = "") -> None:
  """Checks the declared ranges and choices of a dataclass instance (recursively)."""
  for f in dataclasses.fields(obj):
    value = getattr(obj, f.name)
    _check_field(f, value, source, prefix + f.name)
    if dataclasses.is_dataclass(value):
      validate(value, source, prefix + f.name + ".")


def from_dict(cls: type[T], data: dict | None, source: str = "<dict>") -> T:
  return _from_dict(cls, data or {}, source)


def load(cls: type[T], path: str | Path) -> T:
  """Loads a YAML file into ``cls``; errors name the file and the key."""
  path = Path(path)
  if not path.is_file():
    raise FileNotFoundError(f"config file not found: {path}")
  try:
    data = yaml.safe_load(path.read_text())
  except yaml.YAMLError as e:
    raise ConfigError(str(path), "<file>", f"invalid YAML: {e}") from None
  if data is not None and not isinstance(data, dict):
    raise ConfigError(str(path), "<root>", f"expected a mapping at the top level, got {type(data).__name__}")
  return _from_dict(cls, data or {}, str(path))


def to_dict(obj: Any) -> dict:
  """Plain-data view of a config (for logs, checkpoints and result metadata)."""

  def conv(v):
    if dataclasses.is_dataclass(v):
      return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)}
    if isinstance(v, (tuple, list)):
      return [conv(x) for x in v]
    if isinstance(v, dict):
      return {k: conv(x) for k, x in v.items()}
    return v

  return conv(obj)
