"""The body measures of :func:`~hops_graph.evaluation.metrics.evaluate`: ``head_ate_m``,
``root_ate_m``, ``mpjpe_cm``, ``e_body_cm`` and the jitter of root and hands (definitions in
:mod:`hops_graph.evaluation.metrics`)."""
from __future__ import annotations

import logging

import numpy as np

from .context import _NO_GT, JITTER_ROLES, _Context
from .measures import mean_jerk, mean_joint_error, one_sided_chamfer, position_rmse

log = logging.getLogger(__name__)


def _body_measures(c: _Context, overall: dict) -> None:
    """head_ate_m, root_ate_m, mpjpe_cm, e_body_cm."""
    rep = c.rep
    if c.gt is None:
        for key in ("head_ate_m", "root_ate_m", "mpjpe_cm", "e_body_cm"):
            rep.put(overall, key, None, f"overall.{key}", _NO_GT)
        return
    for key, role in (("head_ate_m", "head"), ("root_ate_m", "root")):
        rep.put(overall, key, position_rmse(c.role_est[role], c.role_gt[role]), f"overall.{key}")
    names_e, names_g = c.result.body.joint_names, c.gt.body.joint_names
    common = [n for n in names_e if n in names_g]
    if tuple(names_e) == tuple(names_g):
        c.info["mpjpe_joints"] = f"all {len(common)} joints"
    else:
        c.info["mpjpe_joints"] = (f"{len(common)} joints common by name (result has {len(names_e)}, "
                                  f"truth {len(names_g)}): {', '.join(common)}")
        log.warning("mpjpe over the %d joints common by name only", len(common))
    if common:
        ie = [names_e.index(n) for n in common]
        ig = [names_g.index(n) for n in common]
        rep.put(overall, "mpjpe_cm", 100.0 * mean_joint_error(c.x_est[:, ie], c.x_gt[:, ig]),
                "overall.mpjpe_cm")
    else:
        rep.put(overall, "mpjpe_cm", None, "overall.mpjpe_cm", "result and truth share no joint name")
    rep.put(overall, "e_body_cm", 100.0 * one_sided_chamfer(c.x_est[c.frames], c.x_gt[c.frames]).mean(),
            "overall.e_body_cm")
    c.info["e_body_points"] = "joints"


def _jitter(c: _Context, overall: dict) -> None:
    """jitter, jitter_gt (m/s^3) and jitter_ratio of root and hand positions."""
    N, rep = len(c.t), c.rep
    if N < 4:
        for key in ("jitter", "jitter_gt", "jitter_ratio"):
            rep.put(overall, key, None, f"overall.{key}",
                    f"jerk needs at least 4 frames, the capture has {N}")
        return
    dt = float(np.median(np.diff(c.t)))
    jit = float(np.mean([mean_jerk(c.role_est[r], dt) for r in JITTER_ROLES]))
    rep.put(overall, "jitter", jit, "overall.jitter")
    jit_gt = float(np.mean([mean_jerk(c.role_gt[r], dt) for r in JITTER_ROLES])) if c.gt else None
    rep.put(overall, "jitter_gt", jit_gt, "overall.jitter_gt", _NO_GT)
    rep.put(overall, "jitter_ratio", jit / jit_gt if (jit_gt is not None and jit_gt > 0) else None,
            "overall.jitter_ratio", _NO_GT if jit_gt is None else "the truth has zero jerk")
