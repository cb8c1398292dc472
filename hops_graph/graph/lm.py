"""Levenberg-Marquardt driven from Python around ``graph.linearize``: linear in the graph's size.

GTSAM's stock optimizers copy the whole ``Values`` into Python on every call of a Python
``CustomFactor`` (``../shared/notes/gtsam-python.md``), which makes them quadratic in the number
of variables. Calling ``graph.linearize(values)`` and ``graph.error(values)`` from Python passes
a ``Values`` that Python already holds, so nothing is copied. This loop keeps GTSAM's LM rules:
damping rows ``sqrt(lambda) I`` per variable, the step accepted when the error falls (lambda
divided by ``lambda_factor``), rejected otherwise (lambda multiplied), stopping on the same
relative and absolute error decrease tolerances and the same lambda bounds.

This is the engine the factor-graph solver (issue 5) builds on; it is tested on problems with a
known optimum.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LMConfig:
    """Settings of :func:`levenberg_marquardt` (GTSAM's ``LevenbergMarquardtParams`` defaults).

    ``max_iterations``: outer iterations (accepted or not); ``lambda_initial``,
    ``lambda_factor``, ``lambda_upper``, ``lambda_lower``: the damping schedule (dimensionless,
    in units of the whitened cost); ``relative_error_tol``, ``absolute_error_tol``: stop when
    the accepted decrease of the error (0.5 * sum of squared whitened residuals) falls below
    these, relatively or absolutely; ``error_tol``: stop when the error itself is below it.
    """

    max_iterations: int = 100
    lambda_initial: float = 1e-5
    lambda_factor: float = 10.0
    lambda_upper: float = 1e5
    lambda_lower: float = 0.0
    relative_error_tol: float = 1e-5
    absolute_error_tol: float = 1e-5
    error_tol: float = 0.0


@dataclass
class LMResult:
    """The optimized ``values``; ``iterations`` run; the error before and after; ``history`` of
    (iteration, lambda, error, accepted); ``time_s`` wall time; ``converged`` when a tolerance
    (not the iteration cap or the lambda bound) ended the loop."""

    values: object
    iterations: int
    error_before: float
    error_after: float
    converged: bool
    time_s: float
    history: list = field(default_factory=list)


def _damping(gtsam, values, lam: float):
    """One ``sqrt(lam) * I`` row block per variable, as a Gaussian factor graph."""
    damp = gtsam.GaussianFactorGraph()
    zeros = values.zeroVectors()
    s = float(np.sqrt(lam))
    for key in values.keys():
        d = len(zeros.at(key))
        damp.push_back(gtsam.JacobianFactor(key, s * np.eye(d), np.zeros(d), gtsam.noiseModel.Unit.Create(d)))
    return damp


def levenberg_marquardt(graph, values, config: LMConfig | None = None, label: str | None = None) -> LMResult:
    """Minimize ``graph.error`` from ``values`` (left unchanged); returns an :class:`LMResult`.

    With a ``label`` every outer iteration is logged at INFO as one line (iteration, error, lambda,
    time since the start), for progress on long solves; without one at DEBUG (many small solves)."""
    import gtsam

    cfg = config or LMConfig()
    t0 = time.perf_counter()
    current = gtsam.Values(values)
    err = graph.error(current)
    err0 = err
    lam = cfg.lambda_initial
    history = []
    converged = False
    it = 0
    while it < cfg.max_iterations:
        it += 1
        if err <= cfg.error_tol:
            converged = True
            break
        lin = graph.linearize(current)
        accepted = False
        while True:
            system = gtsam.GaussianFactorGraph()
            system.push_back(lin)
            system.push_back(_damping(gtsam, current, lam))
            delta = system.optimize()
            trial = current.retract(delta)
            new_err = graph.error(trial)
            history.append((it, lam, new_err, new_err < err))
            if new_err < err:
                accepted = True
                decrease = err - new_err
                current, err = trial, new_err
                lam = max(cfg.lambda_lower, lam / cfg.lambda_factor)
                break
            lam *= cfg.lambda_factor
            if lam > cfg.lambda_upper:
                break
        log.log(logging.INFO if label else logging.DEBUG, "%s: LM iteration %d: error %.6g, lambda %.1e, %.2f s",
                label or "LM", it, err, lam, time.perf_counter() - t0)
        if not accepted:
            log.debug("LM: lambda above %g without a decrease; stopping", cfg.lambda_upper)
            converged = True  # no further decrease is possible at this linearization point
            break
        if decrease < cfg.absolute_error_tol or decrease < cfg.relative_error_tol * (err + decrease):
            converged = True
            break
    return LMResult(current, it, float(err0), float(err), converged, time.perf_counter() - t0, history)
