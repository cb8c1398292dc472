"""Bending energies of HOPS (Guzov, Sattler, Pons-Moll): the flex tape F_tr (eq. 1-2) and the
pose bending F_theta (eq. 3-4), in numpy with analytic gradients.

A facade: F_tr lives in :mod:`~hops_graph.reference.tape` (its converged solver in
:mod:`~hops_graph.reference.tape_converged`), F_theta in :mod:`~hops_graph.reference.pose_bend`,
the torch-rule Adam they share in :mod:`~hops_graph.reference.adam`. This module keeps the public
entry points where the README names them (``hops_graph.reference.bending.bend_trajectory``,
``bend_trajectory_result``, ``bend_pose``) with the types of their settings and results; the other
names are those ``tests/test_bending.py`` imports from here. The energies, the two modes and what
their optima look like: ``docs/bending.md``.
"""
from __future__ import annotations

from .adam import adam_torch
from .pose_bend import HOPS_JOINT_GROUPS, PoseBendConfig, PoseBendResult, bend_pose, select_joints
from .pose_bend import _PoseProblem  # noqa: F401  (tests/test_bending.py)
from .tape import BendResult, TapeConfig, bend_trajectory, bend_trajectory_result, spread_stats, tape_loss
from .tape import _loss_grad_exact, _Tape, _tape_config  # noqa: F401  (tests/test_bending.py)

__all__ = ["BendResult", "HOPS_JOINT_GROUPS", "PoseBendConfig", "PoseBendResult", "TapeConfig", "adam_torch",
           "bend_pose", "bend_trajectory", "bend_trajectory_result", "select_joints", "spread_stats", "tape_loss"]
