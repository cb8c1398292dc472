"""F_theta, the pose bending of HOPS (eq. 3-4): local joint rotations of a chosen set of joints and
the root XY translation deformed on a window about the control frames so that chosen joints reach
XY targets, in numpy with analytic FK gradients. ``authors`` mode runs the torch-rule Adam of
:mod:`~hops_graph.reference.adam`, ``converged`` mode L-BFGS-B on the smoothed energy. This module
picks the joints, checks the inputs and drives the optimiser; the settings
(:class:`PoseBendConfig`, :class:`PoseBendOptions`) live in
:mod:`~hops_graph.reference.pose_bend_config`, the energy and its gradient in
:mod:`~hops_graph.reference.pose_bend_energy`. The energy, the exact-penalty threshold and the
hyper-parameters: ``docs/bending.md``.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import minimize

from ..errors import ConfigError
from .adam import adam_torch
from .bend_common import LossHistory, Mode, continuation
from .pose_bend_config import PoseBendConfig, PoseBendOptions, _pose_settings
from .pose_bend_energy import _PoseProblem

__all__ = ["HOPS_JOINT_GROUPS", "PoseBendConfig", "PoseBendOptions", "PoseBendResult", "bend_pose",
           "run_pose_bend", "select_joints"]

log = logging.getLogger(__name__)


#: Joint groups of supp. 7 ("hands, arms, shoulders and pelvis") in SMPL names.
HOPS_JOINT_GROUPS: dict[str, tuple[str, ...]] = {
    "pelvis": ("pelvis",),
    "shoulders": ("left_collar", "right_collar", "left_shoulder", "right_shoulder"),
    "arms": ("left_elbow", "right_elbow"),
    "hands": ("left_wrist", "right_wrist", "left_hand", "right_hand"),
}


def select_joints(skeleton, *, groups: Sequence[str] | None = None, names: Sequence[str] = (),
                  roles: Sequence[str] = ()) -> np.ndarray:
    """Sorted joint indices of ``skeleton`` picked by group, SMPL joint name or role name.

    ``skeleton``: a :class:`~hops_graph.core.skeleton.Skeleton` (names and roles) or a sequence of joint
    names. ``groups``: keys of :data:`HOPS_JOINT_GROUPS`; default all four (the paper's set) when
    neither ``names`` nor ``roles`` is given. ``roles``: keys of ``skeleton.roles`` (e.g.
    ``"root"``, ``"left_hand"`` -> ``left_wrist``). Unknown names raise :class:`ConfigError`.
    """
    joint_names = tuple(getattr(skeleton, "joint_names", skeleton))
    role_map = dict(getattr(skeleton, "roles", {}) or {})
    if groups is None:
        groups = tuple(HOPS_JOINT_GROUPS) if not names and not roles else ()
    wanted: list[str] = []
    for g in groups:
        if g not in HOPS_JOINT_GROUPS:
            raise ConfigError(f"unknown joint group {g!r}; allowed: {list(HOPS_JOINT_GROUPS)}")
        wanted.extend(n for n in HOPS_JOINT_GROUPS[g] if n in joint_names or not names)
    wanted.extend(names)
    for r in roles:
        if r not in role_map:
            raise ConfigError(f"unknown role {r!r}; this skeleton has roles {sorted(role_map)}")
        wanted.append(role_map[r])
    missing = sorted({n for n in wanted if n not in joint_names})
    if missing:
        raise ConfigError(f"joint name(s) {missing} not in the skeleton ({len(joint_names)} "
                          f"joints: {list(joint_names)})")
    return np.array(sorted({joint_names.index(n) for n in wanted}), dtype=np.int64)


@dataclass(frozen=True)
class PoseBendResult(LossHistory):
    """Outcome of F_theta: the new ``local_rotvec`` (N,J,3) and ``root_translation`` (N,3); the
    optimised frames ``window = (start, stop)`` (stop exclusive); ``loss_history`` (authors: before
    each step and after the last; converged: the exact energy at the start and after each
    smoothing stage); ``control_distance`` (K,) m in XY at the result."""

    local_rotvec: np.ndarray
    root_translation: np.ndarray
    window: tuple[int, int]
    loss_history: np.ndarray
    iterations: int
    converged: bool
    mode: str
    config: PoseBendConfig
    control_distance: np.ndarray
    message: str = ""
    #: The optimisers' settings of the call.
    options: PoseBendOptions = PoseBendOptions()


def bend_pose(local_rotvec: np.ndarray, root_translation: np.ndarray, parents: np.ndarray,
              offsets: np.ndarray, control_joints: Sequence[int], targets: np.ndarray,
              frames: Sequence[int], *, free_joints: Sequence[int], mode: Mode = "authors",
              **params) -> PoseBendResult:
    """F_theta (eq. 3-4): move joints ``control_joints[k]`` to the XY ``targets[k]`` (K,2) m at
    ``frames[k]`` by changing the local rotations (axis-angle, rad) of ``free_joints`` and the root
    XY translation on the window of ``window`` extra frames either side of the control frames.

    ``local_rotvec`` (N,J,3), ``root_translation`` (N,3) m, ``parents`` (J,), ``offsets`` (J,3)
    as :func:`~hops_graph.core.kinematics.forward_kinematics`. ``free_joints`` from
    :func:`select_joints`. ``mode``: ``"authors"`` (Adam, torch's rule) or ``"converged"``
    (L-BFGS on the energy with every norm smoothed, continuation to ``delta_end``). ``params``:
    fields of :class:`PoseBendConfig` (``lam``, ``lr``, ``iterations``, and ``window`` for
    ``window_frames``) and :class:`PoseBendOptions`. Frames outside the window and joints outside
    ``free_joints`` are returned bit-for-bit unchanged.
    """
    cfg, opts = _pose_settings(mode, params)
    return run_pose_bend(local_rotvec, root_translation, parents, offsets, control_joints, targets,
                         frames, free_joints, cfg, opts)


def run_pose_bend(local_rotvec, root_translation, parents, offsets, control_joints, targets, frames,
                  free_joints, config: PoseBendConfig,
                  options: PoseBendOptions = PoseBendOptions()) -> PoseBendResult:
    """F_theta with a :class:`PoseBendConfig` (the pipeline's call; ``iterations`` None takes the
    mode's default) and :class:`PoseBendOptions`; the arguments as :func:`bend_pose`."""
    cfg = config.resolved()
    mode = cfg.mode
    rv, tr, par, off, cj, fr, tg, free = _check_pose_inputs(
        local_rotvec, root_translation, parents, offsets, control_joints, targets, frames, free_joints)
    if cj.shape[0] == 0 or (free.shape[0] == 0 and not options.optimize_root):
        log.warning("F_theta: nothing to do (%d control points, %d free joints)", cj.shape[0],
                    free.shape[0])
        return PoseBendResult(rv.copy(), tr.copy(), (0, 0), np.array([0.0]), 0, True, mode, cfg,
                              np.zeros(cj.shape[0]), "nothing to bend", options)

    prob = _PoseProblem(rv, tr, par, off, free, cj, tg, fr, cfg, options)
    z0 = np.zeros(prob.n)
    if mode == "authors":
        z, hist = adam_torch(z0, prob.loss_grad, cfg.iterations, cfg.lr, options.betas, options.eps)
        total, converged, msg = cfg.iterations, False, "fixed Adam budget; no convergence test"
    else:
        z, hist, total, converged, msg = _pose_converged(prob, z0, cfg, options)
    rv_new, tr_new = prob.apply(z)
    d = prob.loss_grad(z)[2]
    log.debug("F_theta %s: loss %.6f -> %.6f, window [%d, %d), max distance %.4f m", mode,
              hist[0], hist[-1], prob.start, prob.stop, float(d.max()))
    return PoseBendResult(rv_new, tr_new, (prob.start, prob.stop), np.asarray(hist), int(total),
                          bool(converged), mode, cfg, d, msg, options)


def _check_pose_inputs(local_rotvec, root_translation, parents, offsets, control_joints, targets,
                       frames, free_joints):
    """The arrays of :func:`bend_pose` as float64/int64, checked (``ValueError`` naming the bad
    one): ``(rv, tr, parents, offsets, control_joints, frames, targets, free_joints)``."""
    rv = np.asarray(local_rotvec, dtype=np.float64)
    tr = np.asarray(root_translation, dtype=np.float64)
    par = np.asarray(parents, dtype=np.int64)
    off = np.asarray(offsets, dtype=np.float64)
    if rv.ndim != 3 or rv.shape[2] != 3:
        raise ValueError(f"local_rotvec must have shape (N, J, 3), got {rv.shape}")
    N, J = rv.shape[:2]
    if tr.shape != (N, 3):
        raise ValueError(f"root_translation must have shape ({N}, 3), got {tr.shape}")
    if par.shape != (J,) or off.shape != (J, 3):
        raise ValueError(f"parents must be ({J},) and offsets ({J}, 3), got {par.shape} and "
                         f"{off.shape}")
    if not (np.all(np.isfinite(rv)) and np.all(np.isfinite(tr))):
        raise ValueError("local_rotvec and root_translation must be finite")
    cj = np.asarray(control_joints, dtype=np.int64).reshape(-1)
    fr = np.asarray(frames, dtype=np.int64).reshape(-1)
    tg = np.asarray(targets, dtype=np.float64).reshape(-1, 2)
    if not (cj.shape[0] == fr.shape[0] == tg.shape[0]):
        raise ValueError(f"control_joints ({cj.shape[0]}), frames ({fr.shape[0]}) and targets "
                         f"({tg.shape[0]}) must have one entry per control point")
    if not np.all(np.isfinite(tg)):
        raise ValueError("targets must be finite")
    if np.any((cj < 0) | (cj >= J)):
        raise ValueError(f"control_joints must lie in [0, {J}), got {cj.tolist()}")
    if np.any((fr < 0) | (fr >= N)):
        raise ValueError(f"frames must lie in [0, {N}), got {fr.tolist()}")
    free = np.unique(np.asarray(free_joints, dtype=np.int64).reshape(-1))
    if np.any((free < 0) | (free >= J)):
        raise ValueError(f"free_joints must lie in [0, {J}), got {free.tolist()}")
    return rv, tr, par, off, cj, fr, tg, free


def _pose_converged(prob, z, cfg, opts):
    hist = [prob.loss_grad(z)[0]]
    total = 0
    res = None
    for delta, _ in continuation(opts.delta_start, opts.delta_end, 1.0, 1.0):
        budget = cfg.iterations - total
        if budget <= 0:
            break
        res = minimize(lambda zz: prob.loss_grad(zz, delta)[:2], z, jac=True, method="L-BFGS-B",
                       options={"maxiter": budget, "maxfun": 2 * budget + 20, "ftol": opts.tol,
                                "gtol": 1e-12, "maxcor": 30})
        z = res.x
        total += int(res.nit)
        hist.append(prob.loss_grad(z)[0])
    converged = res is not None and total < cfg.iterations and res.status in (0, 2)
    msg = str(res.message) if res is not None else "no iterations allowed"
    if not converged:
        log.warning("F_theta converged mode stopped without converging: %s", msg)
    return z, hist, total, converged, msg
