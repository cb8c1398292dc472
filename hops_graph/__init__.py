"""hops-graph: human-object interaction capture from wearable sensors as one GTSAM factor graph.

The package is library first: every command of the ``hops-graph`` CLI is a typed function here.
Import the submodules you need (``hops_graph.capture``, ``hops_graph.kinematics``, ...); this
module stays light so that ``hops-graph --help`` is instant.
"""
__version__ = "0.1.0"

FORMAT_NAME = "hops-sequence"
FORMAT_VERSIONS = (1,)
