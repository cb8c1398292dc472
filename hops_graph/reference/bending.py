"""Bending energies of HOPS (Guzov, Sattler, Pons-Moll): the flex tape F_tr (eq. 1-2) and the
pose bending F_theta (eq. 3-4), in numpy with analytic gradients.

F_tr, the flex tape (eq. 1-2)
=============================
The XY path ``points`` (N,2) m is an inextensible tape: segment lengths ``L`` are fixed and the
free variables are the discrete curvatures ``k`` (rad), the first differences of the segment
headings. Positions are rebuilt as ``x = anchor + cumsum(L * (cos a, sin a))``, ``a = cumsum(k)``.
The loss, with the reductions of the authors' code (``../shared/notes/method.md``), is::

    loss(k) = mean_c ||x_c(k) - p_c||_2 + lam * mean_n pen(k_n - k0_n)       pen = |.| ("l1")
                                                                             or (.)^2 ("l2")

with ``c`` over the K control rows (non-NaN rows of ``control``) and ``n`` over all M curvature
entries (the first one included). ``anchor``:

* ``"origin"`` (the authors'): a zero point is prepended, so the first segment runs from the world
  origin to ``points[0]`` and ``k[0]`` is that segment's absolute heading; changing it swings the
  whole path about the world origin. M = N.
* ``"first-point"``: ``points[0]`` is fixed and ``k[0]`` is the heading of the segment
  ``points[0] -> points[1]`` (changing it rotates the path rigidly about ``points[0]``). M = N - 1.

Two modes:

* ``mode="authors"`` is a faithful port of the authors' optimiser: Adam with torch's update rule
  (``torch.optim.Adam``, defaults betas (0.9, 0.999), eps 1e-8, no weight decay, bias-corrected as
  torch does it: ``m.lerp_(g, 1-b1)``, ``v = b2 v + (1-b2) g g``, ``denom = sqrt(v)/sqrt(1-b2^t) +
  eps``, ``k -= lr/(1-b1^t) * m/denom``), lr 1e-4, 1000 iterations, float64, starting at ``k0``.
  The gradient is the one torch autograd computes: ``d|x|/dx = sign(x)`` with ``sign(0) = 0``, and
  the Euclidean norm's gradient at a zero distance is **0** (torch's ``norm_backward`` masks the
  division ``x / ||x||`` to 0 where the norm is 0; ``torch.linalg.vector_norm`` and ``torch.norm``
  share it). A hand-written ``sqrt(sum(d**2))`` would give NaN there instead; we follow the library
  norm. ``lam`` defaults to 1e3, the authors' example configs (their code default is 1e4).
  Since ``|k - k0|`` is exactly 0 at the start, the first step is driven by the distance term only.
  At lr 1e-4 every entry moves by at most ~1e-4 rad per step, so the result is set by the budget,
  not by the energy: on a straight 4 m walk of 100 points from the origin with one control point
  40 cm to the side of frame 75, the path moves by 0.84 mm and the loss rises from 0.4000 to
  0.4090 (the L1 entries oscillate about ``k0`` at amplitude ~lr; method.md measured 1 mm and
  0.400 -> 0.409 with the authors' code on a walk whose sampling it does not give; 0.5-2 mm and
  0.4087-0.4098 over the samplings we tried). The budget also cuts the other way: the heading of
  frame i is the sum of i entries, each moved by ~lr per step, so on a long path with a distant
  control point the far end swings by (number of entries) * lr per step and the tape flails (one
  control point at 3/4 of a curved 16k-point walk: loss 0.40 -> 18.4; 54k points: -> 66.4; see
  ``tools/bench_bending.py``). Faithful to the method, so kept.
* ``mode="converged"`` minimises the *same* energy (same reductions, same ``lam``) to
  convergence. The two kinks are smoothed, ``||r|| -> sqrt(||r||^2 + delta^2)`` and
  ``|t| -> sqrt(t^2 + eps^2) - eps`` (exact at 0), with a continuation ``delta, eps = 0.1, 0.01,
  ..., 1e-7 m, 1e-7 rad``, each stage warm-started from the last. A stage is a damped Gauss-Newton
  run in the headings: exact Hessians of the two convex smoothed terms, Gauss-Newton for the map
  from headings to positions, Levenberg damping, Armijo backtracking. The reduced Hessian is dense
  (every control point depends on every earlier heading), but the KKT system of the step, with the
  linearised positions and their multipliers as extra unknowns, is banded (5 unknowns per segment,
  bandwidth 5): O(N) per step with LAPACK's banded solver. Measured: 60-100 steps on a single
  control point, 200-1000 on camera-like control sets. Scipy's L-BFGS-B on the bound-split form
  (``k - k0 = u - v``, ``u, v >= 0``) was tried first and dropped: it needed > 20000 iterations
  (> 500 s) at 54k points, and with a coarse continuation it stalled 1.2 % above the optimum.
  The energy is not convex: with L1, each kink location is its own local minimum, nearly equal in
  energy. Against an independent sequential-LP solve (``tests/test_bending.py``) the result was
  the LP optimum on four straight-walk cases out of five and 1.6 % above it on the fifth (a kink
  at entry 9 instead of a rotation at entry 0).

What the converged L1 optimum looks like, and the "spread" requirement
----------------------------------------------------------------------
Measured with this module and certified by a sequential linear program (straight 4 m walk, one
control point 40 cm to the side at 3 m, lam 1e3):

1. The L1 distance term is an exact penalty. With the mean over M entries, one rad of curvature
   costs ``lam / M`` while it moves the controlled point by its lever arm ``r`` (distance from the
   entry's pivot), worth ``r / K``. If ``lam K / M > r_max`` the optimum is ``k = k0``: the tape
   does not move at all (N = 101, 4 cm spacing: ``lam/M = 9.9 > 3 m``). Above the threshold the
   controlled point is reached exactly where reachable.
2. The L1 optimum is sparse: one or two non-zero entries, at the largest lever arm. With
   ``anchor="origin"`` that is ``k[0]`` (a swing of the whole path about the *world origin*, so the
   frames before the control point move too) and/or ``k[1]`` (a kink at ``points[0]``); with
   ``"first-point"`` it is ``k[0]``, a rigid rotation about the first point. (The continuous
   analogue is exact: sum |k - k0| is the total variation of the heading change, which a single
   kink minimises.) This is the opposite of "spread". The spread that the authors' results show
   comes from Adam's budget (every entry with a consistent gradient moves by the same ~lr per
   step, whatever its lever arm), not from the energy.
3. Reachability: the distance from the anchor to a point of a straight tape is its arc length, the
   largest possible; a point displaced sideways is therefore out of reach of a tape that runs
   straight from its anchor (miss ~ d^2 / 2r = 2 cm for d = 0.4 m, r = 4 m), whatever the penalty
   or the solver. A straight walk that does not pass through the anchor (the usual case for the
   world origin) can reach it.

Decision. ``mode="converged"`` keeps the L1 penalty and the origin anchor by default, because its
purpose is the fair comparison of method.md: *the same energy* run to convergence. The issue's
"spread" requirement is a property of ``penalty="l2"`` (the elastic-rod energy ``mean (k-k0)^2``:
its optimum distributes the change in proportion to each entry's lever arm, a smooth bend), so the
requirement is met, and tested, with ``mode="converged", penalty="l2"``; the L1 concentration is
tested as a documented property. "Spread" is measured by :func:`spread_stats`: the largest entry's
share of ``sum |k - k0|`` and the participation ratio ``(sum |dk|)^2 / sum dk^2`` (the effective
number of entries carrying the change): a single kink has share ~1 and ratio ~1.

F_theta, the pose bending (eq. 3-4)
===================================
:func:`bend_pose` deforms local joint rotations (axis-angle, SMPL's theta) of a chosen set of joints
(:func:`select_joints`: hands, arms, shoulders and pelvis by default, supp. 7) and the root XY
translation, on a window of ``w`` extra frames either side of the control frames, so that chosen
joints reach XY targets at chosen frames::

    loss = mean_k ||FK_{j_k}(theta_t_k, gamma_t_k)_xy - p_k||
           + lam * ( sum_t ||D theta^_t - D theta_t||_2  +  sum_t ||D2 gamma^_t - D2 gamma_t||_2 )

``D`` is the first temporal difference (eq. 3, over the free joints' rotation vectors), ``D2`` the
second difference of the root XY translation: the tape energy of eq. 2 written in Cartesian form.
The angle form of eq. 2 has no meaning on a root path that stands still (zero-length segments,
undefined headings) and, with positions as variables, cannot see motion along the path; the second
difference is its small-deformation form (curvature change and stretch both appear in it) and stays
defined. Differences that touch the window are included, so the window joins the fixed frames.
FK gradients are analytic (left Jacobian of SO(3)); only the control frames need FK. The paper
and method.md give no F_theta hyper-parameters; ours (``lam`` 1e-2, ``lr`` 1e-3, 1000 steps,
``window`` 15) are documented in :class:`PoseBendConfig`. As in F_tr the distance is an exact
penalty: a joint moves only while (lever arm / K) exceeds about ``2 lam`` (the sum of norms of the
first differences of a bump is twice its height), so ``lam`` must stay well below ~0.1. The sum of
norms of differences is a total variation in time, whose minimisers are not unique (any rise and
fall along one direction costs the same); ``mode="converged"`` (L-BFGS-B on the energy with every
norm smoothed as ``sqrt(.^2 + delta^2) - delta``, continuation 1e-2 -> 1e-7) therefore returns the
even ramp in and out of the control frames that the smoothing (strictly convex) prefers.
"""
from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass
from typing import Literal, Sequence

