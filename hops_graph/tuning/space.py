"""The search space of ``hops-graph tune`` (issue 13): which config keys vary, over what.

A TOML file with one table per config key of the tuned solver (dotted keys in quotes)::

    ["camera.pos_sigma_m"]
    low = 0.01
    high = 0.1
    log = true              # sample the logarithm uniformly (sigmas, scales)

    ["curvature.sigma"]
    low = 0.5
    high = 5.0

    ["lm.max_iterations"]
    type = "int"
    low = 10
    high = 60

    ["camera.kernel"]
    choices = ["huber", "cauchy"]

``type`` is ``float`` (default when ``low``/``high`` are given), ``int`` or ``categorical``
(default when ``choices`` is given). Every key must exist in the solver's config
(:func:`validate_space`), so a typo fails before the first trial, naming the file and the key.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ConfigError

KINDS = ("float", "int", "categorical")


@dataclass(frozen=True)
class Param:
    """One tuned config key: ``name`` (dotted, as ``--set`` takes it), ``kind`` (:data:`KINDS`),
    ``low``/``high`` (inclusive bounds, in the key's own unit), ``log`` (sample the logarithm),
    ``choices`` (categorical values)."""

    name: str
    kind: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    choices: tuple = ()

    def suggest(self, trial) -> Any:
        """The value an Optuna ``trial`` proposes for this key."""
        if self.kind == "float":
            return trial.suggest_float(self.name, self.low, self.high, log=self.log)
        if self.kind == "int":
            return trial.suggest_int(self.name, int(self.low), int(self.high), log=self.log)
        return trial.suggest_categorical(self.name, list(self.choices))


def _param(path: str, name: str, spec: Any) -> Param:
    where = f"{path}: [\"{name}\"]"
    if not isinstance(spec, dict):
        raise ConfigError(f"{where} must be a table (low/high/log/type or choices)")
    unknown = set(spec) - {"low", "high", "log", "type", "choices"}
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {sorted(unknown)} (known: low, high, log, type, choices)")
    kind = spec.get("type", "categorical" if "choices" in spec else "float")
    if kind not in KINDS:
        raise ConfigError(f"{where}: type {kind!r} is not one of {KINDS}")
    if kind == "categorical":
        choices = spec.get("choices")
        if not isinstance(choices, list) or not choices:
            raise ConfigError(f"{where}: a categorical key needs a non-empty 'choices' list")
        return Param(name, kind, choices=tuple(choices))
    try:
        low, high = float(spec["low"]), float(spec["high"])
    except KeyError as e:
        raise ConfigError(f"{where}: a {kind} key needs 'low' and 'high' (missing {e.args[0]!r})") from None
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: 'low' and 'high' must be numbers") from None
    log = bool(spec.get("log", False))
    if not low < high or (log and low <= 0):
        raise ConfigError(f"{where}: need low < high{' and low > 0 with log = true' if log else ''}, "
                          f"got low={low:g}, high={high:g}")
    if kind == "int" and (low != int(low) or high != int(high)):
        raise ConfigError(f"{where}: an int key needs whole 'low' and 'high'")
    return Param(name, kind, low, high, log)


def read_space(path: str | Path) -> tuple[Param, ...]:
    """The parameters of the space file ``path`` (module docstring); one :class:`ConfigError`
    naming the file and the key for every fault."""
    from ..config import load_file

    doc = load_file(path)
    if not doc:
        raise ConfigError(f"{path}: the search space is empty (one table per config key to tune)")
    return tuple(_param(str(path), name, spec) for name, spec in doc.items())


def validate_space(params: tuple[Param, ...], default_config: Any, path: str | Path = "space") -> None:
    """Raise :class:`ConfigError` naming ``path`` and the key when a parameter is not a key of
    ``default_config`` (the tuned solver's) or its bounds are refused by the config's checks."""
    from ..bench.routing import has_key
    from ..config import resolve

    for p in params:
        if not has_key(default_config, p.name):
            raise ConfigError(f"{path}: '{p.name}' is not a config key of this solver")
        probes = list(p.choices) if p.kind == "categorical" else [p.low, p.high]
        for v in probes:
            try:
                resolve(default_config, None, [f"{p.name}={as_set_value(v)}"])
            except ConfigError as e:
                raise ConfigError(f"{path}: '{p.name}' = {v!r} is refused: {e}") from None


def as_set_value(v: Any) -> str:
    """A value as ``--set`` takes it (``repr`` keeps floats exact)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


def to_sets(values: dict[str, Any]) -> list[str]:
    """``{"camera.pos_sigma_m": 0.03}`` to ``["camera.pos_sigma_m=0.03"]``."""
    return [f"{k}={as_set_value(v)}" for k, v in values.items()]
