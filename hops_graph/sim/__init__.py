"""The capture simulator: a true interaction in a furnished room, and the sensors that saw it.

The entry points live in :mod:`hops_graph.sim.api` and are re-exported here lazily, so that
importing one half of the simulator (e.g. :mod:`hops_graph.sim.sensors`) does not import the other.
"""
from __future__ import annotations

_API = ("SimConfig", "SimResult", "simulate", "simulate_to_folder", "SCENARIOS", "DEFAULT_SCENARIO")
__all__ = list(_API)


def __getattr__(name):
    if name in _API:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'hops_graph.sim' has no attribute '{name}'")
