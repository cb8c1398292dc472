"""Typed configuration: frozen dataclasses, overridden by a TOML file, then by ``key=value`` pairs.

The order is always defaults, then ``--config FILE``, then ``--set key=value`` (dotted keys reach
nested sections: ``imu.heading_rw_deg_per_sqrt_s=0.1``). Values are checked against the field's
annotated type; an unknown key or a value of the wrong type raises :class:`ConfigError` naming
the key and the allowed names. :func:`dump_toml` writes the resolved configuration next to every
result.
"""
from __future__ import annotations

import dataclasses
import json
import math
import re
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

from .errors import ConfigError

#: Largest config file read, bytes (real ones are a few KB).
MAX_CONFIG_BYTES = 16 * 1024**2


def to_dict(cfg: Any) -> dict:
    """A nested plain dict of a (frozen) dataclass config; tuples become lists."""
    out = {}
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if dataclasses.is_dataclass(v):
            out[f.name] = to_dict(v)
        elif isinstance(v, tuple):
            out[f.name] = list(v)
        elif isinstance(v, Path):
            out[f.name] = str(v)
        else:
            out[f.name] = v
    return out


def _hints(cls) -> dict:
    try:
        return typing.get_type_hints(cls)
    except Exception:  # pragma: no cover - forward references we cannot resolve
        return {f.name: f.type for f in dataclasses.fields(cls)}


def _coerce(value: Any, tp: Any, key: str) -> Any:
    """Convert ``value`` (from TOML or a CLI string) to the annotated type ``tp``."""
    origin = get_origin(tp)
    if origin is Literal:
        return _coerce_literal(value, tp, key)
    if origin in (typing.Union, types.UnionType):
        return _coerce_union(value, tp, key)
    if origin in (tuple, list):
        return _coerce_sequence(value, tp, origin, key)
    scalar = _SCALARS.get(tp)
    return scalar(value, key) if scalar is not None else value


def _coerce_literal(value: Any, tp: Any, key: str) -> Any:
    allowed = get_args(tp)
    if isinstance(value, str) and value not in allowed:
        # a CLI value such as "1" for Literal[1, 2]
        for a in allowed:
            if str(a) == value:
                return a
    if value not in allowed:
        raise ConfigError(f"config key '{key}': {_short(value)} is not one of {', '.join(map(repr, allowed))}")
    return value


def _coerce_union(value: Any, tp: Any, key: str) -> Any:
    """The first member of ``tp`` that takes ``value`` (None, "none" and "null" for an optional)."""
    args = get_args(tp)
    if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
        if type(None) in args:
            return None
    for a in args:
        if a is type(None):
            continue
        try:
            return _coerce(value, a, key)
        except ConfigError:
            continue
    raise ConfigError(f"config key '{key}': {_short(value)} fits none of {tp}")


def _coerce_sequence(value: Any, tp: Any, origin: Any, key: str) -> Any:
    """A list or tuple from TOML, a JSON list or comma-separated values, each item coerced."""
    if isinstance(value, str):
        s = value.strip()
        if s.startswith("["):
            try:
                value = json.loads(s)
            except json.JSONDecodeError as e:
                raise ConfigError(f"config key '{key}': cannot parse {_short(value)} as a list: {e}") from None
        else:
            value = [p for p in (x.strip() for x in s.split(",")) if p]
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f"config key '{key}': expected a list, got {_short(value)}")
    args = get_args(tp)
    if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        return tuple(_coerce(v, args[0], key) for v in value)
    if origin is tuple and args:
        if len(args) != len(value):
            raise ConfigError(f"config key '{key}': expected {len(args)} values, got {len(value)}")
        return tuple(_coerce(v, a, key) for v, a in zip(value, args))
    inner = args[0] if args else Any
    return [_coerce(v, inner, key) for v in value]


def _coerce_bool(value: Any, key: str) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.lower() in ("true", "1", "yes", "on"):
        return True
    if isinstance(value, str) and value.lower() in ("false", "0", "no", "off"):
        return False
    raise ConfigError(f"config key '{key}': expected true or false, got {_short(value)}")


def _coerce_int(value: Any, key: str) -> int:
    if isinstance(value, bool):
        raise ConfigError(f"config key '{key}': expected an integer, got {_short(value)}")
    try:
        if isinstance(value, float) and not value.is_integer():
            raise ValueError
        return int(value)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"config key '{key}': expected an integer, got {_short(value)}") from None


def _coerce_float(value: Any, key: str) -> float:
    if isinstance(value, bool):
        raise ConfigError(f"config key '{key}': expected a number, got {_short(value)}")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"config key '{key}': expected a number, got {_short(value)}") from None
    if not math.isfinite(x):
        raise ConfigError(f"config key '{key}': expected a finite number, got {_short(value)}")
    return x


_SCALARS = {bool: _coerce_bool, int: _coerce_int, float: _coerce_float,
            str: lambda value, key: str(value), Path: lambda value, key: Path(value)}


