"""F_tr's converged mode: the authors' tape energy minimised to convergence by damped Gauss-Newton
in the headings, with a smoothing continuation and a banded KKT step (``docs/bending.md``). Called
by :func:`hops_graph.reference.tape.run_tape`; returns plain arrays, the caller builds the result.
"""
from __future__ import annotations

import logging

import numpy as np
from scipy.linalg import solve_banded

from .bend_common import continuation

log = logging.getLogger(__name__)

#: Heading smoothing of the L1 penalty in converged mode, rad: first and last stage. The energy
#: error of the last stage is below lam * eps_end times the fraction of entries sitting at about
#: eps_end (measured: 1e-4 relative on the certified straight-walk cases). A further stage to
#: 1e-8 rad gained 0.1 % of energy at 54k points but crawled for 3600 steps (4 minutes).
_EPS_START = 0.1
_EPS_END = 1e-7
#: Relative decrease that ends an intermediate continuation stage.
_STAGE_TOL = 1e-8


def run_converged(tape, idx, tgt, cfg, opts):
    """Minimise the F_tr energy to convergence (see ``docs/bending.md``).

    Variables are the headings ``a = cumsum(k)``. The two kinks of the energy are smoothed,
    ``||r|| -> sqrt(||r||^2 + delta^2)`` and ``|t| -> sqrt(t^2 + eps^2) - eps``, with a
    continuation ``delta, eps = 0.1, 0.01, ... -> delta_end, eps_end``. Each stage runs damped
    Gauss-Newton: exact Hessians of the two convex smoothed terms, Gauss-Newton for the map from
    headings to positions, Levenberg damping, Armijo backtracking on the smoothed energy. The step
    solves the KKT system of the quadratic model with the linearised positions ``y`` and their
    multipliers as extra unknowns, which makes it banded (5 unknowns per segment, bandwidth 5):
    O(N) per step although the reduced Hessian in ``a`` is dense.

    ``cfg``: the :class:`~hops_graph.reference.tape.TapeConfig` (``iterations`` resolved), ``opts``
    its ``TapeOptions``. Returns ``(x, dk, hist, total, converged, msg, last_step_m)``.
    """
    M = tape.k0.shape[0]
    mu = cfg.lam / M
    l1 = cfg.penalty == "l1"
    stages = continuation(opts.delta_start, opts.delta_end, _EPS_START, _EPS_END)
    a = np.cumsum(tape.k0)
    hist = [_energy_exact(tape, a, idx, tgt, cfg)]
    total = 0
    converged = False
    msg = ""
    a_prev = a
    for si, (delta, eps) in enumerate(stages):
        last = si == len(stages) - 1
        tol = opts.tol if last else _STAGE_TOL
        a, a_prev, total, stage_done = _stage(tape, idx, tgt, mu, delta, eps, l1, a, a_prev, total,
                                              cfg.iterations, tol)
        hist.append(_energy_exact(tape, a, idx, tgt, cfg))
        log.debug("F_tr converged: stage delta %.0e m eps %.0e rad, energy %.9f, %d iterations "
                  "so far", delta, eps, hist[-1], total)
        if not stage_done:
            msg = f"iteration cap {cfg.iterations} reached in stage {si + 1}/{len(stages)}"
            break
        if last:
            converged = True
            msg = (f"converged: relative decrease <= {opts.tol:g} at delta {delta:g} m, "
                   f"eps {eps:g} rad")
    x = tape.pos(None, tape.segments_from_headings(a))
    last = 0.0
    if a_prev is not a:
        x_prev = tape.pos(None, tape.segments_from_headings(a_prev))
        last = float(np.linalg.norm(x - x_prev, axis=1).max())
    if not converged:
        # one call among many: the caller reports the stopped calls once per solve (hops.py)
        log.debug("F_tr converged mode: %s; the last step moved the path by at most %.3g m", msg, last)
    dk = np.diff(a, prepend=0.0) - tape.k0
    return x, dk, hist, total, converged, msg, last


def _stage(tape, idx, tgt, mu, delta, eps, l1, a, a_prev, total, cap, tol):
    """One continuation stage: damped Gauss-Newton steps from the headings ``a`` until the relative
    decrease falls to ``tol`` (or the total step count reaches ``cap``). Returns ``(a, a_prev,
    total, done)``: the headings, those before the last accepted step, the total step count, and
    whether the stage ended by its test rather than by the cap."""
    F, aux = _smoothed(tape, a, idx, tgt, mu, delta, eps, l1)
    nu = 1e-9
    while total < cap:
        da, g = _gn_step(tape, idx, mu, eps, l1, aux, nu)
        slope = float(g @ da)
        if not slope < 0.0:                      # not a descent direction: fall back
            da, slope = -g, -float(g @ g)
            if not slope < 0.0:
                return a, a_prev, total, True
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
            return a, a_prev, total, True
    return a, a_prev, total, False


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
    da = _kkt_solve(t, Hd + nu, Ho, W, ga, gbar)
    G = np.cumsum(gbar[::-1], axis=0)[::-1]
    grad = np.einsum("ij,ij->i", G, t) + ga
    if not np.all(np.isfinite(da)):
        da = -grad
    return da, grad


def _kkt_solve(t, Hd, Ho, W, ga, gbar):
    """The heading step of the banded KKT system (NaN if LAPACK finds it singular).

    Unknowns per segment m: [lam_x, lam_y, da, y_x, y_y]; rows: the constraint
    y_m - y_{m-1} - t_m da_m = 0 (2), stationarity in da_m, stationarity in y_m (2). ``Hd``, ``Ho``:
    diagonal (damping included) and off-diagonal of the penalty's Hessian in the headings; ``W``
    (M,2,2): the distance term's Hessian in the positions; ``ga``, ``gbar``: the gradients.
    """
    M = t.shape[0]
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
    put(b + 2, b + 2, Hd)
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
        return sol[b + 2]
    except np.linalg.LinAlgError:
        return np.full(M, np.nan)
