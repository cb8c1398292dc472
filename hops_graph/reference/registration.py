"""Step 2 of the HOPS pipeline (supp. 7.2): register the IMU frame Z to the scene W, and calibrate
the head camera against the head joint.

Notation (the paper's, frames spelled out):

- ``X^WZ = T_world_imu`` maps the IMU motion-capture frame Z into the scene W. Both frames are
  gravity-aligned, so X^WZ is a yaw about z plus a translation. The paper aligns in XY only; the
  z translation is 0 by default (``z_mode="zero"``), or the median height difference
  (``z_mode="median"``, see :class:`RegistrationConfig`).
- ``X^IC = T_head_camera`` maps camera coordinates into the head joint's frame, so that the head
  camera predicted by the IMU is ``H^W_t = X^WZ H^Z_t X^IC`` (supp. 7.1, Step 2).
- Clocks: ``t_body = t_camera + camera_time_offset``.

The blocks, each a pure function over arrays:

1. :func:`fit_rigid_2d` -- weighted least-squares 2D rotation + translation (Kabsch without
   scale, proper rotations only; closed form in 2D).
2. :func:`ransac_rigid_2d` -- RANSAC over minimal 2-point samples, all hypotheses scored at once
   (one small matrix product), then refit on the inliers until the inlier set is stable.
3. :func:`register_imu_to_world` -- the paper's grid search over the camera-IMU time offset: one
   RANSAC per candidate offset, the offsets ranked by inlier count, then inlier RMS.
4. :func:`chordal_mean_rotation` -- the chordal L2 mean of rotations (Hartley et al., "Rotation
   averaging", the paper's ref. [18]): the SVD projection of the mean matrix onto SO(3).
5. :func:`estimate_head_camera` -- X^IC from the K=5 frames where the registered IMU head and the
   camera agree best in position: ``X_k = (X^WZ H^Z_k)^-1 C~_k``, rotations averaged with the
   chordal mean, translations with the arithmetic mean.
6. :func:`sync_time_offset_and_lever_arm` -- optional (not in the paper), see below.
7. :func:`register` -- the step on a :class:`~hops_graph.core.capture.Capture`: calibration from
   ``calib.json`` where given, the rest estimated, in the order below.

The order problem. X^IC is needed to turn camera positions into head positions for the XY
alignment, and X^WZ is needed to estimate X^IC. :func:`register` resolves it as the paper would:

A. align the camera XY positions directly to the IMU head XY positions (the camera sits a few cm
   from the head joint; that lever arm rotates with the head, so over a curved walk it averages
   out of the fit and only widens the residuals, which the RANSAC threshold must allow for);
B. estimate X^IC with that X^WZ and time offset;
C. (``refine=True``) map the camera poses to head poses with X^IC (``C~_t (X^IC)^-1``) and run
   the XY registration once more, on a local offset grid around the offset of A;
D. re-estimate X^IC with the refined X^WZ.
When ``calib.json`` gives X^IC, step A already aligns head positions and B-D are skipped.

A weakness of that order, measured in the tests: people look where they walk, so a camera ahead
of the head joint looks like the head a little later, and step A's offset comes out late by
about lever / speed (5-9 body frames for a 9 cm lever at 0.8 m/s). X^IC estimated at that offset
absorbs the error (the K=5 closest frames also favour frames whose noise shortens the lever), and
step C stays there. ``sync_lever_arm=True`` (not in the paper) adds, after A, a joint least
squares for the offset and the lever arm (:func:`sync_time_offset_and_lever_arm`); the preset
``PRESETS["accurate"]`` turns it on with X^IC averaged over every inlier frame. The defaults
(``PRESETS["paper"]``) keep the paper's rules so that the reference stays the paper's.
"""
from __future__ import annotations

import logging
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..core.capture import CONFIDENCE_GATE, Calibration, Capture
from ..errors import ConfigError, SolverError
from ..core.geometry import invert_pose, make_pose, rot_z, yaw_of

log = logging.getLogger(__name__)

Score = Literal["count_then_rms", "msac"]
ZMode = Literal["zero", "median"]