import numpy as np
from scipy.linalg import solve_banded
from scipy.optimize import minimize

from ..errors import ConfigError
from ..core.kinematics import forward_kinematics

log = logging.getLogger(__name__)

Mode = Literal["authors", "converged"]
Anchor = Literal["origin", "first-point"]
Penalty = Literal["l1", "l2"]

_MODES = ("authors", "converged")
_ANCHORS = ("origin", "first-point")
_PENALTIES = ("l1", "l2")


# --------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TapeConfig:
    """Parameters of F_tr. Every field applies to both modes unless said.

    ``lam``: rigidity lambda, m per (rad averaged over entries); 1e3 = the authors' example configs.
    ``lr``: Adam step, rad (authors mode; converged mode's Gauss-Newton has no step size: the
    value is accepted so one parameter set can drive both modes, and ignored). ``iterations``:
    Adam steps (authors; default 1000) or the cap on the total Gauss-Newton steps (converged;
    default 20000). ``anchor``, ``penalty``: see the module docstring. ``betas``, ``eps``: Adam's
    (torch defaults). ``tol``: converged mode, relative energy decrease that ends the last stage
    (intermediate stages end at 1e-8). ``delta_start``, ``delta_end``: converged mode, the
    distance smoothing continuation, m (divided by 10 per stage; the heading smoothing runs
    alongside from 0.1 to 1e-7 rad).
    """

    lam: float = 1e3
    lr: float = 1e-4
    iterations: int = 1000
    anchor: Anchor = "origin"
    penalty: Penalty = "l1"
    betas: tuple[float, float] = (0.9, 0.999)
    eps: float = 1e-8
    tol: float = 1e-13
    delta_start: float = 0.1
    delta_end: float = 1e-7

    def validate(self) -> "TapeConfig":
        if self.anchor not in _ANCHORS:
            raise ConfigError(f"anchor must be one of {_ANCHORS}, got {self.anchor!r}")
        if self.penalty not in _PENALTIES:
            raise ConfigError(f"penalty must be one of {_PENALTIES}, got {self.penalty!r}")
        _check_positive("lam", self.lam, allow_zero=True)
        _check_positive("lr", self.lr)
        _check_positive("eps", self.eps)
        _check_positive("tol", self.tol)
        _check_positive("delta_start", self.delta_start)
        _check_positive("delta_end", self.delta_end)
        if self.delta_end > self.delta_start:
            raise ConfigError(f"delta_end ({self.delta_end}) must not exceed delta_start "
                              f"({self.delta_start})")
        if not isinstance(self.iterations, (int, np.integer)) or self.iterations < 0:
            raise ConfigError(f"iterations must be a non-negative integer, got {self.iterations!r}")
        b1, b2 = self.betas
        if not (0.0 <= b1 < 1.0 and 0.0 <= b2 < 1.0):
            raise ConfigError(f"betas must lie in [0, 1), got {self.betas!r}")
        return self


