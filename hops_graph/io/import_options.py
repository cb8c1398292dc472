"""The options of an import (:func:`check_options`): type- and range-checked and normalized
before any file is read, each refused with a :class:`~hops_graph.errors.ConfigError` naming it
as it is given on the CLI."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, NoReturn

from .. import limits
from ..core.capture import MOTIONS, ROLES
from ..errors import ConfigError
from .import_common import HEIGHT_RANGE_M, SCALE_RANGE, _is_number, _show, _to_float

#: The CLI flag of each option that has one; the others are given as ``--opt KEY=VALUE``.
OPTION_FLAGS: dict[str, str] = {"rate_hz": "--rate-hz", "camera_rate_hz": "--camera-rate-hz", "up": "--up",
                                "body": "--body", "model": "--model", "name": "--name"}


def _flag(name: str) -> str:
    return OPTION_FLAGS.get(name, f"--opt {name}")


def _bad_option(name: str, expected: str, value: Any) -> NoReturn:
    raise ConfigError(f"{_flag(name)}: expected {expected}, got {_show(value)}")


def _opt_number(name: str, v: Any, lo: float, hi: float, unit: str, lo_open: bool = False) -> float:
    expected = f"a number {'above' if lo_open else 'from'} {lo:g} {'up to' if lo_open else 'to'} {hi:g} {unit}"
    if isinstance(v, str):
        try:
            v = float(v)
        except ValueError:
            _bad_option(name, expected, v)
    if not _is_number(v):
        _bad_option(name, expected, v)
    x = _to_float(v)
    if not math.isfinite(x) or not ((lo < x) if lo_open else (lo <= x)) or not x <= hi:
        _bad_option(name, expected, v)
    return x


def _opt_rate(name: str, v: Any) -> float:
    if isinstance(v, bool) or not (_is_number(v) or isinstance(v, str)):
        _bad_option(name, f"a rate in Hz from {limits.MIN_RATE_HZ:g} to {limits.MAX_RATE_HZ:g}", v)
    return limits.check_rate(v, _flag(name))


def _opt_text(name: str, v: Any, what: str) -> str:
    if isinstance(v, Path):
        v = str(v)
    if isinstance(v, int) and not isinstance(v, bool):
        v = str(v)  # `--opt name=123` arrives as a number
    if not isinstance(v, str) or not v.strip():
        _bad_option(name, what, v)
    return v


def _opt_name(name: str, v: Any) -> str:
    """An object name given as an option: a plain folder name of at most MAX_NAME_CHARS."""
    v = _opt_text(name, v, "an object name")
    if len(v) > limits.MAX_NAME_CHARS:
        raise ConfigError(f"--opt {name}: the name has {len(v)} characters, more than the limit of "
                          f"{limits.MAX_NAME_CHARS} (hops_graph.limits.MAX_NAME_CHARS)")
    if v.startswith(".") or any(c in v for c in '/\\:*?"<>|') or not v.isprintable():
        raise ConfigError(f"--opt {name}: '{v[:40]}' is not a plain folder name (no '/', '\\', ':', "
                          "'*', '?', quotes, '<', '>', '|', control characters or a leading '.')")
    return v


def _opt_up(name: str, v: Any) -> str:
    if not isinstance(v, str) or v.lower() not in ("y", "z"):
        _bad_option(name, "y or z (the up axis of the source's world)", v)
    return v.lower()


def _opt_bool(name: str, v: Any) -> bool:
    if isinstance(v, bool):
        return v
    if isinstance(v, int) and v in (0, 1):
        return bool(v)
    if isinstance(v, str) and v.lower() in ("true", "false", "yes", "no", "on", "off"):
        return v.lower() in ("true", "yes", "on")
    _bad_option(name, "true or false", v)


def _opt_motion(name: str, v: Any) -> str:
    if not isinstance(v, str) or v not in MOTIONS:
        _bad_option(name, f"one of {', '.join(MOTIONS)}", v)
    return v


def _opt_model(name: str, v: Any) -> str | dict[str, str]:
    if isinstance(v, dict):
        if not v:
            _bad_option(name, "a model file, or object name -> model file", v)
        return {str(k): _opt_text(f"model.{k}", p, "a model file (mesh or point cloud)") for k, p in v.items()}
    return _opt_text(name, v, "a model file (mesh or point cloud)")


_OPTION_PARSERS: dict[str, Callable[[str, Any], Any]] = {
    "name": lambda n, v: _opt_text(n, v, "a capture name"),
    "camera_time_offset_s": lambda n, v: _opt_number(n, v, -limits.MAX_ABS_TIME_S, limits.MAX_ABS_TIME_S, "s"),
    "rate_hz": _opt_rate,
    "camera_rate_hz": _opt_rate,
    "up": _opt_up,
    "scene_up": _opt_up,
    "height_m": lambda n, v: _opt_number(n, v, *HEIGHT_RANGE_M, "m (the body's height)"),
    "scale": lambda n, v: _opt_number(n, v, *SCALE_RANGE, "m per file unit"),
    "max_dist_std_m": lambda n, v: _opt_number(n, v, 0.0, limits.MAX_POSITION_M, "m", lo_open=True),
    "body": lambda n, v: _opt_text(n, v, "a body motion file (.bvh, AMASS .npz, HPS .pkl, iReplica .json)"),
    "model": _opt_model,
    "object_name": lambda n, v: _opt_name(n, v),
    "motion": _opt_motion,
    "align_clocks": _opt_bool,
}

_COMMON = {"name", "camera_time_offset_s"}
#: The options of each kind (``role.ROLE`` / ``model.NAME`` stand for one option per role / object).
_OPTIONS: dict[str, set[str]] = {
    "hps": _COMMON | {"rate_hz", "camera_rate_hz", "up", "scene_up", "height_m"},
    "tum": _COMMON | {"body", "up", "rate_hz", "height_m", "scale", "align_clocks", "role.ROLE"},
    "amass": _COMMON | {"rate_hz", "up", "height_m"},
    "bvh": _COMMON | {"up", "scale", "role.ROLE"},
    "aria": _COMMON | {"body", "up", "rate_hz", "height_m", "scale", "camera_rate_hz", "max_dist_std_m",
                       "align_clocks", "role.ROLE"},
    "ireplica": _COMMON | {"up", "height_m", "model", "model.NAME", "object_name", "motion"},
}


def _known_options(kind: str) -> str:
    order = ["name", "body", "rate_hz", "camera_rate_hz", "up", "model"]
    keys = sorted(_OPTIONS[kind], key=lambda k: (order.index(k) if k in order else len(order), k))
    return ", ".join(OPTION_FLAGS.get(k, f"--opt {k}=...") if k in OPTION_FLAGS else f"--opt {k}=..."
                     for k in keys)


def check_options(kind: str, options: dict[str, Any]) -> dict[str, Any]:
    """The options of an import of ``kind``, type- and range-checked and normalized, before any
    file is read: ``model.NAME=FILE`` entries become a ``model`` dict, ``role.ROLE=JOINT``
    entries a ``roles`` dict. Raises :class:`ConfigError` naming the option as it is given on the
    CLI (``--rate-hz``, ``--opt scale``) and what is expected; an unknown option lists the known ones."""
    allowed = _OPTIONS[kind]
    out: dict[str, Any] = {}
    models: dict[str, str] = {}
    roles: dict[str, str] = {}
    unknown = []
    for key, value in options.items():
        key = str(key)
        head, dot, rest = key.partition(".")
        if dot and head == "model" and "model.NAME" in allowed and rest:
            models[rest] = _opt_text(key, value, "a model file (mesh or point cloud)")
        elif dot and head == "role" and "role.ROLE" in allowed and rest:
            if rest not in ROLES:
                raise ConfigError(f"--opt {key}: unknown role {rest!r} (roles: {', '.join(ROLES)})")
            roles[rest] = _opt_text(key, value, "a joint name of the BVH file")
        elif key in allowed and key in _OPTION_PARSERS:
            if value is not None:
                out[key] = _OPTION_PARSERS[key](key, value)
        else:
            unknown.append(key)
    if unknown:
        shown = ", ".join(_flag(k) for k in sorted(unknown))
        raise ConfigError(f"import kind '{kind}' takes no option {shown}; its options: {_known_options(kind)}")
    if models:
        base = out.get("model")
        if isinstance(base, str):
            raise ConfigError("--model FILE gives one model to every object; give either it or "
                              "--opt model.NAME=FILE per object, not both")
        out["model"] = {**(base or {}), **models}
    if roles:
        out["roles"] = roles
    return out