# ----------------------------------------------------------------------------- config
@dataclass(frozen=True)
class RegistrationConfig:
    """Settings of Step 2 (supp. 7.2). Units in every name; the defaults and why are below.

    ``gate``: camera localizations with confidence >= gate (and a pose) are used, [0, 1]. 0.5 is
    the paper's gate.

    ``threshold_m``: RANSAC inlier radius in XY, m. 0.3 m: the residuals of step A hold the
    camera-head lever arm (about 0.1 m), the localization noise (a few cm) and the IMU drift
    within the fitted window; wrong localizations are metres off, so 0.3 m still separates them.

    ``iterations``: number of 2-point hypotheses per offset (the same samples for every offset,
    so that offsets are compared on equal terms). 128 finds an all-inlier pair with probability
    above 1 - 1e-15 at 50 % outliers, and above 0.99999 at 70 %.

    ``min_inliers``: fewest inliers a registration may rest on (and fewest gated localizations
    the step accepts).

    ``min_pair_distance_m``: a 2-point sample whose IMU points are closer than this is not a
    hypothesis (its yaw would be noise), m.

    ``offset_range_s``: (lowest, highest) candidate ``camera_time_offset``, s, with
    ``t_body = t_camera + offset``. ``offset_step_s``: grid step, s; None means one body frame
    (the median step of ``body.t``). The full grid is searched, no coarse-to-fine: measured
    0.2 s for 121 offsets x 1800 localizations and 0.6 s for 301 x 3000 (one core).

    ``window_s``: fit only the camera frames within the first ``window_s`` seconds (camera
    clock, from the first usable localization); None fits the whole recording, as the paper does.
    Default 60 s, because the IMU drifts (0.5-2 m over 5 minutes): over a long recording no single
    rigid X^WZ fits, RANSAC then keeps whichever stretch of the walk fits one transform, and the
    drift blurs the time-offset score. Near the start, where the drift has had least time to
    grow, X^WZ and the offset are sharp; Step 4 (bending) then corrects the drift that follows,
    whereas nothing downstream corrects a wrong time offset. Measured on 5-minute synthetic walks
    with 2 m of drift (6 seeds, threshold 0.3 m): time-offset error at most 1.5 body frames with
    the window against up to 13 globally; head XY error over the first minute 6 cm against
    37 cm. The price: before any bending, the error over the whole recording is larger with the
    window (RMS 0.96 m against 0.79 m), as a global fit spreads the drift both ways. With 0.5 m
    of drift both find the offset and the window still fits the first minute to 1.5 cm against
    17 cm. ``tests/test_registration.py::test_window_beats_global_fit_under_drift`` checks one.

    ``score``: how offsets are ranked. ``"count_then_rms"`` (the paper's RANSAC score with the
    RMS as tie-break): most inliers, then lowest inlier RMS. ``"msac"``: lowest truncated
    quadratic cost sum(min(r^2, threshold^2)), which weighs both at once and does not let one
    borderline point flip the choice.

    ``z_mode``: z translation of X^WZ. ``"zero"`` (the paper: XY alignment only; the estimated
    X^IC then absorbs any constant floor-height difference between Z and W). ``"median"``: the
    median over the inliers of (scene height - IMU height) of the head; it is only applied where
    the scene side is a head position (X^IC known, or the refinement C), because camera heights
    hold the camera's own height above the head joint. With X^IC estimated, a floor-height
    difference cannot be told apart from X^IC's z, so ``"median"`` mainly matters when
    ``calib.json`` gives X^IC.

    ``k``: number of closest frames whose per-frame X^IC are averaged (the paper's K=5); None
    averages over every inlier frame. Selecting the K frames where camera and head are *closest*
    favours frames whose noise pulls the camera towards the head, so with K=5 the estimated
    lever arm is shortened by about two to three times the localization noise (measured in the
    tests); None removes that bias at the cost of mixing in drift.

    ``refine``: run steps C and D (see the module docstring). ``refine_span_s``: half width of
    the offset grid searched again in step C, s. ``seed``: RANSAC samples.

    ``sync_lever_arm`` (not in the paper, off by default so that the reference stays the
    paper's): after step A, refine the time offset jointly with the camera lever arm
    (:func:`sync_time_offset_and_lever_arm`) and refit X^WZ at that offset; steps B-D then keep
    the offset. Without it, a camera ahead of the head joint biases the offset by about
    lever / walking speed (measured: 0.08 s with a 9 cm lever at 0.8 m/s; with it, under one
    body frame).
    """

    gate: float = CONFIDENCE_GATE
    threshold_m: float = 0.3
    iterations: int = 128
    min_inliers: int = 10
    min_pair_distance_m: float = 0.5
    offset_range_s: tuple[float, float] = (-1.0, 1.0)
    offset_step_s: float | None = None
    window_s: float | None = 60.0
    score: Score = "count_then_rms"
    z_mode: ZMode = "zero"
    k: int | None = 5
    refine: bool = True
    refine_span_s: float = 0.1
    sync_lever_arm: bool = False
    seed: int = 0

    def __post_init__(self):
        def bad(name, rule):
            raise ConfigError(f"registration config '{name}' = {getattr(self, name)!r}: {rule}")

        if not 0.0 <= self.gate <= 1.0:
            bad("gate", "must lie in [0, 1]")
        if not self.threshold_m > 0:
            bad("threshold_m", "must be > 0 m")
        if self.iterations < 1:
            bad("iterations", "must be >= 1")
        if self.min_inliers < 2:
            bad("min_inliers", "must be >= 2 (two points fix a 2D rigid transform)")
        if self.min_pair_distance_m < 0:
            bad("min_pair_distance_m", "must be >= 0 m")
        lo, hi = self.offset_range_s
        if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
            bad("offset_range_s", "must be (lowest, highest) finite seconds with lowest <= highest")
        if self.offset_step_s is not None and not self.offset_step_s > 0:
            bad("offset_step_s", "must be > 0 s, or None for one body frame")
        if self.window_s is not None and not self.window_s > 0:
            bad("window_s", "must be > 0 s, or None for the whole recording")
        if self.score not in ("count_then_rms", "msac"):
            bad("score", "must be 'count_then_rms' or 'msac'")
        if self.z_mode not in ("zero", "median"):
            bad("z_mode", "must be 'zero' or 'median'")
        if self.k is not None and self.k < 1:
            bad("k", "must be >= 1, or None for every inlier frame")
        if self.refine_span_s < 0:
            bad("refine_span_s", "must be >= 0 s")


