"""F_theta, the pose bending of HOPS (eq. 3-4): local joint rotations of a chosen set of joints and
the root XY translation deformed on a window about the control frames so that chosen joints reach
XY targets, in numpy with analytic FK gradients. ``authors`` mode runs the torch-rule Adam of
:mod:`~hops_graph.reference.adam`, ``converged`` mode L-BFGS-B on the smoothed energy. The energy,
the exact-penalty threshold and the hyper-parameters: ``docs/bending.md``.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
from scipy.optimize import minimize

from ..core.kinematics import forward_kinematics
from ..errors import ConfigError
from .adam import adam_torch
from .bend_common import (LossHistory, Mode, check_count, check_mode, check_positive, check_smoothing,
                          continuation)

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
class PoseBendConfig:
    """F_theta settings (eq. 3-4), the one definition for the pipeline's ``pose`` section and
    :func:`bend_pose`.

    ``mode``: ``authors`` (Adam budget) or ``converged``; ``window_frames``: the paper's w, extra
    body frames optimised on each side of the control frames (supp. 7); ``lam``: weight of the
    pose and translation bending energies, m per rad (E_theta) and m per m (root); the L1 of the
    distances is an exact penalty, so a joint moves only while its lever arm / K exceeds ~2 lam;
    ``lr``: Adam step (rad or m); ``iterations``: Adam steps (authors) or the L-BFGS cap
    (converged), None for the mode's default (1000 and 5000); ``control_stride``: the pipeline's,
    every how many body frames of an interaction a hand target is a control point (1 = every
    frame; not used by :func:`bend_pose`). The defaults of lam, lr, iterations and window are this
    module's (the paper and method.md give none for F_theta). The optimisers' own settings are
    :class:`PoseBendOptions`.
    """

    mode: Mode = "authors"
    window_frames: int = 15
    lam: float = 1e-2
    lr: float = 1e-3
    iterations: int | None = None
    control_stride: int = 2

    def __post_init__(self):
        self.validate()

    def validate(self) -> "PoseBendConfig":
        check_mode(self.mode)
        check_positive("lam", self.lam, allow_zero=True)
        check_positive("lr", self.lr)
        check_count("window_frames", self.window_frames)
        check_count("iterations", self.iterations, allow_none=True)
        if isinstance(self.control_stride, bool) or not isinstance(self.control_stride, (int, np.integer)):
            raise ConfigError(f"control_stride must be an integer, got {self.control_stride!r}")
        return self

    def resolved(self) -> "PoseBendConfig":
        """This config with ``iterations`` set (the mode's default when None)."""
        if self.iterations is not None:
            return self
        return replace(self, iterations=5000 if self.mode == "converged" else 1000)


@dataclass(frozen=True)
class PoseBendOptions:
    """The optimisers' settings of F_theta, which the pipeline leaves at their defaults.
    ``optimize_root``: also move the root XY translation. ``betas``, ``eps``: Adam's (authors
    mode). ``tol``: converged mode's L-BFGS tolerance. ``delta_start``, ``delta_end``: converged
    mode's smoothing of every norm (continuation, /10 per stage)."""

    optimize_root: bool = True
    betas: tuple[float, float] = (0.9, 0.999)
    eps: float = 1e-8
    tol: float = 1e-12
    delta_start: float = 1e-2
    delta_end: float = 1e-7

    def validate(self) -> "PoseBendOptions":
        check_smoothing(self)
        return self


_OPTION_PARAMS = tuple(PoseBendOptions.__dataclass_fields__)
#: The keywords of :func:`bend_pose` (besides ``mode``); ``window`` is ``window_frames``.
_POSE_PARAMS = ("lam", "window", "lr", "iterations") + _OPTION_PARAMS


def _pose_settings(mode: str, params: dict) -> tuple[PoseBendConfig, PoseBendOptions]:
    check_mode(mode)
    params = dict(params)
    if "lambda" in params:
        params["lam"] = params.pop("lambda")
    unknown = sorted(set(params) - set(_POSE_PARAMS))
    if unknown:
        raise ConfigError(f"unknown F_theta parameter(s) {unknown}; allowed: {list(_POSE_PARAMS)}")
    if "window" in params:
        params["window_frames"] = params.pop("window")
    opts = PoseBendOptions(**{k: params.pop(k) for k in _OPTION_PARAMS if k in params}).validate()
    return PoseBendConfig(mode=mode, **params).resolved(), opts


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


def _left_jacobian(phi: np.ndarray) -> np.ndarray:
    """Left Jacobian of SO(3) (...,3,3): exp([phi + d]) ~ exp([J_l(phi) d]) exp([phi])."""
    th2 = np.einsum("...i,...i->...", phi, phi)
    th = np.sqrt(th2)
    small = th < 1e-4
    ths = np.where(small, 1.0, th)
    c1 = np.where(small, 0.5 - th2 / 24.0, (1.0 - np.cos(ths)) / ths ** 2)
    c2 = np.where(small, 1.0 / 6.0 - th2 / 120.0, (ths - np.sin(ths)) / ths ** 3)
    Kx = np.zeros(phi.shape + (3,))
    Kx[..., 0, 1], Kx[..., 0, 2] = -phi[..., 2], phi[..., 1]
    Kx[..., 1, 0], Kx[..., 1, 2] = phi[..., 2], -phi[..., 0]
    Kx[..., 2, 0], Kx[..., 2, 1] = -phi[..., 1], phi[..., 0]
    return np.eye(3) + c1[..., None, None] * Kx + c2[..., None, None] * (Kx @ Kx)


class _PoseProblem:
    """Eq. 4 on a window, with variables ``z = [dtheta (W,F,3), dgamma_xy (W,2)]`` (``dgamma`` only
    with ``opts.optimize_root``)."""

    def __init__(self, rv, tr, parents, offsets, free, cj, tgt, frames, cfg, opts=PoseBendOptions()):
        self.rv, self.tr = rv, tr
        self.optimize_root = opts.optimize_root
        self.parents, self.offsets = parents, offsets
        self.free, self.cfg = free, cfg
        N = rv.shape[0]
        self.start = max(0, int(frames.min()) - cfg.window_frames)
        self.stop = min(N, int(frames.max()) + cfg.window_frames + 1)
        W = self.stop - self.start
        self.W, self.F = W, free.shape[0]
        self.n_theta = W * self.F * 3
        self.n = self.n_theta + (W * 2 if self.optimize_root else 0)
        self.cj, self.tgt, self.frames = cj, tgt, frames
        self.wf = frames - self.start                     # window index of each control frame
        free_pos = -np.ones(rv.shape[1], dtype=np.int64)
        free_pos[free] = np.arange(self.F)
        # (control, ancestor) pairs whose rotation moves the control joint, ancestor free
        kk, aa = [], []
        for k, j in enumerate(cj):
            a = parents[j]
            while a >= 0:
                if free_pos[a] >= 0:
                    kk.append(k)
                    aa.append(a)
                a = parents[a]
        self.kk = np.array(kk, dtype=np.int64)
        self.aa = np.array(aa, dtype=np.int64)
        self.fa = free_pos[self.aa] if len(aa) else np.zeros(0, np.int64)
        self.pa = parents[self.aa] if len(aa) else np.zeros(0, np.int64)
        # differences that touch the window, in an extended window with 2 zero frames each side
        ext_frames = np.arange(self.start - 2, self.stop + 2)
        valid = (ext_frames >= 0) & (ext_frames < N)
        self.d1_ok = valid[1:] & valid[:-1]                # D between ext i and i+1
        self.d2_ok = valid[2:] & valid[1:-1] & valid[:-2]  # D2 centred at ext i+1

    def split(self, z):
        th = z[:self.n_theta].reshape(self.W, self.F, 3)
        gm = z[self.n_theta:].reshape(self.W, 2) if self.optimize_root else None
        return th, gm

    def apply(self, z):
        th, gm = self.split(z)
        rv = self.rv.copy()
        tr = self.tr.copy()
        rv[self.start:self.stop][:, self.free] += th
        if gm is not None:
            tr[self.start:self.stop, :2] += gm
        return rv, tr

    def loss_grad(self, z, delta=0.0):
        """Loss and gradient; ``delta`` > 0 smooths every norm, 0 is the autograd convention."""
        th, gm = self.split(z)
        g_th = np.zeros_like(th)
        # control term at the control frames only
        rv_c = self.rv[self.frames].copy()
        rv_c[:, self.free] += th[self.wf]
        tr_c = self.tr[self.frames].copy()
        if gm is not None:
            tr_c[:, :2] += gm[self.wf]
        x, R = forward_kinematics(self.parents, self.offsets, rv_c, tr_c)
        K = self.cj.shape[0]
        xk = x[np.arange(K), self.cj]
        r = xk[:, :2] - self.tgt
        d = np.sqrt(np.einsum("ij,ij->i", r, r) + delta * delta)
        D = float(np.mean(d))
        safe = np.where(d > 0, d, 1.0)
        gr = np.where((d > 0)[:, None], r / safe[:, None], 0.0) / K      # dD/dx_xy
        g3 = np.concatenate([gr, np.zeros((K, 1))], axis=1)
        if self.kk.size:
            kk, aa = self.kk, self.aa
            lever = xk[kk] - x[kk, aa]
            omega = np.cross(lever, g3[kk])                  # dD/d(world rotation vector)
            Rp = np.where((self.pa >= 0)[:, None, None], R[kk, np.maximum(self.pa, 0)], np.eye(3))
            Jl = _left_jacobian(rv_c[kk, aa])
            gvec = np.einsum("nji,nj->ni", Jl, np.einsum("nji,nj->ni", Rp, omega))
            np.add.at(g_th, (self.wf[kk], self.fa), gvec)
        g_gm = None
        if gm is not None:
            g_gm = np.zeros_like(gm)
            np.add.at(g_gm, self.wf, gr)
        # E_theta: sum_t ||D dtheta_t||
        lam = self.cfg.lam
        E, G1 = _sum_norm_diff(th.reshape(self.W, -1), self.d1_ok, 1, delta)
        g_th += lam * G1.reshape(th.shape)
        if gm is not None:
            E2, G2 = _sum_norm_diff(gm, self.d2_ok, 2, delta)
            g_gm += lam * G2
            E += E2
        loss = D + lam * E
        grad = g_th.ravel() if g_gm is None else np.concatenate([g_th.ravel(), g_gm.ravel()])
        return loss, grad, d


def _sum_norm_diff(v, ok, order, delta):
    """sum over valid rows of ||D^order v|| (v zero-padded by 2 rows each side) and its gradient.

    With ``delta`` = 0 the gradient at a zero difference is 0 (torch's norm convention); with
    ``delta`` > 0 each norm is ``sqrt(||.||^2 + delta^2) - delta``.
    """
    W = v.shape[0]
    ext = np.zeros((W + 4,) + v.shape[1:])
    ext[2:W + 2] = v
    if order == 1:
        Dv = ext[1:] - ext[:-1]
    else:
        Dv = ext[2:] - 2.0 * ext[1:-1] + ext[:-2]
    Dv = Dv * ok[:, None]
    n2 = np.einsum("ij,ij->i", Dv, Dv)
    if delta > 0:
        nrm = np.sqrt(n2 + delta * delta)
        E = float(np.sum(nrm - delta))
        U = Dv / nrm[:, None]
    else:
        nrm = np.sqrt(n2)
        E = float(np.sum(nrm))
        U = np.where((nrm > 0)[:, None], Dv / np.where(nrm > 0, nrm, 1.0)[:, None], 0.0)
    G = np.zeros_like(ext)
    if order == 1:
        G[1:] += U
        G[:-1] -= U
    else:
        G[2:] += U
        G[1:-1] -= 2.0 * U
        G[:-2] += U
    return E, G[2:W + 2]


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
