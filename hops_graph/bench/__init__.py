"""The benchmark instrument: named suites of captures, a runner over solvers, and its report.

:func:`~hops_graph.bench.suite.suite` names the captures of a suite (``tiny``, ``quick``,
``standard``), :func:`~hops_graph.bench.suite.ensure_capture` simulates each once into a cache,
:func:`~hops_graph.bench.runner.run_bench` solves every capture with every solver through
:func:`hops_graph.solvers.get_solver` and :func:`hops_graph.pipeline.solve`, and
:mod:`~hops_graph.bench.report` writes ``results.csv``, ``results.json`` and ``summary.md``.
Every bench folder carries ``manifest.json`` (:mod:`~hops_graph.bench.manifest`): an existing
``--out`` is refused unless ``--force``, and with ``--force`` only a bench folder is replaced
(:func:`~hops_graph.bench.manifest.is_bench_folder`). ``--set`` overrides are routed to the solvers
that know the key (:mod:`~hops_graph.bench.routing`). :func:`run_bench`, :func:`run_scaling` and
:func:`run_drift_cases` return results with a ``failures()`` list, for the CLI's exit code.
Submodules are imported lazily, so ``import hops_graph.bench`` is cheap.
"""
from __future__ import annotations

_EXPORTS = {
    "CaptureSpec": "suite", "suite": "suite", "suite_names": "suite", "ensure_capture": "suite",
    "run_bench": "runner", "BenchResult": "runner", "RunRecord": "runner",
    "write_report": "report",
    "is_bench_folder": "manifest", "claim_bench_folder": "manifest", "route_sets": "routing",
    "run_scaling": "scaling", "ScalingResult": "scaling", "run_drift_cases": "drift", "DriftRows": "drift",
    "plot_bench": "outputs",
}
__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'hops_graph.bench' has no attribute '{name}'")
