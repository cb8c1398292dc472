"""F_tr, the flex tape of HOPS (eq. 1-2): the XY path as an inextensible tape whose discrete
curvatures bend it towards control points, in numpy with analytic gradients. Two modes: ``authors``
(a faithful port of the authors' Adam budget, :mod:`~hops_graph.reference.adam`) and ``converged``
(the same energy to convergence, :mod:`~hops_graph.reference.tape_converged`). The energy, the
two modes, the anchors and what the optimum looks like: ``docs/bending.md``.
"""
from __future__ import annotations

import logging
from dataclasses import asdict, dataclass, replace

import numpy as np

from ..errors import ConfigError
from .adam import adam_torch
from .bend_common import (ANCHORS, PENALTIES, Anchor, LossHistory, Mode, Penalty, check_count,
                          check_mode, check_positive, check_smoothing)
from .tape_converged import run_converged

log = logging.getLogger(__name__)


# --------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TapeConfig:
    """One F_tr call (eq. 1-2), the one definition for the pipeline's tapes (``head_tape``,
    ``relocation.tape``, ``hand_tape``) and :func:`bend_trajectory`.

    ``mode``: ``authors`` (their Adam budget, quirks included) or ``converged`` (the same energy
    to convergence); ``lam``: tape rigidity lambda, m per (rad averaged over entries), 1e3 = the
    authors' example configs; ``lr``: Adam step, rad (authors mode; converged mode's Gauss-Newton
    has no step size: the value is accepted so one parameter set can drive both modes, and
    ignored); ``iterations``: Adam steps (authors) or the cap on the total Gauss-Newton steps
    (converged), None for the mode's default (1000 and 20000); ``anchor``: ``origin`` (the
    authors' tape starts at the world origin) or ``first-point``; ``penalty``: ``l1`` (the
    authors') or ``l2``. The optimisers' own settings are :class:`TapeOptions`.
    """

    mode: Mode = "authors"
    lam: float = 1e3
    lr: float = 1e-4
    iterations: int | None = None
    anchor: Anchor = "origin"
    penalty: Penalty = "l1"

    def __post_init__(self):
        self.validate()

    def validate(self) -> "TapeConfig":
        check_mode(self.mode)
        if self.anchor not in ANCHORS:
            raise ConfigError(f"anchor must be one of {ANCHORS}, got {self.anchor!r}")
        if self.penalty not in PENALTIES:
            raise ConfigError(f"penalty must be one of {PENALTIES}, got {self.penalty!r}")
        check_positive("lam", self.lam, allow_zero=True)
        check_positive("lr", self.lr)
        check_count("iterations", self.iterations, allow_none=True)
        return self

    def resolved(self) -> "TapeConfig":
        """This config with ``iterations`` set (the mode's default when None)."""
        if self.iterations is not None:
            return self
        return replace(self, iterations=_DEFAULT_ITERATIONS[self.mode])


_DEFAULT_ITERATIONS = {"authors": 1000, "converged": 20000}


@dataclass(frozen=True)
class TapeOptions:
    """The optimisers' settings of F_tr, which the pipeline leaves at their defaults. ``betas``,
    ``eps``: Adam's (torch defaults; authors mode). ``tol``: converged mode, relative energy
    decrease that ends the last stage (intermediate stages end at 1e-8). ``delta_start``,
    ``delta_end``: converged mode, the distance smoothing continuation, m (divided by 10 per
    stage; the heading smoothing runs alongside from 0.1 to 1e-7 rad)."""

    betas: tuple[float, float] = (0.9, 0.999)
    eps: float = 1e-8
    tol: float = 1e-13
    delta_start: float = 0.1
    delta_end: float = 1e-7

    def validate(self) -> "TapeOptions":
        check_smoothing(self)
        if self.delta_end > self.delta_start:
            raise ConfigError(f"delta_end ({self.delta_end}) must not exceed delta_start "
                              f"({self.delta_start})")
        b1, b2 = self.betas
        if not (0.0 <= b1 < 1.0 and 0.0 <= b2 < 1.0):
            raise ConfigError(f"betas must lie in [0, 1), got {self.betas!r}")
        return self