_TAPE_PARAMS = tuple(TapeConfig.__dataclass_fields__)


def _check_positive(name, value, allow_zero=False):
    try:
        ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    except TypeError:
        ok = False
    if not ok:
        rule = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{name} must be a finite number {rule}, got {value!r}")


def _tape_config(mode: str, params: dict) -> TapeConfig:
    if mode not in _MODES:
        raise ConfigError(f"unknown bending mode {mode!r}; allowed: {_MODES}")
    params = dict(params)
    if "lambda" in params:          # the paper's name, usable through **{"lambda": ...}
        params["lam"] = params.pop("lambda")
    unknown = sorted(set(params) - set(_TAPE_PARAMS))
    if unknown:
        raise ConfigError(f"unknown F_tr parameter(s) {unknown}; allowed: {list(_TAPE_PARAMS)} "
                          "(and 'lambda' as an alias of 'lam')")
    if "betas" in params:
        params["betas"] = tuple(params["betas"])
    if mode == "converged" and "lr" in params:
        log.info("F_tr converged mode: lr=%g is not used by Gauss-Newton", params["lr"])
    if mode == "converged" and "iterations" not in params:
        params["iterations"] = 20000
    return TapeConfig(**params).validate()


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SpreadStats:
    """How a curvature change is distributed: ``peak_share`` = max|dk| / sum|dk| (1 for a single
    kink), ``participation`` = (sum|dk|)^2 / sum dk^2 (effective number of entries), ``total`` =
    sum|dk| rad. All NaN-free: a zero change gives share 0, participation 0."""

    peak_share: float
    participation: float
    total: float


def spread_stats(curvature_change: np.ndarray) -> SpreadStats:
    """:class:`SpreadStats` of a curvature change vector (rad)."""
    a = np.abs(np.asarray(curvature_change, dtype=np.float64))
    s = float(a.sum())
    if s == 0.0:
        return SpreadStats(0.0, 0.0, 0.0)
    return SpreadStats(float(a.max() / s), float(s * s / np.dot(a, a)), s)


class _LossHistory:
    """Loss at the start and at the end of a bending run, from its ``loss_history``."""

    loss_history: np.ndarray

    @property
    def initial_loss(self) -> float:
        return float(self.loss_history[0])

    @property
    def final_loss(self) -> float:
        return float(self.loss_history[-1])