#: Named settings. ``"paper"``: the defaults, supp. 7.2 as written (K=5 closest frames, offset
#: from positions alone) plus the 60 s window. ``"accurate"``: the lever-arm time sync and X^IC
#: averaged over every inlier frame; on the synthetic captures of the tests it brings the time
#: offset from 5-9 body frames off to under one, and X^IC from about 10 cm off to under 3 mm.
PRESETS: dict[str, RegistrationConfig] = {
    "paper": RegistrationConfig(),
    "accurate": RegistrationConfig(sync_lever_arm=True, k=None),
}


# ----------------------------------------------------------------------------- 2D rigid fit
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


# ----------------------------------------------------------------------------- offset search
@dataclass(frozen=True)
class Registration:
    """Outcome of :func:`register_imu_to_world` (X^WZ and the camera-IMU time offset).

    ``T_world_imu`` (4,4) = yaw about z + (x, y, ``z_offset_m``); ``time_offset_s`` the chosen
    ``camera_time_offset`` (``t_body = t_camera + offset``). Over the M camera frames: ``used``
    the frames that entered the fit (gated, inside the body clock for every candidate offset,
    inside the window), ``inliers`` those within the threshold at the chosen offset; ``rms_m``
    their RMS XY residual. The score table, one entry per candidate offset: ``offsets_s``,
    ``offset_inliers``, ``offset_rms_m``, ``offset_cost_m2`` (truncated quadratic cost).
    """

    T_world_imu: np.ndarray
    yaw: float
    translation_xy: np.ndarray
    z_offset_m: float
    time_offset_s: float
    used: np.ndarray
    inliers: np.ndarray
    rms_m: float
    offsets_s: np.ndarray
    offset_inliers: np.ndarray
    offset_rms_m: np.ndarray
    offset_cost_m2: np.ndarray
    runtime_s: float = 0.0

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())

    @property
    def best_index(self) -> int:
        return int(np.argmin(np.abs(self.offsets_s - self.time_offset_s)))


def offset_grid(range_s: tuple[float, float], step_s: float) -> np.ndarray:
    """Candidate offsets from ``range_s[0]`` to ``range_s[1]`` (both included when on the grid),
    in steps of ``step_s``, anchored at 0 when the range holds 0 (so 0 is always a candidate)."""
    lo, hi = float(range_s[0]), float(range_s[1])
    if not step_s > 0:
        raise ValueError(f"offset step must be > 0 s, got {step_s}")
    anchor = 0.0 if lo <= 0.0 <= hi else lo
    k0 = int(np.ceil((lo - anchor) / step_s - 1e-9))
    k1 = int(np.floor((hi - anchor) / step_s + 1e-9))
    return anchor + step_s * np.arange(k0, k1 + 1)


def _rank(count, rms, cost, score: str) -> int:
    if score == "msac":
        return int(np.lexsort((-count, cost))[0])
    return int(np.lexsort((cost, rms, -count))[0])


