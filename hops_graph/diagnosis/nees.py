"""Is the reported uncertainty honest? The normalized estimation error squared (NEES) of the head
and object poses against their marginal covariances, where the capture has ``gt/``.

At a keyframe, ``e = Log(T_est^-1 T_true)`` (6-vector, GTSAM's tangent order: rotation rad, then
translation m, in the estimate's frame; the frame GTSAM's marginal covariances are in) and
``NEES = e^T Sigma^-1 e``. For an honest Gaussian estimate it is chi-square with 6 degrees of
freedom: mean 6, inside ``[chi2_6(0.025), chi2_6(0.975)] = [1.24, 14.4]`` 95 % of the time.
``mean_nees / 6`` is the factor by which the covariances are too small (> 1) or too large (< 1).

The head truth is the forward kinematics of ``gt/body.npz`` at the capture's head role; the object
truth is ``gt/objects`` at the keyframe's body frame (nearest sample). At most ``MAX_KEYFRAMES``
keyframes, evenly spread, are used.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_KEYFRAMES = 60
DOF = 6


@dataclass
class NeesSummary:
    """NEES of one pose track: ``what`` (``head`` or ``object <name>``), the keyframes used,
    mean and median NEES, the share inside the 95 % band and its bounds."""

    what: str
    samples: int
    mean_nees: float
    median_nees: float
    share_in_band: float
    band: tuple[float, float]
    covariance_scale: float


def band() -> tuple[float, float]:
    from scipy.stats import chi2

    return float(chi2.ppf(0.025, DOF)), float(chi2.ppf(0.975, DOF))


def nees_of(T_est: np.ndarray, T_true: np.ndarray, cov: np.ndarray) -> float:
    """NEES of one pose estimate (4x4) against the truth (4x4) and the 6x6 tangent covariance."""
    import gtsam

    e = gtsam.Pose3.Logmap(gtsam.Pose3(T_est).between(gtsam.Pose3(T_true)))
    return float(e @ np.linalg.solve(cov, e))


def summarize(what: str, values: list[float]) -> NeesSummary:
    lo, hi = band()
    v = np.asarray(values, np.float64)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return NeesSummary(what, 0, float("nan"), float("nan"), float("nan"), (lo, hi), float("nan"))
    return NeesSummary(what, int(len(v)), float(v.mean()), float(np.median(v)),
                       float(np.mean((v >= lo) & (v <= hi))), (lo, hi), float(v.mean() / DOF))


def _subsample(K: int) -> np.ndarray:
    return np.unique(np.linspace(0, K - 1, min(K, MAX_KEYFRAMES)).round().astype(np.int64))


def head_and_object_nees(p, values, marginals) -> list[NeesSummary]:
    """NEES of the head (and of every object with truth) at a subsample of keyframes; empty when
    the capture has no ``gt/``."""
    from ..core.kinematics import body_fk
    from ..core.geometry import make_pose

    gt = p.capture.gt
    if gt is None:
        return []
    ks = _subsample(len(p.kf))
    x, R = body_fk(gt.body)
    ih = p.capture.role_index("head")
    frames = np.clip(p.kf[ks], 0, len(gt.body.t) - 1)
    T_true = make_pose(R[frames, ih], x[frames, ih])
    heads = [nees_of(values.atPose3(int(p.head_keys[k])).matrix(), T_true[m],
                     marginals.marginalCovariance(int(p.head_keys[k]))) for m, k in enumerate(ks)]
    out = [summarize("head", heads)]
    for name, keys in p.object_keys.items():
        if name not in gt.objects:
            continue
        t_obj, T_obj = gt.objects[name]
        idx = np.clip(np.searchsorted(t_obj, p.kt[ks]), 0, len(t_obj) - 1)
        cache: dict[int, np.ndarray] = {}
        vals = []
        for m, k in enumerate(ks):
            key = int(keys[k])
            if key not in cache:
                cache[key] = marginals.marginalCovariance(key)
            vals.append(nees_of(values.atPose3(key).matrix(), T_obj[idx[m]], cache[key]))
        out.append(summarize(f"object {name}", vals))
    return out