def merge(cfg: Any, updates: dict, prefix: str = "") -> Any:
    """A copy of dataclass ``cfg`` with the nested ``updates`` applied and type-checked."""
    if not isinstance(updates, dict):
        raise ConfigError(f"config section '{prefix.rstrip('.')}' must be a table, got {_short(updates)}")
    hints = _hints(type(cfg))
    names = {f.name for f in dataclasses.fields(cfg)}
    changes = {}
    for k, v in updates.items():
        key = prefix + k
        if k not in names:
            raise ConfigError(f"unknown config key '{key}' (known here: {', '.join(sorted(names))})")
        cur = getattr(cfg, k)
        if dataclasses.is_dataclass(cur):
            changes[k] = merge(cur, v, key + ".")
        else:
            changes[k] = _coerce(v, hints.get(k, Any), key)
    try:
        new = dataclasses.replace(cfg, **changes)
        if callable(getattr(new, "validate", None)):  # sections checked when used (TapeConfig, ...)
            new.validate()
        return new
    except (ValueError, TypeError, ConfigError) as e:  # __post_init__ range checks
        msg = " ".join(str(e).split())
        # "ScenarioConfig.rate_hz must ..." names the field by its class: name it by its key
        named = re.sub(rf"\b{re.escape(type(cfg).__name__)}\.(\w+)", lambda m: f"'{prefix}{m.group(1)}'", msg)
        if named != msg and named.startswith("'"):
            raise ConfigError(f"config key {named}") from None
        first = re.match(r"(\w+)\b(.*)$", msg)  # "iterations must be ..." names a field of this section
        if first and first.group(1) in names:
            raise ConfigError(f"config key '{prefix}{first.group(1)}'{first.group(2)}") from None
        raise ConfigError(f"config section '{prefix.rstrip('.') or 'top level'}': {named}") from None


def parse_set_options(pairs: list[str]) -> dict:
    """``["a.b=1", "c=x"]`` to the nested dict ``{"a": {"b": "1"}, "c": "x"}``."""
    out: dict = {}
    for p in pairs or []:
        if "=" not in p:
            raise ConfigError(f"--set expects key=value, got {_short(p)}")
        key, value = p.split("=", 1)
        key = key.strip()
        if not key:
            raise ConfigError(f"--set expects key=value, got {_short(p)}")
        d = out
        parts = key.split(".")
        for part in parts[:-1]:
            d = d.setdefault(part, {})
            if not isinstance(d, dict):
                raise ConfigError(f"--set {key}: '{part}' is both a value and a section")
        d[parts[-1]] = value.strip()
    return out


def _short(value: Any, width: int = 60) -> str:
    text = " ".join(repr(value).split())
    return text if len(text) <= width else text[:width - 3] + "..."


def load_file(path: str | Path) -> dict:
    """Read a TOML (or ``.json``) config file into a nested dict. Every fault is one
    :class:`ConfigError` line naming the file (and the line of a syntax error): a missing file,
    a folder, a file larger than :data:`MAX_CONFIG_BYTES`, bytes that are not UTF-8, invalid
    TOML/JSON, nesting too deep to parse, or a document that is not a table."""
    p = Path(path)
    kind = "JSON" if p.suffix.lower() == ".json" else "TOML"
    if not p.exists():
        raise ConfigError(f"{p}: config file is missing")
    if p.is_dir():
        raise ConfigError(f"{p}: is a folder, not a {kind} config file")
    if not p.is_file():
        raise ConfigError(f"{p}: is not a regular file (a {kind} config file is expected)")
    try:
        size = p.stat().st_size
        if size > MAX_CONFIG_BYTES:
            raise ConfigError(f"{p}: is {size / 1024**2:.3g} MiB, more than the limit of "
                              f"{MAX_CONFIG_BYTES / 1024**2:g} MiB for a config file")
        raw = p.read_bytes()
    except OSError as e:
        raise ConfigError(f"{p}: cannot be read: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(f"{p}: is not a UTF-8 {kind} file (byte {e.start} is not UTF-8 text)") from None
    try:
        data = json.loads(text) if kind == "JSON" else tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        msg = " ".join(str(e).split())
        m = re.search(r"\s*\(at line (\d+), column (\d+)\)", msg)
        if m:
            msg = f"line {m.group(1)}: cannot parse config (not valid TOML, column {m.group(2)}): " + \
                  msg[:m.start()] + msg[m.end():]
        else:
            msg = "cannot parse config (not valid TOML): " + msg
        raise ConfigError(f"{p}: {msg}") from None
    except json.JSONDecodeError as e:
        raise ConfigError(f"{p}: line {e.lineno}: cannot parse config (not valid JSON, column {e.colno}): "
                          f"{e.msg}") from None
    except RecursionError:
        raise ConfigError(f"{p}: cannot parse config: nested too deeply") from None
    except (ValueError, MemoryError) as e:
        raise ConfigError(f"{p}: cannot parse config: {' '.join(str(e).split())[:160]}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: must hold a table of settings, got {type(data).__name__}")
    return data


def resolve(default: Any, file: str | Path | None = None, sets: list[str] | None = None) -> Any:
    """Defaults, then the file, then ``key=value`` overrides."""
    cfg = default
    if file is not None:
        data = load_file(file)
        try:
            cfg = merge(cfg, data)
        except ConfigError as e:  # name the file the bad key came from
            raise ConfigError(f"{file}: {e}") from None
    if sets:
        cfg = merge(cfg, parse_set_options(sets))
    return cfg


def _toml_value(v: Any) -> Any:
    if v is None:
        return "none"
    return v


def dump_toml(cfg: Any, path: str | Path | None = None) -> str:
    """TOML text of a config (``None`` written as the string "none"); written to ``path`` if given."""
    import tomli_w

    def clean(d):
        return {k: (clean(v) if isinstance(v, dict) else _toml_value(v)) for k, v in d.items()}

    text = tomli_w.dumps(clean(to_dict(cfg)))
    if path is not None:
        Path(path).write_text(text)
    return text
