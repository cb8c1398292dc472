"""The HOPS reference pipeline, faithful to the paper and the authors' code.

``registration`` (X^WZ by RANSAC in ``ransac_xy`` with the time-offset grid of ``time_offset``,
X^IC from the K closest frames in ``camera_mount``, the optional ``lever_arm_sync``), ``bending``
(a facade over ``tape`` and ``tape_converged``: the flex tape F_tr; ``pose_bend``: F_theta;
``adam``; docs/bending.md), ``anchors`` (DBSCAN object anchors), ``tracking`` (objects from the
hands), ``steps`` and ``config`` (the pipeline's pure steps and its one config), and ``hops``
(the ``hops``, ``hps`` and ``hps-vol`` solvers, step by step).
"""