@contextmanager
def _single_threaded_blas():
    """Run the small (H,8)x(8,K) products on one BLAS thread: threading them costs more than it
    gains, and several times more on a loaded machine (measured: 0.24 s against 1.6-2.2 s)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl comes with scikit-learn
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def _fit_at_offset(off, tc, t_body, head_xy, dst, dst_c, mu_d, pi, pj, threshold_m,
                   min_pair_distance_m, T_fixed):
    """One candidate offset: interpolate the IMU head XY at ``tc + off`` and fit (or, with
    ``T_fixed``, only score) the XY alignment. Returns (Rigid2D or None, inliers, rms, cost)."""
    thr2 = threshold_m * threshold_m
    tq = tc + off
    src = np.column_stack([np.interp(tq, t_body, head_xy[:, 0]), np.interp(tq, t_body, head_xy[:, 1])])
    if T_fixed is not None:
        model = Rigid2D(float(yaw_of(T_fixed[:3, :3])), T_fixed[:2, 3].copy())
        r2 = _residual_sq(model, src, dst)
        inl = r2 <= thr2
        rms = float(np.sqrt(r2[inl].mean())) if inl.any() else np.inf
        return model, inl, rms, float(np.minimum(r2, thr2).sum())
    mu_s = src.mean(axis=0)
    model, inl, rms, cost, _ = _ransac(src - mu_s, dst_c, pi, pj, threshold_m, min_pair_distance_m)
    return (None if model is None else _uncentre(model, mu_s, mu_d)), inl, rms, cost


def register_imu_to_world(t_body: np.ndarray, head_xy_imu: np.ndarray, t_cam: np.ndarray,
                          cam_xy_world: np.ndarray, cam_ok: np.ndarray, offsets_s: np.ndarray, *,
                          threshold_m: float = 0.3, iterations: int = 128, seed: int = 0,
                          min_inliers: int = 10, min_pair_distance_m: float = 0.5,
                          window_s: float | None = None, score: Score = "count_then_rms",
                          head_z_imu: np.ndarray | None = None, cam_z_world: np.ndarray | None = None,
                          z_mode: ZMode = "zero",
                          T_world_imu_fixed: np.ndarray | None = None) -> Registration:
    """X^WZ by RANSAC on XY positions with a grid search over the time offset (supp. 7.2).

    ``t_body`` (N,) s and ``head_xy_imu`` (N,2) m: the IMU head in frame Z on the body clock;
    ``t_cam`` (M,) s and ``cam_xy_world`` (M,2) m: the camera (or head) positions in W on the
    camera clock; ``cam_ok`` (M,) bool the localizations to use (the confidence gate);
    ``offsets_s`` the candidate ``camera_time_offset`` values.

    For each offset the IMU head XY is interpolated linearly at ``t_cam + offset`` and aligned
    to the camera XY by :func:`ransac_rigid_2d`; every offset uses the same frames (those whose
    ``t_cam + offset`` lies on the body clock for *all* candidates, so that counts compare) and
    the same 2-point samples. Offsets are ranked by ``score`` (see :class:`RegistrationConfig`).
    ``window_s`` keeps the frames within the first ``window_s`` s of the first usable one.
    ``z_mode="median"`` with ``head_z_imu`` (N,) and ``cam_z_world`` (M,) sets the z offset to the
    median over the inliers of (scene z - interpolated IMU z); otherwise it is 0.
    ``T_world_imu_fixed``: X^WZ is known; only the offset is searched and the inliers scored.

    Cost: one (H,6)x(6,K) product per offset; a few hundred offsets over a few thousand
    localizations take well under a second.
    """
    t0 = time.perf_counter()
    t_body = np.asarray(t_body, np.float64)
    t_cam = np.asarray(t_cam, np.float64)
    head_xy = _as_xy(head_xy_imu, "head_xy_imu")
    cam_xy = _as_xy(cam_xy_world, "cam_xy_world")
    ok = np.asarray(cam_ok, bool)
    offsets = np.atleast_1d(np.asarray(offsets_s, np.float64))
    if head_xy.shape[0] != t_body.shape[0] or cam_xy.shape[0] != t_cam.shape[0] or ok.shape != t_cam.shape:
        raise ValueError("t_body/head_xy_imu and t_cam/cam_xy_world/cam_ok must agree in length")
    if offsets.size == 0:
        raise ValueError("offsets_s must hold at least one candidate offset")
    ok = ok & np.isfinite(cam_xy).all(axis=1)
    # frames on the body clock for every candidate offset
    inside = (t_cam + offsets.min() >= t_body[0]) & (t_cam + offsets.max() <= t_body[-1])
    used = ok & inside
    if window_s is not None and used.any():
        used &= t_cam <= t_cam[used][0] + window_s
    n_used = int(used.sum())
    need = max(2, min_inliers)
    if n_used < need:
        raise SolverError(
            f"only {n_used} gated camera localizations fall on the body clock "
            f"[{t_body[0]:.3f}, {t_body[-1]:.3f}] s for every candidate offset "
            f"[{offsets.min():.3f}, {offsets.max():.3f}] s"
            + (f" within the first {window_s} s" if window_s is not None else "")
            + f" (of {int(ok.sum())} gated); registration needs at least {need}")
    idx = np.flatnonzero(used)
    tc = t_cam[idx]
    dst = cam_xy[idx]
    mu_d = dst.mean(axis=0)
    dst_c = dst - mu_d
    pi, pj = _sample_pairs(n_used, iterations, seed)

    T_fixed = None if T_world_imu_fixed is None else np.asarray(T_world_imu_fixed, np.float64)
    with _single_threaded_blas():
        fits = [_fit_at_offset(off, tc, t_body, head_xy, dst, dst_c, mu_d, pi, pj, threshold_m,
                               min_pair_distance_m, T_fixed) for off in offsets]
    n_off = len(offsets)
    counts = np.array([int(f[1].sum()) for f in fits])
    rmss = np.array([f[2] for f in fits])
    costs = np.array([f[3] for f in fits])
    best = _rank(counts, rmss, costs, score)
    model, inl = fits[best][0], fits[best][1]
    if model is None or counts[best] < min_inliers:
        raise SolverError(
            f"no candidate time offset in [{offsets.min():.3f}, {offsets.max():.3f}] s aligns the "
            f"IMU head to at least {min_inliers} of {n_used} camera localizations within "
            f"{threshold_m} m in XY (best: {int(counts[best])} at {offsets[best]:.3f} s)")
    off = float(offsets[best])
    z = 0.0
    if T_fixed is not None:
        z = float(T_fixed[2, 3])
    elif z_mode == "median" and head_z_imu is not None and cam_z_world is not None:
        hz = np.interp(tc[inl] + off, t_body, np.asarray(head_z_imu, np.float64))
        z = float(np.median(np.asarray(cam_z_world, np.float64)[idx][inl] - hz))
    T_world_imu = T_fixed.copy() if T_fixed is not None else model.as_pose(z)
    inliers = np.zeros(len(t_cam), bool)
    inliers[idx[inl]] = True
    dt = time.perf_counter() - t0
    log.info("XY registration: offset %.4f s (grid of %d), %d/%d inliers within %.2f m, "
             "rms %.4f m, yaw %.3f deg, t (%.3f, %.3f, %.3f) m, %.3f s",
             off, n_off, counts[best], n_used, threshold_m, rmss[best], np.degrees(model.yaw),
             T_world_imu[0, 3], T_world_imu[1, 3], T_world_imu[2, 3], dt)
    return Registration(T_world_imu, model.yaw, T_world_imu[:2, 3].copy(), z, off, used, inliers,
                        float(rmss[best]), offsets, counts, rmss, costs, dt)


# ----------------------------------------------------------------------------- X^IC
def chordal_mean_rotation(Rs: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Chordal L2 mean of rotations (K,3,3): ``argmin_R sum_k w_k ||R - R_k||_F^2`` over SO(3).

    The minimizer is the projection of the weighted mean matrix M onto SO(3):
    ``M = U S V^T``, ``R = U diag(1, 1, det(U V^T)) V^T`` (Hartley et al., the paper's ref. [18]).
    """
    Rs = np.asarray(Rs, np.float64)
    if Rs.ndim != 3 or Rs.shape[1:] != (3, 3) or len(Rs) == 0:
        raise ValueError(f"Rs must have shape (K,3,3) with K >= 1, got {Rs.shape}")
    if weights is None:
        M = Rs.mean(axis=0)
    else:
        w = np.asarray(weights, np.float64)
        if w.shape != (len(Rs),) or (w < 0).any() or not w.sum() > 0:
            raise ValueError("weights must be (K,), >= 0, with a positive sum")
        M = np.einsum("k,kij->ij", w, Rs) / w.sum()
    U, _, Vt = np.linalg.svd(M)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt)) or 1.0])
    return U @ D @ Vt


