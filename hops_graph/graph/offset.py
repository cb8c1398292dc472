"""The camera-IMU time offset's exact model in the batch solve: re-attachment until it settles.

A camera factor (:mod:`factors.camera`) is attached at an offset ``tau0``: its keyframe is the
one nearest to the body time ``t_cam + tau0``, its ``D0`` the IMU head's motion from that keyframe
to ``t_cam + tau0`` and its ``xi`` the head's body twist there. A change of the offset enters only
to first order, ``cam = H D0 Exp(xi (tau - tau0)) C``: exact while the head's twist is constant,
wrong by the twist's change over ``tau - tau0`` otherwise (a head that nods or turns at 2 Hz is
far from a constant twist over several camera frames), and the keyframe stays the old one.

With ``camera.offset_model = "reattach"`` (default ``"first_order"``, the model as it was),
after a stage's solve the offset is compared with the value the stage's localizations were
attached at; while it moved by more than ``camera.offset_reattach_frames`` camera frames, every
localization is attached again at the new offset (keyframe, ``D0`` and ``xi`` recomputed at
``t_cam + tau``; the first-order term then covers only what is left) and the stage solved again
from where it ended, at most ``camera.offset_reattach_max`` times per stage. Each re-attachment
is one record of the graph's ``stats.extra["offset_reattachments"]``: ``stage`` (the kernel),
``attached_s`` (the offset the previous factors were attached at, s), ``reattached_s`` (the
offset they are attached at now, s), ``after_s`` (the offset after the new solve, s),
``iterations``, ``error_before``, ``error_after``, ``time_s``.
"""
from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np

log = logging.getLogger(__name__)


def camera_frame_s(camera_t: np.ndarray) -> float:
    """The camera's frame period (s): the median step of its time stamps (1/30 s when it has
    fewer than two)."""
    t = np.asarray(camera_t, np.float64)
    d = np.diff(t[np.isfinite(t)])
    d = d[d > 0]
    return float(np.median(d)) if len(d) else 1.0 / 30.0


def settle(attach: Callable[[float], list], solve: Callable[[list, object], object], res, tau_attached: float,
           key_offset: int, threshold_s: float, max_reattach: int, stage: str = ""):
    """Re-attach and solve again until the offset settles.

    ``attach(tau)`` makes the stage's camera factors at the offset ``tau`` (s); ``solve(cams,
    values)`` solves the problem with them from ``values`` and returns an
    :class:`~hops_graph.graph.lm.LMResult`; ``res`` is the stage's result with factors attached
    at ``tau_attached`` (s). While the offset in ``res`` differs from the attachment's by more
    than ``threshold_s`` (s), and at most ``max_reattach`` times: attach at it, solve again.
    Returns the last result, the last factors (None when nothing was re-attached) and one
    record per re-attachment (see the module docstring)."""
    records: list[dict] = []
    cams = None
    for _ in range(max(0, int(max_reattach))):
        tau = float(res.values.atVector(key_offset)[0])
        if not abs(tau - tau_attached) > threshold_s:
            break
        cams = attach(tau)
        res = solve(cams, res.values)
        after = float(res.values.atVector(key_offset)[0])
        records.append({"stage": stage, "attached_s": float(tau_attached), "reattached_s": tau, "after_s": after,
                        "iterations": res.iterations, "error_before": res.error_before,
                        "error_after": res.error_after, "time_s": res.time_s})
        log.info("graph: %s stage re-attached at offset %.4f s (was %.4f s): %d iterations, offset -> %.4f s",
                 stage, tau, tau_attached, res.iterations, after)
        tau_attached = tau
    return res, cams, records


def settle_stage(p, cfg, res, cams: list, graph, tau_attached: float, kernel: str, per_keyframe: int | None,
                 build_graph: Callable[[list], object]):
    """A batch stage's result after :func:`settle` when ``camera.offset_model`` is
    ``"reattach"`` (unchanged, with no records, when it is ``"first_order"``): the result, the
    stage's camera factors, its graph (``build_graph(p.factors + cams)`` if re-attached) and the
    re-attachment records. ``cams`` were attached at ``tau_attached`` (s) with ``kernel`` and
    ``per_keyframe`` (as :func:`~hops_graph.graph.camera.camera_factors`)."""
    cc = cfg.camera
    if cc.offset_model != "reattach":
        return res, cams, graph, []
    from .camera import camera_factors
    from .lm import levenberg_marquardt

    built = {}

    def attach(tau: float) -> list:
        return camera_factors(p, tau, kernel, per_keyframe)

    def solve(new_cams: list, values):
        built["graph"] = build_graph(p.factors + new_cams)
        return levenberg_marquardt(built["graph"], values, cfg.lm, label=f"graph {kernel} re-attached")

    threshold_s = float(cc.offset_reattach_frames) * camera_frame_s(p.capture.camera.t)
    res, new, records = settle(attach, solve, res, tau_attached, p.key_offset, threshold_s,
                               cc.offset_reattach_max, kernel)
    if new is None:
        return res, cams, graph, records
    return res, new, built["graph"], records
