"""Whitened residuals of the graph's factors at a solution, and their statistics per family.

A factor's whitened residual is ``w = Sigma^-1/2 r`` with ``r`` its unwhitened error
(``factor.unwhitenedError(values)``) and ``Sigma`` the diagonal base noise of its model (the
Gaussian inside a robust model). Under a noise model that fits, every component of ``w`` is a unit
normal draw. A robust model also gives the factor a weight ``rho'(|w|)/|w|`` in ``[0, 1]`` (1 for a
Gaussian factor), ``|w|`` being the norm of the factor's whole whitened residual.

Statistics (dimensionless, in units of the configured sigma):

- ``chi2_per_dof``: ``sum |w|^2 / sum dim`` over the family's factors (1 when the noise fits);
- ``weighted_chi2_per_dof``: ``sum weight |w|^2 / sum weight dim`` (the robust kernel's view);
- ``robust_scale``: ``1.4826 median |w_j|`` over the components (1 for unit normal draws, barely
  moved by outliers);
- ``beyond_3sigma``: the share of components with ``|w_j| > 3`` (0.27 % for unit normal draws);
- ``variance_factor``: ``sum weight |w|^2 / redundancy`` (about 1 when the noise fits, whatever
  share of the residuals the solution absorbed; :mod:`hops_graph.diagnosis.redundancy`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Quantiles of the robust weights reported per family.
WEIGHT_QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)
#: Axis names of a Pose3 residual (GTSAM's order: rotation first).
POSE_AXES = ("rot_x", "rot_y", "rot_z", "pos_x", "pos_y", "pos_z")
MAD_TO_SIGMA = 1.4826


@dataclass
class FamilyResiduals:
    """The whitened residuals of one family: ``w`` (M, D) per factor (NaN-padded when the family's
    factors differ in dimension), ``dims`` (M,), ``weights`` (M,), ``times`` (M,) s (body time of
    the factor's latest keyframe), ``sigmas`` (M, D) the base sigmas (rad or m), ``robust`` whether
    the family's factors carry a robust kernel."""

    family: str
    w: np.ndarray
    dims: np.ndarray
    weights: np.ndarray
    times: np.ndarray
    sigmas: np.ndarray
    robust: bool
    leverage: np.ndarray | None = None


@dataclass
class GroupStats:
    """Statistics of a family or of a group of its axes (see the module docstring)."""

    count: int
    dof: int
    chi2_per_dof: float
    weighted_chi2_per_dof: float
    robust_scale: float
    beyond_3sigma: float
    median_sigma: float
    redundancy: float = float("nan")
    variance_factor: float = float("nan")


def _base_and_weight(model, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, bool]:
    """Whitened residual, base sigmas and robust weight of one factor's error ``r``."""
    robust = hasattr(model, "robust") and hasattr(model, "noise")
    base = model.noise() if robust else model
    w = np.asarray(base.whiten(r), np.float64)
    sig = np.asarray(base.sigmas(), np.float64)
    weight = float(model.robust().weight(float(np.linalg.norm(w)))) if robust else 1.0
    return w, sig, weight, robust


def family_residuals(factors, values, marginals=None) -> dict[str, FamilyResiduals]:
    """Per family (``Factor.family``), the whitened residuals of its factors at ``values``; with
    ``marginals`` (a :class:`gtsam.Marginals` of the final graph) their leverages too."""
    from .redundancy import factor_leverages

    rows: dict[str, list] = {}
    for f in factors:
        r = np.asarray(f.factor.unwhitenedError(values), np.float64).ravel()
        w, sig, weight, robust = _base_and_weight(f.factor.noiseModel(), r)
        h = factor_leverages(f.factor, values, marginals) if marginals is not None else np.full(len(w), np.nan)
        rows.setdefault(f.family, []).append((w, sig, h, weight, float(f.time), robust))
    out = {}
    for fam, lst in rows.items():
        D = max(len(x[0]) for x in lst)
        W, S, H = (np.full((len(lst), D), np.nan) for _ in range(3))
        for i, (w, sig, h, *_rest) in enumerate(lst):
            W[i, :len(w)], S[i, :len(sig)], H[i, :len(h)] = w, sig, h
        out[fam] = FamilyResiduals(fam, W, np.array([len(x[0]) for x in lst]), np.array([x[3] for x in lst]),
                                   np.array([x[4] for x in lst]), S, any(x[5] for x in lst),
                                   H if marginals is not None else None)
    return out


def group_stats(fr: FamilyResiduals, axes: list[int] | None = None) -> GroupStats:
    """Statistics of ``fr`` over the axes ``axes`` (all when None)."""
    W = fr.w if axes is None else fr.w[:, axes]
    S = fr.sigmas if axes is None else fr.sigmas[:, axes]
    ok = np.isfinite(W)
    dof_i = ok.sum(axis=1)
    sq_i = np.where(ok, W, 0.0) ** 2
    sq = sq_i.sum(axis=1)
    comps = np.abs(W[ok])
    dof = int(dof_i.sum())
    wsum = float((fr.weights * dof_i).sum())
    red = float("nan")
    if fr.leverage is not None:
        Hg = fr.leverage if axes is None else fr.leverage[:, axes]
        red = wsum - float(np.nansum(Hg))
    return GroupStats(
        count=int(len(W)), dof=dof,
        chi2_per_dof=float(sq.sum() / dof) if dof else float("nan"),
        weighted_chi2_per_dof=float((fr.weights * sq).sum() / wsum) if wsum > 0 else float("nan"),
        robust_scale=float(MAD_TO_SIGMA * np.median(comps)) if len(comps) else float("nan"),
        beyond_3sigma=float(np.mean(comps > 3.0)) if len(comps) else float("nan"),
        median_sigma=float(np.nanmedian(S)) if np.isfinite(S).any() else float("nan"),
        redundancy=red, variance_factor=float((fr.weights * sq).sum() / red) if red > 1e-9 else float("nan"))


def axis_groups(fr: FamilyResiduals) -> dict[str, list[int]]:
    """The axis groups reported for a family: for a 6-D pose family ``rotation`` (rad) and
    ``translation`` (m) and each of its axes; for other families of D > 1 each axis
    (``axis_0`` ...). Empty for scalar families or families of mixed dimension."""
    D = fr.w.shape[1]
    if D <= 1 or len(set(fr.dims.tolist())) != 1:
        return {}
    if D == 6:
        out = {"rotation": [0, 1, 2], "translation": [3, 4, 5]}
        out.update({name: [i] for i, name in enumerate(POSE_AXES)})
        return out
    return {f"axis_{i}": [i] for i in range(D)}


def weight_quantiles(fr: FamilyResiduals) -> dict[str, float]:
    """The robust weights' quantiles (``q0`` ... ``q100``; all 1 for a Gaussian family)."""
    return {f"q{int(round(q * 100))}": float(np.quantile(fr.weights, q)) for q in WEIGHT_QUANTILES}