def select_closest_frames(T_world_head: np.ndarray, T_world_camera: np.ndarray, ok: np.ndarray,
                          k: int | None = 5) -> np.ndarray:
    """Indices of the ``k`` frames (among ``ok``) whose camera translation lies closest (3D, m) to
    the registered IMU head translation, closest first (supp. 7.2); ``k=None``: every ok frame."""
    Th = np.asarray(T_world_head, np.float64)
    Tc = np.asarray(T_world_camera, np.float64)
    okm = (np.asarray(ok, bool) & np.isfinite(Th).all(axis=(1, 2)) & np.isfinite(Tc).all(axis=(1, 2)))
    cand = np.flatnonzero(okm)
    if len(cand) == 0:
        raise SolverError("X^IC (T_head_camera) needs at least one frame with both a camera "
                          "localization and a registered IMU head pose; none is usable")
    d = np.linalg.norm(Tc[cand, :3, 3] - Th[cand, :3, 3], axis=1)
    order = cand[np.argsort(d, kind="stable")]
    return order if k is None else order[:k]


def estimate_head_camera(T_world_head: np.ndarray, T_world_camera: np.ndarray, ok: np.ndarray,
                         k: int | None = 5) -> np.ndarray:
    """X^IC = T_head_camera (4,4) from per-frame estimates (supp. 7.2).

    ``T_world_head`` (M,4,4): the registered IMU head ``X^WZ H^Z_t`` at the camera times;
    ``T_world_camera`` (M,4,4): the localizations ``C~_t``; ``ok`` (M,) the frames to consider.
    Per frame ``X_t = (T_world_head_t)^-1 T_world_camera_t``; the ``k`` frames where the two
    translations are closest are kept (``k=None``: all), their rotations averaged with
    :func:`chordal_mean_rotation` and their translations with the arithmetic mean.
    """
    sel = select_closest_frames(T_world_head, T_world_camera, ok, k)
    return _mean_head_camera(np.asarray(T_world_head, np.float64)[sel],
                             np.asarray(T_world_camera, np.float64)[sel])


