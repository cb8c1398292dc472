"""Route the bench's ``--set KEY=VALUE`` overrides to the solvers whose config has the key.

The solvers of a bench have different configs (the reference solvers a
:class:`~hops_graph.reference.hops.HopsConfig`, the graph solvers a ``GraphConfig``), so one override rarely
fits all of them. The rule (:func:`route_sets`):

- ``SOLVER.KEY=VALUE``, where ``SOLVER`` is a solver name (``graph.camera.kernel=huber``,
  ``hops.head_tape.mode=converged``, ``graph-window.window.length_s=20``), applies to that solver
  only; its config must have ``KEY``. When ``SOLVER`` is not among the bench's solvers the
  override is skipped with one info line.
- ``KEY=VALUE`` without a solver prefix applies to every selected solver whose config has
  ``KEY`` and is skipped, with one info line, for the others.
- A key that no selected solver knows is a :class:`~hops_graph.errors.ConfigError` before anything
  runs, and so is a value that the solver's config refuses (each routed override is resolved
  once against its solver's default config here).
"""
from __future__ import annotations

import dataclasses
import logging
from collections.abc import Iterable
from typing import Any

from ..errors import ConfigError

log = logging.getLogger(__name__)


def has_key(cfg: Any, key: str) -> bool:
    """True when the dataclass config ``cfg`` has the dotted ``key`` (a value or a section)."""
    cur = cfg
    for part in key.split("."):
        if not dataclasses.is_dataclass(cur) or isinstance(cur, type):
            return False
        names = {f.name for f in dataclasses.fields(cur)}
        if part not in names:
            return False
        cur = getattr(cur, part)
    return True


def _knows(solver: str, key: str) -> bool:
    """Whether an unselected solver's config has ``key`` (a plug-in that fails to load: no)."""
    from ..solvers import get_solver

    try:
        return has_key(get_solver(solver).default_config(), key)
    except Exception:
        return False


def _top_keys(defaults: dict) -> str:
    """``hps, hops: a, b; graph: c, d`` (solvers with the same config type grouped)."""
    groups: dict[tuple, list[str]] = {}
    for s, cfg in defaults.items():
        names = tuple(f.name for f in dataclasses.fields(cfg)) if dataclasses.is_dataclass(cfg) else ()
        groups.setdefault(names, []).append(s)
    return "; ".join(f"{', '.join(ss)}: {', '.join(names) or '(none)'}" for names, ss in groups.items())


def _split(pair: str) -> tuple[str, str]:
    if not isinstance(pair, str) or "=" not in pair:
        raise ConfigError(f"--set expects KEY=VALUE, got {pair!r}")
    key, value = pair.split("=", 1)
    key = key.strip()
    if not key or any(not p for p in key.split(".")):
        raise ConfigError(f"--set expects KEY=VALUE with a dotted KEY, got {pair!r}")
    return key, value


def route_sets(solvers: Iterable[str], sets: Iterable[str]) -> dict[str, tuple[str, ...]]:
    """The overrides of each solver of ``solvers`` (``KEY=VALUE`` strings, prefix removed).

    See the module docstring for the rule. Raises :class:`ConfigError` for a malformed pair, a
    key no selected solver knows, or a value its solver's config refuses.
    """
    from ..pipeline import resolve_solver_config
    from ..solvers import get_solver, solver_names

    solvers = tuple(solvers)
    known = solver_names()
    defaults = {s: get_solver(s).default_config() for s in solvers}
    routed: dict[str, list[str]] = {s: [] for s in solvers}
    for pair in sets:
        key, value = _split(pair)
        head, _, rest = key.partition(".")
        if rest and head in known:  # aimed at one solver
            cfg = defaults[head] if head in defaults else get_solver(head).default_config()
            if not has_key(cfg, rest):
                raise ConfigError(f"--set {pair}: solver {head} has no config key '{rest}'")
            if head not in routed:
                log.info("bench: --set %s skipped: solver %s is not in --solvers", pair, head)
                continue
            routed[head].append(f"{rest}={value}")
            continue
        fits = [s for s in solvers if has_key(defaults[s], key)]
        if not fits:
            others = [s for s in known if s not in defaults and _knows(s, key)]
            if others:
                raise ConfigError(f"--set {pair}: no selected solver ({', '.join(solvers)}) has the config key "
                                  f"'{key}'; only {', '.join(others)} know it, and they are not in --solvers")
            raise ConfigError(f"--set {pair}: no solver has the config key '{key}' (top-level keys: "
                              f"{_top_keys(defaults)})")
        for s in solvers:
            if s in fits:
                routed[s].append(f"{key}={value}")
        skipped = [s for s in solvers if s not in fits]
        if skipped:
            log.info("bench: --set %s applies to %s; skipped for %s (no such key)", pair, ", ".join(fits),
                     ", ".join(skipped))
    for s, pairs in routed.items():  # every value checked now, not at the first run of the solver
        if pairs:
            try:
                resolve_solver_config(s, None, pairs)
            except ConfigError as e:
                raise ConfigError(f"--set for solver {s}: {e}") from None
    return {s: tuple(p) for s, p in routed.items()}