@dataclass(frozen=True)
class BendResult(_LossHistory):
    """Outcome of F_tr.

    ``path`` (N,2) m: the bent path. ``curvature_change`` (M,) rad: ``k - k0`` (M = N for the
    origin anchor, N-1 for the first point). ``loss_history``: authors mode, the loss before each
    Adam step and after the last one (``iterations + 1`` values); converged mode, the exact
    (unsmoothed) energy at the start and after each smoothing stage. ``iterations``: Adam steps or
    total Gauss-Newton steps. ``converged``: whether a convergence test passed (authors mode runs
    a fixed budget and never claims it). ``control_distance`` (K,) m at the result.
    """

    path: np.ndarray
    curvature_change: np.ndarray
    loss_history: np.ndarray
    iterations: int
    converged: bool
    mode: str
    config: TapeConfig
    control_distance: np.ndarray
    message: str = ""
    #: Converged mode: the largest move of a path point in the last accepted step, m (how far from
    #: done a run that stopped at the iteration cap still was); 0 for authors mode.
    last_step_m: float = 0.0

    @property
    def spread(self) -> SpreadStats:
        return spread_stats(self.curvature_change)

    def summary(self) -> dict:
        """Plain-Python numbers for logs and JSON."""
        sp = self.spread
        return {"mode": self.mode, "iterations": self.iterations, "converged": self.converged,
                "initial_loss": self.initial_loss, "final_loss": self.final_loss,
                "max_control_distance_m": float(self.control_distance.max(initial=0.0)),
                "peak_share": sp.peak_share, "participation": sp.participation,
                "message": self.message, "config": asdict(self.config)}


# --------------------------------------------------------------------------------------------
# The tape
# --------------------------------------------------------------------------------------------
def _validate_points(points, control):
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 2 or P.shape[0] < 1:
        raise ValueError(f"points must have shape (N, 2) with N >= 1, got {P.shape}")
    if not np.all(np.isfinite(P)):
        bad = int(np.nonzero(~np.all(np.isfinite(P), axis=1))[0][0])
        raise ValueError(f"points must be finite; frame {bad} is {P[bad].tolist()}")
    C = np.asarray(control, dtype=np.float64)
    if C.shape != P.shape:
        raise ValueError(f"control must have the shape of points {P.shape} (NaN rows for frames "
                         f"without a control point), got {C.shape}")
    nan = np.isnan(C)
    partial = nan.any(axis=1) & ~nan.all(axis=1)
    if partial.any():
        bad = int(np.nonzero(partial)[0][0])
        raise ValueError(f"control frame {bad} is half NaN {C[bad].tolist()}: a row is either "
                         "a point or all NaN")
    if np.isinf(C).any():
        bad = int(np.nonzero(np.isinf(C).any(axis=1))[0][0])
        raise ValueError(f"control frame {bad} is infinite {C[bad].tolist()}")
    idx = np.nonzero(~nan[:, 0])[0]
    return P, idx, C[idx]


class _Tape:
    """The tape of ``points`` for an anchor: lengths, original curvature, position map, gradient.

    ``pos(k)`` returns the N positions; ``grad_k(k, g_pos)`` pulls a gradient on positions (N,2)
    back to the curvatures, in O(N) with reverse cumulative sums.
    """

    def __init__(self, points: np.ndarray, anchor: str):
        if anchor == "origin":
            self.base = np.zeros(2)
            seg = np.diff(np.vstack([np.zeros((1, 2)), points]), axis=0)
            self.off = 0
        else:
            self.base = points[0].copy()
            seg = np.diff(points, axis=0)
            self.off = 1
        self.L = np.hypot(seg[:, 0], seg[:, 1])
        heading = np.arctan2(seg[:, 1], seg[:, 0])
        self.k0 = np.diff(heading, prepend=0.0)
        self.n_points = points.shape[0]

    def _segments(self, k):
        return self.segments_from_headings(np.cumsum(k))

    def segments_from_headings(self, a):
        return np.stack([self.L * np.cos(a), self.L * np.sin(a)], axis=1)

    def pos(self, k, e=None):
        if e is None:
            e = self._segments(k)
        x = np.cumsum(e, axis=0) + self.base
        if self.off:
            x = np.vstack([self.base[None], x])
        return x

    def grad_k(self, e, g_pos):
        # dx_i/de_m = I for m <= i - off, so dL/de_m = sum_{i >= m + off} g_i (reverse cumsum);
        # de_m/da_m = L_m (-sin a_m, cos a_m) = perp(e_m); dL/dk_n = sum_{m >= n} dL/da_m.
        G = np.cumsum(g_pos[self.off:][::-1], axis=0)[::-1]
        g_a = G[:, 1] * e[:, 0] - G[:, 0] * e[:, 1]
        return np.cumsum(g_a[::-1])[::-1]


def _distance_grad(x, idx, targets, delta=0.0):
    """Mean distance (smoothed by ``delta`` if > 0) of x[idx] to targets and its gradient."""
    r = x[idx] - targets
    K = len(idx)
    if delta > 0.0:
        d = np.sqrt(np.einsum("ij,ij->i", r, r) + delta * delta)
        gr = r / d[:, None]
    else:
        d = np.sqrt(np.einsum("ij,ij->i", r, r))
        # torch's norm backward: x / ||x||, masked to 0 where ||x|| == 0
        safe = np.where(d > 0.0, d, 1.0)
        gr = np.where((d > 0.0)[:, None], r / safe[:, None], 0.0)
    g = np.zeros_like(x)
    np.add.at(g, idx, gr / K)
    return float(np.mean(d)), g


