"""hops-graph: human-object interaction capture from wearable sensors as one GTSAM factor graph.

The package is library first: every command of the ``hops-graph`` CLI is a typed function here.
Import the submodules you need (``hops_graph.core.capture``, ``hops_graph.core.kinematics``, ...); this
module stays light so that ``hops-graph --help`` is instant.
"""
__version__ = "0.1.0"

FORMAT_NAME = "hops-sequence"
FORMAT_VERSIONS = (1,)
#: The marker of a result folder's ``stats.json`` (:mod:`hops_graph.result`).
RESULT_FORMAT = "hops-result"
RESULT_VERSION = 1

#: The public entry points, re-exported lazily (``hops_graph.read_capture(...)``): name -> module.
_EXPORTS = {
    "read_capture": "core.capture", "write_capture": "core.capture", "Capture": "core.capture",
    "simulate": "sim", "simulate_to_folder": "sim",
    "bend_trajectory": "reference.bending", "bend_pose": "reference.bending",
    "solve": "pipeline", "run_to_folder": "pipeline", "SolveResult": "result", "read_result": "result",
    "HopsError": "errors",
}


from . import _aliases  # noqa: E402  (the 0.1 module paths the README named: bending, capture, metrics)

_aliases.install(__name__)


def __getattr__(name: str):
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'hops_graph' has no attribute '{name}'")
