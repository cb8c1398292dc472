"""The solver interface: a solver is a name, a config type and a function (capture, config) -> result.

Every solver (the HOPS reference and its baselines, and the factor-graph solvers) registers here,
and everything that runs solvers (the ``run`` command, the benchmark, the notebooks) goes through
:func:`get_solver`. Solver modules are imported lazily, on first use.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Callable

from .errors import ConfigError


@dataclass(frozen=True)
class Solver:
    """``name`` as the CLI spells it; ``config_type`` a frozen dataclass with defaults;
    ``solve(capture, config) -> SolveResult``; ``description`` one line for listings."""

    name: str
    config_type: type
    solve: Callable[[Any, Any], Any]
    description: str = ""

    def default_config(self) -> Any:
        return self.config_type()


# name -> (module, attribute of a Solver in that module)
_REGISTRY: dict[str, tuple[str, str]] = {
    "hops": ("hops_graph.reference.hops", "HOPS_SOLVER"),
    "hps": ("hops_graph.reference.hops", "HPS_SOLVER"),
    "hps-vol": ("hops_graph.reference.hops", "HPS_VOL_SOLVER"),
    "graph": ("hops_graph.graph.batch", "GRAPH_SOLVER"),
    "graph-window": ("hops_graph.graph.window", "WINDOW_SOLVER"),
}


def solver_names() -> tuple[str, ...]:
    return tuple(_REGISTRY)


def register(name: str, module: str, attribute: str) -> None:
    """Make a solver known (used by plug-ins and tests)."""
    _REGISTRY[name] = (module, attribute)


def get_solver(name: str) -> Solver:
    """The solver called ``name``; :class:`ConfigError` listing the known names otherwise."""
    if name not in _REGISTRY:
        raise ConfigError(f"unknown solver '{name}' (known: {', '.join(_REGISTRY)})")
    module, attr = _REGISTRY[name]
    return getattr(importlib.import_module(module), attr)


def check_camera(capture, gate: float, why: str) -> None:
    """Refuse a capture that holds no camera localization a solver can use, saying which case it
    is: no ``camera.npz`` at all (IMU data imported alone), or one without a localization at or
    above the confidence ``gate``. ``why``: what the solver cannot do without it."""
    from .errors import SolverError

    where = capture.path or capture.meta.name
    if len(capture.camera.t) == 0:
        raise SolverError(f"{where}: the capture has no camera.npz (IMU data imported alone); solving needs "
                          f"head-camera localizations in the scene (camera.npz, docs/format.md): {why}")
    if int(capture.camera.gated(gate).sum()) == 0:
        raise SolverError(f"{where}/camera.npz: no camera localization has confidence >= {gate:g}; {why}")