def tape_loss(path: np.ndarray, points: np.ndarray, control: np.ndarray, *, lam: float = 1e3,
              anchor: Anchor = "origin", penalty: Penalty = "l1") -> float:
    """Eq. 1 with the authors' reductions, for a candidate ``path`` against the original
    ``points`` (both (N,2) m) and ``control`` (N,2, NaN rows). Segment lengths are not checked."""
    P, idx, tgt = _validate_points(points, control)
    Q = np.asarray(path, dtype=np.float64)
    if Q.shape != P.shape:
        raise ValueError(f"path must have the shape of points {P.shape}, got {Q.shape}")
    k = _Tape(Q, anchor).k0
    k0 = _Tape(P, anchor).k0
    dk = np.angle(np.exp(1j * (np.cumsum(k) - np.cumsum(k0))))   # heading change, wrapped
    dk = np.diff(dk, prepend=0.0)
    D = float(np.mean(np.linalg.norm(Q[idx] - tgt, axis=1))) if len(idx) else 0.0
    R = np.mean(np.abs(dk)) if penalty == "l1" else np.mean(dk * dk)
    return D + lam * float(R) if len(dk) else D


# --------------------------------------------------------------------------------------------
# F_tr entry points
# --------------------------------------------------------------------------------------------
def bend_trajectory(points: np.ndarray, control: np.ndarray, mode: Mode = "authors",
                    **params) -> np.ndarray:
    """F_tr (eq. 1-2): bend the XY path ``points`` (N,2) m towards ``control`` (N,2) m, NaN rows
    where a frame has no control point. Returns the bent (N,2) path.

    ``mode``: ``"authors"`` (faithful port of the authors' Adam) or ``"converged"`` (the same
    energy minimised to convergence). ``params``: fields of :class:`TapeConfig` (``lam``, ``lr``,
    ``iterations``, ``anchor``, ``penalty``, ...). See :func:`bend_trajectory_result`.
    """
    return bend_trajectory_result(points, control, mode, **params).path


def bend_trajectory_result(points: np.ndarray, control: np.ndarray, mode: Mode = "authors",
                           **params) -> BendResult:
    """As :func:`bend_trajectory`, returning a :class:`BendResult` (path, curvature change, loss
    history, iterations, convergence flag). Raises :class:`ConfigError` for an unknown mode or
    parameter and ``ValueError`` for malformed arrays."""
    cfg = _tape_config(mode, params)
    P, idx, tgt = _validate_points(points, control)
    tape = _Tape(P, cfg.anchor)
    M = tape.k0.shape[0]
    if len(idx) == 0 or M == 0:
        if len(idx) == 0:
            log.warning("F_tr: no control points among %d frames; path returned unchanged", len(P))
        d = np.linalg.norm(P[idx] - tgt, axis=1)
        loss0 = float(d.mean()) if len(d) else 0.0
        return BendResult(P.copy(), np.zeros(M), np.array([loss0]), 0, True, mode, cfg, d,
                          "nothing to bend")
    if mode == "authors":
        return _run_authors(P, tape, idx, tgt, cfg)
    return _run_converged(P, tape, idx, tgt, cfg)


def _loss_grad_exact(tape, k, idx, tgt, cfg):
    """The authors' loss and its autograd gradient (sign(0) = 0, norm gradient 0 at 0)."""
    e = tape._segments(k)
    x = tape.pos(k, e)
    D, g_pos = _distance_grad(x, idx, tgt)
    dk = k - tape.k0
    M = dk.shape[0]
    if cfg.penalty == "l1":
        R = np.mean(np.abs(dk))
        g_R = np.sign(dk) / M
    else:
        R = np.mean(dk * dk)
        g_R = 2.0 * dk / M
    loss = D + cfg.lam * R
    grad = tape.grad_k(e, g_pos) + cfg.lam * g_R
    return loss, grad, x


def adam_torch(k: np.ndarray, loss_grad, iterations: int, lr: float,
               betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8):
    """Adam exactly as ``torch.optim.Adam`` (single-tensor path, no weight decay, no amsgrad).

    ``loss_grad(k) -> (loss, grad, extra)``. Returns the final parameters and the loss before each
    step plus after the last one. Operations follow torch's order: ``exp_avg.lerp_(g, 1 - b1)``,
    ``exp_avg_sq.mul_(b2).addcmul_(g, g, value=1 - b2)``,
    ``denom = sqrt(v) / sqrt(1 - b2^t) + eps``,
    ``param.addcdiv_(m, denom, value=-lr / (1 - b1^t))``.
    """
    b1, b2 = betas
    k = np.array(k, dtype=np.float64, copy=True)
    m = np.zeros_like(k)
    v = np.zeros_like(k)
    hist = np.empty(iterations + 1)
    w1 = 1.0 - b1
    w2 = 1.0 - b2
    for step in range(1, iterations + 1):
        loss, g, _ = loss_grad(k)
        hist[step - 1] = loss
        m += w1 * (g - m)                      # lerp with weight < 0.5: self + w * (end - self)
        v *= b2
        v += w2 * g * g
        bias_correction1 = 1.0 - b1 ** step
        bias_correction2 = 1.0 - b2 ** step
        step_size = lr / bias_correction1
        denom = np.sqrt(v) / (bias_correction2 ** 0.5) + eps
        k += -step_size * (m / denom)
    hist[iterations] = loss_grad(k)[0]
    return k, hist


