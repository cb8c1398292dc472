"""Bending energies of HOPS (Guzov, Sattler, Pons-Moll): the flex tape F_tr (eq. 1-2) and the
pose bending F_theta (eq. 3-4), in numpy with analytic gradients.

A facade: F_tr lives in :mod:`~hops_graph.reference.tape` (its converged solver in
:mod:`~hops_graph.reference.tape_converged`), F_theta in :mod:`~hops_graph.reference.pose_bend`,
the torch-rule Adam they share in :mod:`~hops_graph.reference.adam`. This module keeps the public
entry points where the README names them (``hops_graph.reference.bending.bend_trajectory``). The
energies, the two modes and what their optima look like: ``docs/bending.md``.
"""
from __future__ import annotations

from .adam import adam_torch
from .bend_common import Anchor, Mode, Penalty
from .pose_bend import (HOPS_JOINT_GROUPS, PoseBendConfig, PoseBendOptions, PoseBendResult,
                        _PoseProblem, bend_pose, run_pose_bend, select_joints)
from .tape import (BendResult, SpreadStats, TapeConfig, TapeOptions, _loss_grad_exact, _Tape,
                   _tape_config, bend_trajectory, bend_trajectory_result, run_tape, spread_stats,
                   tape_loss)

__all__ = ["Anchor", "BendResult", "HOPS_JOINT_GROUPS", "Mode", "Penalty", "PoseBendConfig",
           "PoseBendOptions", "PoseBendResult", "SpreadStats", "TapeConfig", "TapeOptions",
           "adam_torch", "bend_pose", "bend_trajectory", "bend_trajectory_result", "run_pose_bend",
           "run_tape", "select_joints", "spread_stats", "tape_loss"]
