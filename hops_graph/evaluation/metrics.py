"""The measures every solver reports (``method.md``, "Measures every solver reports").

One function, :func:`evaluate`, scores any :class:`~hops_graph.result.SolveResult` against the
ground truth of its :class:`~hops_graph.core.capture.Capture` with the same code for every solver; the
small pure functions of :mod:`~hops_graph.evaluation.measures` compute one measure each, so they can
be tested on their own (all re-exported here, with :class:`MetricsConfig`).

The steps live beside this module, one job each: :mod:`~hops_graph.evaluation.checks` (the result
and ``gt/`` hold the capture's frames), :mod:`~hops_graph.evaluation.body` (ATE, MPJPE, E_body,
jitter), :mod:`~hops_graph.evaluation.objects` (E_obj, constraints, the overall object values),
:mod:`~hops_graph.evaluation.contacts` (end pose errors and contact gaps per interval) and
:mod:`~hops_graph.evaluation.context` (the report of nulls and their reasons, the shared context).

Rules shared by every measure:

- No alignment anywhere: registration (X^WZ, X^IC, the time offset) is part of the problem, so
  the estimate is compared in the scene frame W, on the body clock, as it is.
- The result must hold the capture's body frames (same count, same times) and a pose of every
  object at every one of them (``format.md``); otherwise :class:`SolverError`.
- Every value of the report is a finite number or ``None``; each ``None`` has an entry in
  ``report["reasons"]`` keyed by its dotted path (``"objects.door.e_obj_cm"``).

Definitions (units in the key names; ``jitter`` in m/s^3):

- ``head_ate_m``, ``root_ate_m``: RMSE over all frames of the head / root role joint position.
- ``mpjpe_cm``: mean over frames and joints of the joint position error; joints are matched by
  name (all of them when both skeletons agree, else the common ones, said in ``info``).
- ``e_body_cm`` (the paper's E_body, here on joints): per frame, the mean over estimated joints of
  the distance to the nearest true joint; mean over the evaluated frames.
- ``e_obj_cm`` (E_obj): per frame, the mean over the object model's sampled points, carried by the
  estimated pose, of the distance to the nearest true point; mean over the evaluated frames (all
  frames, strided) and, for ``e_obj_contact_cm``, over the object's contact frames only (strided
  on their own). The true points are a denser sample of the same model (plus the model points, so
  the truth scores exactly 0) at the true pose: the estimated points are expressed in the true
  object frame, ``inv(T_gt) T_est p``, and queried in one KD-tree per object built in that frame.
  With ``gt/points`` present and :attr:`MetricsConfig.use_gt_points`, the true points are instead
  the cloud points within :attr:`MetricsConfig.gt_points_radius_m` of the true object, on the
  frames that have a cloud (the paper's variant: at the truth it still counts the model's unseen
  side, so it is not zero). Overall: the mean over objects that have a value.
- ``obj_end_pos_cm``, ``obj_end_rot_deg``: error of the object frame's origin and the angle of
  R_gt^T R_est at the last body frame of each interaction; per object the mean over its
  interactions, overall the mean over all interactions.
- ``contact_gap_cm``: ``||hand_est(t) - T_est_object(t) p_object_contact||`` over the frames of
  each contact interval and each contacting hand, where ``p_object_contact`` is the mean over the
  interval of ``inv(T_gt_object) hand_gt`` (without truth: the same from the estimate, which
  measures sliding only; ``info`` says which). Per object and overall: the mean over all
  (hand, frame) samples; ``contact_gap_max_cm`` their largest.
- ``constraint_violation_mm`` / ``_deg`` (mean over frames; ``_max_`` the largest), on the
  estimate alone: hinge: distance of the hinge point (fixed in the object frame of the first
  estimated pose) from the hinge axis line, and the tilt of the carried axis; drag: height change
  of the object origin against the first frame, and the roll/pitch change (the angle by which the
  world z axis is tilted by R_t R_0^T); static: translation and rotation change against the first
  frame; free objects have no constraint. Overall: the mean over constrained objects of the means,
  the largest of the maxima.
- ``jitter``: mean over frames of ``||third difference / dt^3||`` (dt the median body step) of the
  root and both hand positions, averaged over the three; ``jitter_gt`` the same for the truth,
  ``jitter_ratio`` their quotient (1 is as smooth as the truth).
- ``runtime_s``: the sum of ``result.stage_times``; ``fps`` the body frames per second of it
  (section ``runtime``, with the time of each stage).
"""
from __future__ import annotations