def _run_authors(P, tape, idx, tgt, cfg):
    k, hist = adam_torch(tape.k0, lambda kk: _loss_grad_exact(tape, kk, idx, tgt, cfg),
                         cfg.iterations, cfg.lr, cfg.betas, cfg.eps)
    x = tape.pos(k)
    d = np.linalg.norm(x[idx] - tgt, axis=1)
    log.debug("F_tr authors: loss %.6f -> %.6f after %d Adam steps, max move %.3g m",
              hist[0], hist[-1], cfg.iterations, float(np.abs(x - P).max()))
    return BendResult(x, k - tape.k0, hist, cfg.iterations, False, "authors", cfg, d,
                      "fixed Adam budget (authors' optimiser); no convergence test")


def _run_converged(P, tape, idx, tgt, cfg):
    """Minimise the F_tr energy to convergence (see the module docstring).

    Variables are the headings ``a = cumsum(k)``. The two kinks of the energy are smoothed,
    ``||r|| -> sqrt(||r||^2 + delta^2)`` and ``|t| -> sqrt(t^2 + eps^2) - eps``, with a
    continuation ``delta, eps = 0.1, 0.01, ... -> delta_end, eps_end``. Each stage runs damped
    Gauss-Newton: exact Hessians of the two convex smoothed terms, Gauss-Newton for the map from
    headings to positions, Levenberg damping, Armijo backtracking on the smoothed energy. The step
    solves the KKT system of the quadratic model with the linearised positions ``y`` and their
    multipliers as extra unknowns, which makes it banded (5 unknowns per segment, bandwidth 5):
    O(N) per step although the reduced Hessian in ``a`` is dense.
    """
    M = tape.k0.shape[0]
    mu = cfg.lam / M
    l1 = cfg.penalty == "l1"
    stages = _continuation(cfg.delta_start, cfg.delta_end, _EPS_START, _EPS_END)
    a = np.cumsum(tape.k0)
    hist = [_energy_exact(tape, a, idx, tgt, cfg)]
    total = 0
    converged = False
    msg = ""
    a_prev = a
    for si, (delta, eps) in enumerate(stages):
        last = si == len(stages) - 1
        tol = cfg.tol if last else _STAGE_TOL
        F, aux = _smoothed(tape, a, idx, tgt, mu, delta, eps, l1)
        nu = 1e-9
        stage_done = False
        while total < cfg.iterations:
            da, g = _gn_step(tape, idx, mu, eps, l1, aux, nu)
            slope = float(g @ da)
            if not slope < 0.0:                      # not a descent direction: fall back
                da, slope = -g, -float(g @ g)
                if not slope < 0.0:
                    stage_done = True
                    break
            alpha = 1.0
            while True:
                Fn, auxn = _smoothed(tape, a + alpha * da, idx, tgt, mu, delta, eps, l1)
                if Fn <= F + 1e-4 * alpha * slope or alpha < 1e-10:
                    break
                alpha *= 0.5
            nu = max(nu * 0.3, 1e-12) if alpha == 1.0 else nu * 3.0
            total += 1
            dec = F - Fn
            if Fn < F:
                a_prev = a
                a = a + alpha * da
                F, aux = Fn, auxn
            if dec <= tol * max(1.0, abs(F)) or alpha < 1e-10:
                stage_done = True
                break
        hist.append(_energy_exact(tape, a, idx, tgt, cfg))
        log.debug("F_tr converged: stage delta %.0e m eps %.0e rad, energy %.9f, %d iterations "
                  "so far", delta, eps, hist[-1], total)
        if not stage_done:
            msg = f"iteration cap {cfg.iterations} reached in stage {si + 1}/{len(stages)}"
            break
        if last:
            converged = True
            msg = (f"converged: relative decrease <= {cfg.tol:g} at delta {delta:g} m, "
                   f"eps {eps:g} rad")
    x = tape.pos(None, tape.segments_from_headings(a))
    last = 0.0
    if a_prev is not a:
        x_prev = tape.pos(None, tape.segments_from_headings(a_prev))
        last = float(np.linalg.norm(x - x_prev, axis=1).max())
    if not converged:
        # one call among many: the caller reports the stopped calls once per solve (hops.py)
        log.debug("F_tr converged mode: %s; the last step moved the path by at most %.3g m", msg, last)
    d = np.linalg.norm(x[idx] - tgt, axis=1)
    dk = np.diff(a, prepend=0.0) - tape.k0
    return BendResult(x, dk, np.array(hist), total, converged, "converged", cfg, d, msg, last)


#: Heading smoothing of the L1 penalty in converged mode, rad: first and last stage. The energy
#: error of the last stage is below lam * eps_end times the fraction of entries sitting at about
#: eps_end (measured: 1e-4 relative on the certified straight-walk cases). A further stage to
#: 1e-8 rad gained 0.1 % of energy at 54k points but crawled for 3600 steps (4 minutes).
_EPS_START = 0.1
_EPS_END = 1e-7
#: Relative decrease that ends an intermediate continuation stage.
_STAGE_TOL = 1e-8


