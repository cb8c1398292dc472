"""The checks :func:`~hops_graph.evaluation.metrics.evaluate` makes before it measures: the result
holds the capture's body frames, roles and a finite pose of every object at every frame
(:class:`SolverError` otherwise), and ``gt/`` holds the same frames and role joints
(:class:`CaptureError` otherwise)."""
from __future__ import annotations

import numpy as np

from ..core.capture import Capture
from ..errors import CaptureError, SolverError
from ..result import SolveResult
from .context import JITTER_ROLES


def _check_result(result: SolveResult, capture: Capture, tol: float) -> None:
    n, m = capture.body.n_frames, result.body.n_frames
    if m != n:
        raise SolverError(f"result of solver '{result.solver}' has {m} body frames, the capture "
                          f"'{capture.meta.name}' has {n}: every solver must return every body frame")
    dt = np.abs(np.asarray(result.t, np.float64) - capture.body.t)
    if not dt.max() <= tol:
        k = int(np.argmax(dt > tol)) if np.isfinite(dt).all() else int(np.argmax(~np.isfinite(dt)))
        raise SolverError(f"result of solver '{result.solver}': body clock differs from the capture's "
                          f"at frame {k} ({result.t[k]!r} s vs {capture.body.t[k]!r} s, tolerance {tol:g} s)")
    for role in JITTER_ROLES + ("head",):
        if role not in result.roles:
            raise SolverError(f"result of solver '{result.solver}' names no joint for role '{role}'")
        if result.roles[role] not in result.body.joint_names:
            raise SolverError(f"result of solver '{result.solver}': role '{role}' names joint "
                              f"'{result.roles[role]}', which its body does not have")
    for name in capture.objects:
        if name not in result.objects:
            raise SolverError(f"result of solver '{result.solver}' has no poses of object '{name}' "
                              f"(a pose at every body frame is required)")
        T = np.asarray(result.objects[name])
        if T.shape != (n, 4, 4):
            raise SolverError(f"result of solver '{result.solver}': object '{name}' poses have shape "
                              f"{T.shape}, expected ({n}, 4, 4)")
        bad = ~np.isfinite(T).all(axis=(1, 2))
        if bad.any():
            raise SolverError(f"result of solver '{result.solver}': object '{name}' pose is not finite "
                              f"at frame {int(np.argmax(bad))}")
    x = result.joint_positions
    bad = ~np.isfinite(x).all(axis=(1, 2))
    if bad.any():
        raise SolverError(f"result of solver '{result.solver}': body is not finite at frame "
                          f"{int(np.argmax(bad))}")


def _check_gt(capture: Capture) -> None:
    gt, n = capture.gt, capture.body.n_frames
    if gt.body.n_frames != n or np.abs(gt.body.t - capture.body.t).max() > 1e-6:
        raise CaptureError("gt/body.npz", f"must hold the {n} frames of body.npz on the same clock "
                                          f"(has {gt.body.n_frames})", key="t")
    for role, joint in capture.meta.body_roles.items():
        if joint not in gt.body.joint_names:
            raise CaptureError("gt/body.npz", f"has no joint '{joint}' (role '{role}' of meta.json)",
                               key="joint_names")
    for name, (t, T) in gt.objects.items():
        if T.shape != (n, 4, 4):
            raise CaptureError(f"gt/objects/{name}.npz", f"must hold a pose at each of the {n} body "
                                                         f"frames, has shape {T.shape}", key="T_world_object")
