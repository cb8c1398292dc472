"""The robust 2D rigid fit of Step 2 (supp. 7.2): weighted least squares and RANSAC.

1. :func:`fit_rigid_2d` -- weighted least-squares 2D rotation + translation (Kabsch without
   scale, proper rotations only; closed form in 2D).
2. :func:`ransac_rigid_2d` -- RANSAC over minimal 2-point samples, all hypotheses scored at once
   (one small matrix product), then refit on the inliers until the inlier set is stable.

Pure functions over (K,2) arrays in metres; :mod:`hops_graph.reference.time_offset` runs them
once per candidate time offset.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.geometry import make_pose, rot_z
from ..errors import SolverError


@dataclass(frozen=True)
class Rigid2D:
    """A 2D rigid transform ``x_dst = R(yaw) x_src + translation`` (yaw rad, translation (2,) m)."""

    yaw: float
    translation: np.ndarray

    @property
    def rotation(self) -> np.ndarray:
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        return np.array([[c, -s], [s, c]])

    def apply(self, p: np.ndarray) -> np.ndarray:
        """Map points (...,2)."""
        return np.asarray(p)[..., :2] @ self.rotation.T + self.translation

    def as_pose(self, z_m: float = 0.0) -> np.ndarray:
        """The 4x4 pose: yaw about z, translation (x, y, ``z_m``)."""
        return make_pose(rot_z(self.yaw), np.array([self.translation[0], self.translation[1], z_m]))


def _as_xy(a, name: str) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] < 2:
        raise ValueError(f"{name} must have shape (K,2) (or (K,3), z ignored), got {a.shape}")
    return a[:, :2]


def fit_rigid_2d(src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None) -> Rigid2D:
    """Least-squares 2D rotation + translation mapping ``src`` (K,2) onto ``dst`` (K,2).

    Minimizes ``sum_k w_k |R src_k + t - dst_k|^2`` over proper rotations R (no reflection, no
    scale). In 2D the Kabsch/Umeyama solution is closed form: with centred points s, d,
    ``yaw = atan2(sum w (s x d), sum w (s . d))`` and ``t = mean_w(dst) - R mean_w(src)``.
    Raises :class:`SolverError` when the points do not fix a rotation (fewer than 2 with weight,
    or all at one place).
    """
    src, dst = _as_xy(src, "src"), _as_xy(dst, "dst")
    if src.shape != dst.shape:
        raise ValueError(f"src and dst must have the same shape, got {src.shape} and {dst.shape}")
    w = np.ones(len(src)) if weights is None else np.asarray(weights, dtype=np.float64)
    if w.shape != (len(src),) or (w < 0).any() or not np.isfinite(w).all():
        raise ValueError(f"weights must be (K,) finite and >= 0, got shape {w.shape}")
    wsum = w.sum()
    if (w > 0).sum() < 2 or wsum <= 0:
        raise SolverError(f"a 2D rigid fit needs at least 2 weighted points, got {(w > 0).sum()}")
    mu_s = w @ src / wsum
    mu_d = w @ dst / wsum
    s, d = src - mu_s, dst - mu_d
    dot = w @ (s[:, 0] * d[:, 0] + s[:, 1] * d[:, 1])
    cross = w @ (s[:, 0] * d[:, 1] - s[:, 1] * d[:, 0])
    if np.hypot(dot, cross) <= 1e-12 * max(1.0, w @ (s * s).sum(axis=1)):
        raise SolverError("a 2D rigid fit needs points that are not all at one place")
    yaw = float(np.arctan2(cross, dot))
    c, sn = np.cos(yaw), np.sin(yaw)
    t = mu_d - np.array([c * mu_s[0] - sn * mu_s[1], sn * mu_s[0] + c * mu_s[1]])
    return Rigid2D(yaw, t)


# ----------------------------------------------------------------------------- RANSAC
@dataclass(frozen=True)
class RansacResult:
    """Outcome of :func:`ransac_rigid_2d`.

    ``yaw`` rad and ``translation`` (2,) m of ``dst = R src + t`` (refit on the inliers);
    ``inliers`` (K,) bool, |residual| <= threshold; ``rms_m`` RMS of the inlier residuals;
    ``cost_m2`` the truncated quadratic (MSAC) cost sum(min(r^2, threshold^2)) over all points;
    ``n_hypotheses`` how many 2-point samples made a hypothesis.
    """

    yaw: float
    translation: np.ndarray
    inliers: np.ndarray
    rms_m: float
    cost_m2: float
    n_hypotheses: int

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())

    @property
    def model(self) -> Rigid2D:
        return Rigid2D(self.yaw, self.translation)


def _sample_pairs(n: int, iterations: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """``iterations`` index pairs (i, j), i != j, uniform over the n points; seeded."""
    rng = np.random.default_rng(seed)
    i = rng.integers(0, n, iterations)
    j = (i + rng.integers(1, n, iterations)) % n
    return i, j


def _sq_residuals(c, s, t, src, dst):
    """Squared residuals |R_h src_k + t_h - dst_k|^2 for hypotheses h (H,) and points k, (H,K).

    Expanded so that all the (H,K) work is one (H,8) x (8,K) product:
    ``|s|^2 + |d|^2 + |t|^2 + 2 (R^T t).s - 2 [cos (s.d) + sin (s x d)] - 2 t.d``.
    Callers centre the points first, which keeps the cancellation harmless (entries may come
    out a rounding error below zero; only comparisons with the threshold follow).
    """
    u0 = c * t[:, 0] + s * t[:, 1]
    u1 = -s * t[:, 0] + c * t[:, 1]
    A = np.column_stack([2 * u0, 2 * u1, -2 * c, -2 * s, -2 * t[:, 0], -2 * t[:, 1],
                         (t * t).sum(axis=1), np.ones_like(c)])
    B = np.vstack([src[:, 0], src[:, 1],
                   src[:, 0] * dst[:, 0] + src[:, 1] * dst[:, 1],
                   src[:, 0] * dst[:, 1] - src[:, 1] * dst[:, 0],
                   dst[:, 0], dst[:, 1], np.ones(len(src)),
                   (src * src).sum(axis=1) + (dst * dst).sum(axis=1)])
    return A @ B


def _residual_sq(model: Rigid2D, src, dst) -> np.ndarray:
    r = model.apply(src) - dst
    return (r * r).sum(axis=1)


def _ransac(src, dst, pi, pj, threshold_m, min_pair_distance_m, max_refits=10):
    """RANSAC core on centred points; returns (Rigid2D or None, inliers, rms, cost, n_hyp)."""
    thr2 = threshold_m * threshold_m
    K = len(src)
    ds = src[pj] - src[pi]
    dd = dst[pj] - dst[pi]
    ls = np.hypot(ds[:, 0], ds[:, 1])
    ld = np.hypot(dd[:, 0], dd[:, 1])
    # a pair can only be two inliers if its lengths agree to within twice the threshold
    valid = (ls >= max(min_pair_distance_m, 1e-9)) & (np.abs(ls - ld) <= 2 * threshold_m)
    n_hyp = int(valid.sum())
    if n_hyp == 0:
        return None, np.zeros(K, bool), np.inf, K * thr2, 0
    ds, dd = ds[valid], dd[valid]
    yaw = np.arctan2(ds[:, 0] * dd[:, 1] - ds[:, 1] * dd[:, 0], (ds * dd).sum(axis=1))
    c, s = np.cos(yaw), np.sin(yaw)
    ms = 0.5 * (src[pi[valid]] + src[pj[valid]])
    md = 0.5 * (dst[pi[valid]] + dst[pj[valid]])
    t = md - np.column_stack([c * ms[:, 0] - s * ms[:, 1], s * ms[:, 0] + c * ms[:, 1]])
    r2 = _sq_residuals(c, s, t, src, dst)
    count = np.count_nonzero(r2 <= thr2, axis=1)
    tied = np.flatnonzero(count == count.max())   # most inliers; ties: lowest truncated cost
    best = int(tied[np.argmin(np.minimum(r2[tied], thr2).sum(axis=1))]) if len(tied) > 1 else int(tied[0])
    model = Rigid2D(float(yaw[best]), t[best])
    inl = r2[best] <= thr2
    # local optimization: least squares on the inliers, until the inlier set is stable
    for _ in range(max_refits):
        if inl.sum() < 2:
            break
        try:
            refit = fit_rigid_2d(src[inl], dst[inl])
        except SolverError:
            break
        r2m = _residual_sq(refit, src, dst)
        new = r2m <= thr2
        model = refit
        if np.array_equal(new, inl):
            break
        inl = new
    r2m = _residual_sq(model, src, dst)
    inl = r2m <= thr2
    rms = float(np.sqrt(r2m[inl].mean())) if inl.any() else np.inf
    return model, inl, rms, float(np.minimum(r2m, thr2).sum()), n_hyp


def _uncentre(model: Rigid2D, mu_s, mu_d) -> Rigid2D:
    """The transform on raw points from the one fitted on centred points."""
    return Rigid2D(model.yaw, mu_d + model.translation - model.rotation @ mu_s)


def ransac_rigid_2d(src: np.ndarray, dst: np.ndarray, threshold_m: float = 0.3,
                    iterations: int = 128, seed: int = 0, min_inliers: int = 10,
                    min_pair_distance_m: float = 0.5) -> RansacResult:
    """Robust 2D rigid fit ``dst ~ R src + t`` of (K,2) point pairs (supp. 7.2: "RANSAC [16]").

    ``iterations`` minimal samples of two pairs (seeded: the same seed gives the same result)
    each give a hypothesis (yaw from the two difference vectors, translation from the
    midpoints); samples closer than ``min_pair_distance_m`` in ``src``, or whose two lengths
    differ by more than 2 ``threshold_m``, are skipped. All hypotheses are scored at once; the one
    with most inliers (``|residual| <= threshold_m``; ties: lowest truncated cost) is refit by
    least squares on its inliers until the inlier set is stable. Raises :class:`SolverError` if
    the best has fewer than ``min_inliers`` inliers.
    """
    src, dst = _as_xy(src, "src"), _as_xy(dst, "dst")
    if src.shape != dst.shape:
        raise ValueError(f"src and dst must have the same shape, got {src.shape} and {dst.shape}")
    if not (np.isfinite(src).all() and np.isfinite(dst).all()):
        raise ValueError("src and dst must be finite (drop failed localizations first)")
    if not threshold_m > 0 or iterations < 1:
        raise ValueError(f"threshold_m must be > 0 and iterations >= 1, got {threshold_m}, {iterations}")
    K = len(src)
    if K < max(2, min_inliers):
        raise SolverError(f"RANSAC needs at least {max(2, min_inliers)} point pairs, got {K}")
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    pi, pj = _sample_pairs(K, iterations, seed)
    model, inl, rms, cost, n_hyp = _ransac(src - mu_s, dst - mu_d, pi, pj, threshold_m,
                                           min_pair_distance_m)
    if model is None or inl.sum() < min_inliers:
        raise SolverError(f"RANSAC found {int(inl.sum())} inliers within {threshold_m} m "
                          f"({n_hyp} of {iterations} samples made a hypothesis); "
                          f"at least {min_inliers} are needed")
    model = _uncentre(model, mu_s, mu_d)
    return RansacResult(model.yaw, model.translation, inl, rms, cost, n_hyp)

