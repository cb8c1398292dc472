"""The project's solver: the capture as one GTSAM factor graph.

``config`` (every noise model and gate, units in the names), ``keys`` (the GTSAM symbol of every
variable and what it means), ``problem`` (the capture as variables and time-stamped factors from
:mod:`factors`), ``camera`` (the camera's factors at a time offset), ``lm`` (Levenberg-Marquardt driven from Python, linear in the graph's size),
``batch`` (the ``graph`` solver: the whole capture, then the per-frame assembly), ``smoother``
(the fixed-lag smoother), ``window`` (the ``graph-window`` stream and solver) and ``path`` (the
graph on a head path alone, for the drift cases).
"""