def _mean_head_camera(T_world_head: np.ndarray, T_world_camera: np.ndarray) -> np.ndarray:
    """Chordal-mean rotation and mean translation of ``(T_world_head_k)^-1 T_world_camera_k``."""
    X = invert_pose(T_world_head) @ T_world_camera
    return make_pose(chordal_mean_rotation(X[:, :3, :3]), X[:, :3, 3].mean(axis=0))


def interpolate_poses(t_query: np.ndarray, t: np.ndarray, p: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Poses (Q,4,4) at ``t_query`` from samples (t (N,), positions (N,3), rotations (N,3,3)):
    positions linearly, rotations by slerp; NaN outside ``[t[0], t[-1]]``."""
    from ..core.geometry import interpolate_poses as _interp

    return _interp(np.asarray(t, np.float64), make_pose(R, p), t_query, outside="nan")


# ----------------------------------------------------------------------------- lever-arm sync
@dataclass(frozen=True)
class LeverArmSync:
    """Outcome of :func:`sync_time_offset_and_lever_arm`.

    ``time_offset_s`` the refined ``camera_time_offset``; ``p_head_camera`` (3,) m the camera
    origin in the head frame (X^IC's translation) fitted with it; ``offset_std_s`` the offset's
    standard error from the least squares (large when speed and heading hardly vary, the case
    where the two cannot be told apart); ``n_frames`` frames used; ``iterations`` run.
    """

    time_offset_s: float
    p_head_camera: np.ndarray
    offset_std_s: float
    n_frames: int
    iterations: int


def sync_time_offset_and_lever_arm(t_body: np.ndarray, T_imu_head: np.ndarray,
                                   T_world_imu: np.ndarray, t_cam: np.ndarray,
                                   p_world_camera: np.ndarray, ok: np.ndarray, offset_s: float, *,
                                   max_iterations: int = 8, tol_s: float = 1e-4,
                                   max_step_s: float = 0.5) -> LeverArmSync:
    """Refine the time offset jointly with the camera lever arm (an addition; not in the paper).

    Why: aligning camera positions to head positions (step A) confounds the lever arm with the
    time offset. The camera sits ahead of the head joint and people mostly look where they walk,
    so a forward lever arm l looks like the head ``|l| / speed`` seconds later (0.1 m at 0.8 m/s:
    about 0.1 s, six body frames). X^IC estimated at that offset then absorbs the error, and the
    refinement (step C) stays there. Both are told apart by the speed changing (a time shift
    scales with speed, a lever arm does not) and by the head turning away from the direction of
    walking.

    Model, per frame k in ``ok``, in frame Z with X^WZ fixed: ``(X^WZ)^-1 c_k = p(t_k + d) +
    R(t_k + d) l``, linearized in the offset correction e as ``p + v e + R l`` (v the IMU head
    velocity), solved for (e, l) by linear least squares with one 3-sigma trim, and iterated at
    the updated offset until |e| < ``tol_s``. ``T_imu_head`` (N,4,4) the IMU head in Z on the body
    clock; ``p_world_camera`` (M,3) the camera positions in W.
    """
    t_body = np.asarray(t_body, np.float64)
    p = T_imu_head[:, :3, 3]
    vel = np.gradient(p, t_body, axis=0)
    q_all = (np.asarray(p_world_camera, np.float64) - T_world_imu[:3, 3]) @ T_world_imu[:3, :3]
    okm = np.asarray(ok, bool) & np.isfinite(q_all).all(axis=1)
    d = float(offset_s)
    lever, std, n, it = np.zeros(3), np.inf, 0, 0
    for it in range(1, max_iterations + 1):
        tq = t_cam + d
        use = okm & (tq >= t_body[0]) & (tq <= t_body[-1])
        n = int(use.sum())
        if n < 4:
            raise SolverError(f"the lever-arm time sync needs at least 4 camera frames on the body "
                              f"clock at offset {d:.3f} s, got {n}")
        T_q = interpolate_poses(tq[use], t_body, p, T_imu_head[:, :3, :3])
        v = np.column_stack([np.interp(tq[use], t_body, vel[:, i]) for i in range(3)])
        A = np.concatenate([v[:, :, None], T_q[:, :3, :3]], axis=2).reshape(-1, 4)
        b = (q_all[use] - T_q[:, :3, 3]).reshape(-1)
        keep = np.ones(n, bool)
        for _ in range(2):
            rows = np.repeat(keep, 3)
            x, *_ = np.linalg.lstsq(A[rows], b[rows], rcond=None)
            r = np.linalg.norm((A @ x - b).reshape(-1, 3), axis=1)
            sigma = 1.4826 * np.median(r[keep])
            keep = r <= max(3.0 * sigma, 1e-9)
        rows = np.repeat(keep, 3)
        dof = max(rows.sum() - 4, 1)
        s2 = float(((A[rows] @ x - b[rows]) ** 2).sum() / dof)
        try:
            std = float(np.sqrt(s2 * np.linalg.inv(A[rows].T @ A[rows])[0, 0]))
        except np.linalg.LinAlgError:
            std = np.inf
        e = float(np.clip(x[0], -max_step_s, max_step_s))
        d += e
        lever = x[1:].copy()
        if abs(e) < tol_s:
            break
    log.info("lever-arm time sync: offset %.4f s (from %.4f s, +- %.4f s), lever arm (%.3f, %.3f, "
             "%.3f) m in the head frame, %d frames, %d iterations",
             d, offset_s, std, lever[0], lever[1], lever[2], n, it)
    return LeverArmSync(d, lever, std, n, it)


# ----------------------------------------------------------------------------- the step
_KEYS = ("T_world_imu", "T_head_camera", "camera_time_offset")


@dataclass(frozen=True)
class RegistrationResult:
    """Outcome of :func:`register`.

    ``T_world_imu`` (4,4) X^WZ, ``T_head_camera`` (4,4) X^IC, ``camera_time_offset_s`` with
    ``t_body = t_camera + offset``; ``estimated`` names which of the three were estimated (the
    others came from ``calib.json`` unchanged); ``gated`` (M,) the camera frames that passed the
    gate; ``xy`` the final XY registration (its score table and inliers; scored with the given
    X^WZ if ``calib.json`` holds one); ``coarse`` the step-A registration when a refinement
    followed; ``head_camera_frames`` the camera frame indices whose per-frame X^IC were averaged
    (None if X^IC was given); ``runtime_s`` wall time of the step; ``lever_arm_sync`` the last
    round of the lever-arm time sync (``sync_lever_arm=True`` only).
    """

    T_world_imu: np.ndarray
    T_head_camera: np.ndarray
    camera_time_offset_s: float
    estimated: tuple[str, ...]
    gated: np.ndarray
    xy: Registration
    coarse: Registration | None = None
    head_camera_frames: np.ndarray | None = None
    runtime_s: float = 0.0
    config: RegistrationConfig = field(default_factory=RegistrationConfig)
    lever_arm_sync: LeverArmSync | None = None

    def calibration(self) -> Calibration:
        """The three values as a :class:`~hops_graph.core.capture.Calibration` (for ``calib.json``)."""
        return Calibration(self.T_head_camera.copy(), self.T_world_imu.copy(),
                           float(self.camera_time_offset_s))


def imu_head_poses(capture: Capture) -> np.ndarray:
    """The IMU head joint's poses T_imu_head (N,4,4) in frame Z, by forward kinematics."""
    from ..core.kinematics import forward_kinematics

    b = capture.body
    x, R = forward_kinematics(b.parents, b.offsets, b.local_rotvec, b.root_translation)
    h = capture.role_index("head")
    return make_pose(R[:, h], x[:, h])


def register(capture: Capture, config: RegistrationConfig | None = None) -> RegistrationResult:
    """Step 2 (supp. 7.1-7.2) on a capture: X^WZ, X^IC and the camera-IMU time offset.

    Values that ``capture.calib`` holds are used as they are; the others are estimated in the
    order A-D of the module docstring. Raises :class:`SolverError` when too few camera
    localizations pass the confidence gate.
    """
    cfg = config or RegistrationConfig()
    t0 = time.perf_counter()
    cam, body, calib = capture.camera, capture.body, capture.calib
    gated = cam.gated(cfg.gate)
    n_gated = int(gated.sum())
    need = cfg.min_inliers
    if n_gated == 0:
        raise SolverError(f"no camera localization has confidence >= {cfg.gate:g} in camera.npz; "
                          f"registration needs at least {need}")
    if n_gated < need:
        raise SolverError(f"only {n_gated} camera localizations have confidence >= {cfg.gate:g} "
                          f"in camera.npz; registration needs at least {need}")

    T_imu_head = imu_head_poses(capture)
    p_head = T_imu_head[:, :3, 3]
    t_body = body.t
    given = {k: getattr(calib, k) for k in _KEYS}
    estimated = tuple(k for k in _KEYS if given[k] is None)
    if given["camera_time_offset"] is not None:
        offsets = np.array([float(given["camera_time_offset"])])
    else:
        step = cfg.offset_step_s if cfg.offset_step_s is not None else _body_step(t_body)
        offsets = offset_grid(cfg.offset_range_s, step)
    T_wc = cam.T_world_camera
    X_wz_given = given["T_world_imu"]

    def xy_stage(scene_positions, offs, with_z):
        return register_imu_to_world(
            t_body, p_head[:, :2], cam.t, scene_positions[:, :2], gated, offs,
            threshold_m=cfg.threshold_m, iterations=cfg.iterations, seed=cfg.seed,
            min_inliers=cfg.min_inliers, min_pair_distance_m=cfg.min_pair_distance_m,
            window_s=cfg.window_s, score=cfg.score, head_z_imu=p_head[:, 2] if with_z else None,
            cam_z_world=scene_positions[:, 2] if with_z else None, z_mode=cfg.z_mode,
            T_world_imu_fixed=X_wz_given)

    def head_camera_stage(reg):
        T_world_head = reg.T_world_imu @ interpolate_poses(cam.t + reg.time_offset_s, t_body,
                                                           p_head, T_imu_head[:, :3, :3])
        frames = select_closest_frames(T_world_head, T_wc, reg.inliers, cfg.k)
        return _mean_head_camera(T_world_head[frames], T_wc[frames]), frames

    X_ic = given["T_head_camera"]
    coarse = None
    frames = None
    sync = None
    if X_ic is not None:
        # A with head positions straight away: C~_t (X^IC)^-1 is the head pose seen by the camera
        reg = xy_stage(_head_from_camera(T_wc, X_ic), offsets, True)
    else:
        reg = xy_stage(T_wc[:, :3, 3], offsets, False)                       # A
        if cfg.sync_lever_arm and given["camera_time_offset"] is None:
            coarse = reg
            for _ in range(2):                       # sync at fixed X^WZ, then refit X^WZ
                sync = sync_time_offset_and_lever_arm(t_body, T_imu_head, reg.T_world_imu, cam.t,
                                                      T_wc[:, :3, 3], reg.inliers, reg.time_offset_s)
                T_wh = reg.T_world_imu @ interpolate_poses(cam.t + sync.time_offset_s, t_body, p_head,
                                                           T_imu_head[:, :3, :3])
                heads = T_wc[:, :3, 3] - np.einsum("mij,j->mi", T_wh[:, :3, :3], sync.p_head_camera)
                reg = xy_stage(heads, np.array([sync.time_offset_s]), True)
        X_ic, frames = head_camera_stage(reg)                                 # B
        if cfg.refine and (X_wz_given is None or given["camera_time_offset"] is None):
            coarse = reg if coarse is None else coarse
            if sync is not None:
                local = np.array([reg.time_offset_s])
            elif given["camera_time_offset"] is None:
                local = offsets[np.abs(offsets - reg.time_offset_s) <= cfg.refine_span_s + 1e-9]
            else:
                local = offsets
            reg = xy_stage(_head_from_camera(T_wc, X_ic), local, True)        # C
            X_ic, frames = head_camera_stage(reg)                             # D
    T_world_imu = np.asarray(X_wz_given, np.float64) if X_wz_given is not None else reg.T_world_imu
    offset = (float(given["camera_time_offset"]) if given["camera_time_offset"] is not None
              else reg.time_offset_s)
    if given["T_head_camera"] is not None:
        X_ic = np.asarray(given["T_head_camera"], np.float64)
    dt = time.perf_counter() - t0
    log.info("registration: estimated %s, from calib.json %s; offset %.4f s, %d/%d gated "
             "localizations are inliers (rms %.4f m), %.3f s",
             ", ".join(estimated) or "nothing", ", ".join(k for k in _KEYS if k not in estimated) or "nothing",
             offset, reg.n_inliers, n_gated, reg.rms_m, dt)
    return RegistrationResult(T_world_imu, X_ic, offset, estimated, gated, reg, coarse, frames, dt, cfg,
                              sync)


def _head_from_camera(T_world_camera: np.ndarray, T_head_camera: np.ndarray) -> np.ndarray:
    """Head joint positions (M,3) in W implied by the camera poses: translation of C~_t (X^IC)^-1."""
    return (T_world_camera @ invert_pose(T_head_camera))[:, :3, 3]


def _body_step(t_body: np.ndarray) -> float:
    if len(t_body) < 2:
        raise SolverError("body.npz holds a single frame: the time-offset grid needs a body frame "
                          "step (set offset_step_s)")
    return float(np.median(np.diff(t_body)))