import logging
import time
from dataclasses import asdict

import numpy as np

from ..core.capture import Capture
from ..core.geometry import rotation_angle
from ..core.kinematics import body_fk
from ..result import SolveResult
from .body import _body_measures, _jitter
from .checks import _check_gt, _check_result
from .config import MetricsConfig
from .context import HAND_ROLES, JITTER_ROLES, _Context, _Report
from .measures import (contact_gaps, contact_point_in_object, drag_violation, frame_stride,
                       hinge_violation, mean_jerk, mean_joint_error, object_chamfer,
                       one_sided_chamfer, pose_error, position_rmse, static_violation)
from .objects import _object_measures

__all__ = ["HAND_ROLES", "JITTER_ROLES", "MetricsConfig", "contact_gaps", "contact_point_in_object",
           "drag_violation", "evaluate", "frame_stride", "hinge_violation", "mean_jerk",
           "mean_joint_error", "object_chamfer", "one_sided_chamfer", "pose_error", "position_rmse",
           "rotation_angle", "static_violation"]

log = logging.getLogger(__name__)


def _runtime(c: _Context) -> dict:
    """runtime_s (sum of the stage times), fps (body frames per second of it), stages."""
    res, N = c.result, len(c.t)
    runtime = {"stages": {str(k): float(v) for k, v in res.stage_times.items()}}
    rt = res.runtime_s
    c.rep.put(runtime, "runtime_s", rt if res.stage_times else None, "runtime.runtime_s",
              "the result records no stage times")
    c.rep.put(runtime, "fps", N / rt if rt > 0 else None, "runtime.fps",
              "the result records no stage times" if not res.stage_times else "the run time is zero")
    return runtime


def evaluate(result: SolveResult, capture: Capture, config: MetricsConfig | None = None) -> dict:
    """Every measure of ``method.md`` for ``result`` on ``capture`` (see the module docstring).

    Returns a JSON-ready dict: ``overall`` {measure: value}, ``objects`` {name: {measure: value}},
    ``interactions`` (one entry per contact interval: object, hands, start, end, end_frame,
    obj_end_pos_cm, obj_end_rot_deg, contact_gap_cm), ``runtime`` {runtime_s, fps, stages},
    ``info`` (which joints, references, constraints and frames were used), ``reasons`` {dotted
    path of a null: why} and ``config``. Raises :class:`SolverError` when the result does not hold
    the capture's body frames or every object's poses, :class:`CaptureError` when ``gt/`` does not.
    """
    cfg = config or MetricsConfig()
    t0 = time.perf_counter()
    _check_result(result, capture, cfg.time_tolerance_s)
    gt = capture.gt
    if gt is not None:
        _check_gt(capture)
    N = capture.body.n_frames
    stride = frame_stride(N, cfg.max_frames, cfg.frame_stride)
    info = {"n_frames": N, "solver": result.solver, "ground_truth": gt is not None,
            "chamfer_frame_stride": stride, "objects": {}}
    roles = ("root", "head") + HAND_ROLES
    x_est = result.joint_positions
    c = _Context(capture, result, cfg, _Report(), info, np.arange(0, N, stride), x_est,
                 {r: x_est[:, result.body.joint_index(result.roles[r])] for r in roles})
    if gt is not None:
        c.x_gt = body_fk(gt.body)[0]
        c.role_gt = {r: c.x_gt[:, gt.body.joint_index(capture.meta.body_roles[r])] for r in roles}

    overall: dict = {}
    _body_measures(c, overall)
    objects, interactions = _object_measures(c, overall)
    _jitter(c, overall)
    runtime = _runtime(c)

    extra = [n for n in result.objects if n not in capture.objects]
    if extra:
        info["ignored_result_objects"] = extra
    conf = asdict(cfg)
    conf["frame_stride_used"] = stride
    log.info("evaluated %s on %s (%d frames, %d objects) in %.2f s", result.solver, capture.meta.name,
             N, len(objects), time.perf_counter() - t0)
    return {"overall": overall, "objects": objects, "interactions": interactions, "runtime": runtime,
            "info": info, "reasons": c.rep.reasons, "config": conf}
