"""The project's solver: the capture as one GTSAM factor graph.

``config`` (every noise model and gate, units in the names), ``problem`` (the capture as
variables and time-stamped factors from :mod:`factors`), ``lm`` (Levenberg-Marquardt driven from
Python, linear in the graph's size), ``batch`` (the ``graph`` solver: the whole capture, then the
per-frame assembly), ``window`` (the ``graph-window`` fixed-lag smoother and stream) and ``path``
(the graph on a head path alone, for the drift cases).
"""