def _continuation(d0, d1, e0, e1):
    out = []
    d, e = d0, e0
    while True:
        out.append((max(d, d1), max(e, e1)))
        if d <= d1 * (1 + 1e-9) and e <= e1 * (1 + 1e-9):
            return out
        d, e = d / 10.0, e / 10.0


def _energy_exact(tape, a, idx, tgt, cfg):
    x = tape.pos(None, tape.segments_from_headings(a))
    dk = np.diff(a, prepend=0.0) - tape.k0
    D = float(np.mean(np.linalg.norm(x[idx] - tgt, axis=1)))
    R = np.mean(np.abs(dk)) if cfg.penalty == "l1" else np.mean(dk * dk)
    return D + cfg.lam * float(R)


def _smoothed(tape, a, idx, tgt, mu, delta, eps, l1):
    e = tape.segments_from_headings(a)
    x = tape.pos(None, e)
    r = x[idx] - tgt
    phi = np.sqrt(np.einsum("ij,ij->i", r, r) + delta * delta)
    dk = np.diff(a, prepend=0.0) - tape.k0
    if l1:
        psi = np.sqrt(dk * dk + eps * eps)
        pen = mu * float(np.sum(psi - eps))
    else:
        psi = None
        pen = mu * float(np.dot(dk, dk))
    return float(np.mean(phi)) + pen, (e, r, phi, dk, psi)


def _gn_step(tape, idx, mu, eps, l1, aux, nu):
    """Damped Gauss-Newton step in the headings and the smoothed energy's gradient."""
    e, r, phi, dk, psi = aux
    M = dk.shape[0]
    K = idx.shape[0]
    s = idx - tape.off                       # last segment that moves each control frame
    keep = s >= 0
    s, rr, ph = s[keep], r[keep], phi[keep]
    gbar = np.zeros((M, 2))
    np.add.at(gbar, s, rr / (ph[:, None] * K))
    Wc = (np.eye(2)[None] - rr[:, :, None] * rr[:, None, :] / ph[:, None, None] ** 2) \
        / (ph[:, None, None] * K)
    W = np.zeros((M, 2, 2))
    np.add.at(W, s, Wc)
    if l1:
        w = mu * eps * eps / psi ** 3
        gp = mu * dk / psi
    else:
        w = np.full(M, 2.0 * mu)
        gp = 2.0 * mu * dk
    ga = gp.copy()                           # D^T gp, D = first difference with a_{-1} = 0
    ga[:-1] -= gp[1:]
    Hd = w.copy()
    Hd[:-1] += w[1:]
    Ho = -w[1:]
    t = np.stack([-e[:, 1], e[:, 0]], axis=1)          # d e_m / d a_m
    # Unknowns per segment m: [lam_x, lam_y, da, y_x, y_y]; rows: the constraint
    # y_m - y_{m-1} - t_m da_m = 0 (2), stationarity in da_m, stationarity in y_m (2).
    n, bw = 5 * M, 5
    ab = np.zeros((2 * bw + 1, n))
    b = 5 * np.arange(M)
    bm, bn = b[:-1], b[1:]

    def put(rows, cols, vals):
        ab[bw + rows - cols, cols] = vals

    put(b, b + 3, 1.0)
    put(b + 1, b + 4, 1.0)
    put(bn, bm + 3, -1.0)
    put(bn + 1, bm + 4, -1.0)
    put(b, b + 2, -t[:, 0])
    put(b + 1, b + 2, -t[:, 1])
    put(b + 2, b + 2, Hd + nu)
    put(bm + 2, bn + 2, Ho)
    put(bn + 2, bm + 2, Ho)
    put(b + 2, b, -t[:, 0])
    put(b + 2, b + 1, -t[:, 1])
    put(b + 3, b + 3, W[:, 0, 0])
    put(b + 3, b + 4, W[:, 0, 1])
    put(b + 4, b + 3, W[:, 1, 0])
    put(b + 4, b + 4, W[:, 1, 1])
    put(b + 3, b, 1.0)
    put(b + 4, b + 1, 1.0)
    put(bm + 3, bn, -1.0)
    put(bm + 4, bn + 1, -1.0)
    rhs = np.zeros(n)
    rhs[b + 2] = -ga
    rhs[b + 3] = -gbar[:, 0]
    rhs[b + 4] = -gbar[:, 1]
    try:
        sol = solve_banded((bw, bw), ab, rhs, overwrite_ab=True, overwrite_b=True,
                           check_finite=False)
        da = sol[b + 2]
    except np.linalg.LinAlgError:
        da = np.full(M, np.nan)
    G = np.cumsum(gbar[::-1], axis=0)[::-1]
    grad = np.einsum("ij,ij->i", G, t) + ga
    if not np.all(np.isfinite(da)):
        da = -grad
    return da, grad