_CONFIG_PARAMS = ("lam", "lr", "iterations", "anchor", "penalty")
_OPTION_PARAMS = tuple(TapeOptions.__dataclass_fields__)
#: The keywords of :func:`bend_trajectory` (besides ``mode``).
_TAPE_PARAMS = _CONFIG_PARAMS + _OPTION_PARAMS


def _tape_settings(mode: str, params: dict) -> tuple[TapeConfig, TapeOptions]:
    """The resolved :class:`TapeConfig` and the :class:`TapeOptions` of ``bend_trajectory``'s
    keywords."""
    check_mode(mode)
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
    opts = TapeOptions(**{k: params.pop(k) for k in _OPTION_PARAMS if k in params}).validate()
    return TapeConfig(mode=mode, **params).resolved(), opts


def _tape_config(mode: str, params: dict) -> TapeConfig:
    """The resolved :class:`TapeConfig` of ``bend_trajectory``'s keywords."""
    return _tape_settings(mode, params)[0]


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


@dataclass(frozen=True)
class BendResult(LossHistory):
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
    #: The optimisers' settings of the call.
    options: TapeOptions = TapeOptions()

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
                "message": self.message, "config": self._settings()}

    def _settings(self) -> dict:
        """The call's settings without the mode (a key of its own), options included."""
        cfg = {k: v for k, v in asdict(self.config).items() if k != "mode"}
        return {**cfg, **asdict(self.options)}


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
    ``iterations``, ``anchor``, ``penalty``) and :class:`TapeOptions`. See :func:`bend_trajectory_result`.
    """
    return bend_trajectory_result(points, control, mode, **params).path


def bend_trajectory_result(points: np.ndarray, control: np.ndarray, mode: Mode = "authors",
                           **params) -> BendResult:
    """As :func:`bend_trajectory`, returning a :class:`BendResult` (path, curvature change, loss
    history, iterations, convergence flag). Raises :class:`ConfigError` for an unknown mode or
    parameter and ``ValueError`` for malformed arrays."""
    cfg, opts = _tape_settings(mode, params)
    return run_tape(points, control, cfg, opts)


def run_tape(points: np.ndarray, control: np.ndarray, config: TapeConfig,
             options: TapeOptions = TapeOptions()) -> BendResult:
    """F_tr with a :class:`TapeConfig` (the pipeline's call; ``iterations`` None takes the mode's
    default) and :class:`TapeOptions`. As :func:`bend_trajectory_result` otherwise."""
    cfg = config.resolved()
    mode = cfg.mode
    P, idx, tgt = _validate_points(points, control)
    tape = _Tape(P, cfg.anchor)
    M = tape.k0.shape[0]
    if len(idx) == 0 or M == 0:
        if len(idx) == 0:
            log.warning("F_tr: no control points among %d frames; path returned unchanged", len(P))
        d = np.linalg.norm(P[idx] - tgt, axis=1)
        loss0 = float(d.mean()) if len(d) else 0.0
        return BendResult(P.copy(), np.zeros(M), np.array([loss0]), 0, True, mode, cfg, d,
                          "nothing to bend", options=options)
    if mode == "authors":
        return _run_authors(P, tape, idx, tgt, cfg, options)
    x, dk, hist, total, converged, msg, last = run_converged(tape, idx, tgt, cfg, options)
    d = np.linalg.norm(x[idx] - tgt, axis=1)
    return BendResult(x, dk, np.array(hist), total, converged, "converged", cfg, d, msg, last,
                      options)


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


def _run_authors(P, tape, idx, tgt, cfg, opts):
    k, hist = adam_torch(tape.k0, lambda kk: _loss_grad_exact(tape, kk, idx, tgt, cfg),
                         cfg.iterations, cfg.lr, opts.betas, opts.eps)
    x = tape.pos(k)
    d = np.linalg.norm(x[idx] - tgt, axis=1)
    log.debug("F_tr authors: loss %.6f -> %.6f after %d Adam steps, max move %.3g m",
              hist[0], hist[-1], cfg.iterations, float(np.abs(x - P).max()))
    return BendResult(x, k - tape.k0, hist, cfg.iterations, False, "authors", cfg, d,
                      "fixed Adam budget (authors' optimiser); no convergence test", options=opts)
