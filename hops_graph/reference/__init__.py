"""The HOPS reference pipeline, faithful to the paper and the authors' code.

``registration`` (X^WZ by RANSAC with the time-offset grid, X^IC from the K closest frames),
``bending`` (the flex tape F_tr and the pose bending F_theta), ``anchors`` (DBSCAN object
anchors), ``tracking`` (objects from the hands) and ``hops`` (the ``hops``, ``hps`` and
``hps-vol`` solvers, step by step).
"""