# --------------------------------------------------------------------------------------------
# F_theta: pose bending (eq. 3-4)
# --------------------------------------------------------------------------------------------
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
    """Parameters of F_theta (eq. 4).

    ``lam``: weight of the bending energies, m per rad (E_theta) and m per m (root); the L1 of the
    distances is an exact penalty, so a joint moves only while its lever arm / K exceeds ~2 lam.
    ``window``: w, extra frames either side of the control frames (supp. 7). ``lr``, ``iterations``:
    authors mode's Adam (rad or m per step; steps) or the cap on L-BFGS iterations (converged).
    ``optimize_root``: also move the root XY translation. ``tol``: converged mode's L-BFGS
    tolerance. ``delta_start``, ``delta_end``: converged mode's smoothing of every norm
    (continuation, /10 per stage). The defaults of lam, lr, iterations and window are this module's
    (the paper and method.md give none for F_theta).
    """

    lam: float = 1e-2
    window: int = 15
    lr: float = 1e-3
    iterations: int = 1000
    optimize_root: bool = True
    betas: tuple[float, float] = (0.9, 0.999)
    eps: float = 1e-8
    tol: float = 1e-12
    delta_start: float = 1e-2
    delta_end: float = 1e-7

    def validate(self) -> "PoseBendConfig":
        _check_positive("lam", self.lam, allow_zero=True)
        _check_positive("lr", self.lr)
        _check_positive("eps", self.eps)
        _check_positive("tol", self.tol)
        _check_positive("delta_start", self.delta_start)
        _check_positive("delta_end", self.delta_end)
        for name in ("window", "iterations"):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or v < 0:
                raise ConfigError(f"{name} must be a non-negative integer, got {v!r}")
        return self


_POSE_PARAMS = tuple(PoseBendConfig.__dataclass_fields__)


@dataclass(frozen=True)
class PoseBendResult(_LossHistory):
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
    """Eq. 4 on a window, with variables ``z = [dtheta (W,F,3), dgamma_xy (W,2)]``."""

    def __init__(self, rv, tr, parents, offsets, free, cj, tgt, frames, cfg):
        self.rv, self.tr = rv, tr
        self.parents, self.offsets = parents, offsets
        self.free, self.cfg = free, cfg
        N = rv.shape[0]
        self.start = max(0, int(frames.min()) - cfg.window)
        self.stop = min(N, int(frames.max()) + cfg.window + 1)
        W = self.stop - self.start
        self.W, self.F = W, free.shape[0]
        self.n_theta = W * self.F * 3
        self.n = self.n_theta + (W * 2 if cfg.optimize_root else 0)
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
        gm = z[self.n_theta:].reshape(self.W, 2) if self.cfg.optimize_root else None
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
    fields of :class:`PoseBendConfig`. Frames outside the window and joints outside
    ``free_joints`` are returned bit-for-bit unchanged.
    """
    if mode not in _MODES:
        raise ConfigError(f"unknown bending mode {mode!r}; allowed: {_MODES}")
    params = dict(params)
    if "lambda" in params:
        params["lam"] = params.pop("lambda")
    unknown = sorted(set(params) - set(_POSE_PARAMS))
    if unknown:
        raise ConfigError(f"unknown F_theta parameter(s) {unknown}; allowed: {list(_POSE_PARAMS)}")
    if mode == "converged" and "iterations" not in params:
        params["iterations"] = 5000
    cfg = PoseBendConfig(**params).validate()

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
    if cj.shape[0] == 0 or (free.shape[0] == 0 and not cfg.optimize_root):
        log.warning("F_theta: nothing to do (%d control points, %d free joints)", cj.shape[0],
                    free.shape[0])
        return PoseBendResult(rv.copy(), tr.copy(), (0, 0), np.array([0.0]), 0, True, mode, cfg,
                              np.zeros(cj.shape[0]), "nothing to bend")

    prob = _PoseProblem(rv, tr, par, off, free, cj, tg, fr, cfg)
    z0 = np.zeros(prob.n)
    if mode == "authors":
        z, hist = adam_torch(z0, prob.loss_grad, cfg.iterations, cfg.lr, cfg.betas, cfg.eps)
        total, converged, msg = cfg.iterations, False, "fixed Adam budget; no convergence test"
    else:
        z, hist, total, converged, msg = _pose_converged(prob, z0, cfg)
    rv_new, tr_new = prob.apply(z)
    d = prob.loss_grad(z)[2]
    log.debug("F_theta %s: loss %.6f -> %.6f, window [%d, %d), max distance %.4f m", mode,
              hist[0], hist[-1], prob.start, prob.stop, float(d.max()))
    return PoseBendResult(rv_new, tr_new, (prob.start, prob.stop), np.asarray(hist), int(total),
                          bool(converged), mode, cfg, d, msg)


def _pose_converged(prob, z, cfg):
    hist = [prob.loss_grad(z)[0]]
    total = 0
    res = None
    for delta, _ in _continuation(cfg.delta_start, cfg.delta_end, 1.0, 1.0):
        budget = cfg.iterations - total
        if budget <= 0:
            break
        res = minimize(lambda zz: prob.loss_grad(zz, delta)[:2], z, jac=True, method="L-BFGS-B",
                       options={"maxiter": budget, "maxfun": 2 * budget + 20, "ftol": cfg.tol,
                                "gtol": 1e-12, "maxcor": 30})
        z = res.x
        total += int(res.nit)
        hist.append(prob.loss_grad(z)[0])
    converged = res is not None and total < cfg.iterations and res.status in (0, 2)
    msg = str(res.message) if res is not None else "no iterations allowed"
    if not converged:
        log.warning("F_theta converged mode stopped without converging: %s", msg)
    return z, hist, total, converged, msg
