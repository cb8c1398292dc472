"""X^WZ and the camera-IMU time offset of Step 2 (supp. 7.2): the paper's grid search.

:func:`register_imu_to_world` runs one RANSAC XY fit (:mod:`hops_graph.reference.ransac_xy`) per
candidate ``camera_time_offset`` (``t_body = t_camera + offset``) on the same frames and the same
2-point samples, and ranks the offsets by inlier count, then inlier RMS (or by the MSAC cost).

Its steps: :func:`_checked_inputs`, :func:`_frames_used` (the shared frames), :func:`_fit_offsets`
(the shared samples, one fit per offset), :func:`_choose_offset` (the ranking) and :func:`_z_offset`.
"""
from __future__ import annotations

import logging
import time
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..core.geometry import yaw_of
from ..errors import SolverError
from .ransac_xy import Rigid2D, _as_xy, _ransac, _residual_sq, _sample_pairs, _uncentre

log = logging.getLogger(__name__)

Score = Literal["count_then_rms", "msac"]
ZMode = Literal["zero", "median"]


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


def _frames_used(t_body, t_cam, ok, offsets, window_s, min_inliers) -> np.ndarray:
    """The camera frames (M,) bool of the fit: ``ok``, on the body clock for every candidate
    offset, within the first ``window_s`` s of the first such frame; raises :class:`SolverError`
    when fewer than ``max(2, min_inliers)`` remain."""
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
    return used


def _z_offset(z_mode, head_z_imu, cam_z_world, tq_inl, t_body, cam_inl) -> float:
    """z of X^WZ, m: with ``z_mode="median"`` and both heights given, the median over the inliers
    (camera frames ``cam_inl`` at body times ``tq_inl``) of scene z - interpolated IMU z; else 0."""
    if z_mode == "median" and head_z_imu is not None and cam_z_world is not None:
        hz = np.interp(tq_inl, t_body, np.asarray(head_z_imu, np.float64))
        return float(np.median(np.asarray(cam_z_world, np.float64)[cam_inl] - hz))
    return 0.0


def _checked_inputs(t_body, head_xy_imu, t_cam, cam_xy_world, cam_ok, offsets_s) -> tuple:
    """The arrays of :func:`register_imu_to_world` as float64 (``cam_ok`` bool, ``offsets_s`` at
    least 1-d), checked (``ValueError``): ``(t_body, head_xy, t_cam, cam_xy, ok, offsets)``."""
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
    return t_body, head_xy, t_cam, cam_xy, ok, offsets


def _fit_offsets(offsets, tc, t_body, head_xy, dst, iterations, seed, threshold_m, min_pair_distance_m,
                 T_fixed) -> list:
    """:func:`_fit_at_offset` for every candidate offset, on the same camera frames (times ``tc``,
    XY ``dst``) and the same 2-point samples, on one BLAS thread."""
    mu_d = dst.mean(axis=0)
    dst_c = dst - mu_d
    pi, pj = _sample_pairs(len(tc), iterations, seed)
    with _single_threaded_blas():
        return [_fit_at_offset(off, tc, t_body, head_xy, dst, dst_c, mu_d, pi, pj, threshold_m,
                               min_pair_distance_m, T_fixed) for off in offsets]


def _choose_offset(fits, offsets, score, min_inliers, n_used, threshold_m) -> tuple:
    """The best offset by ``score`` and the score table: ``(best, counts, rms_m, cost_m2)``, one
    entry per offset; raises :class:`SolverError` when the best has no fit or too few inliers."""
    counts = np.array([int(f[1].sum()) for f in fits])
    rmss = np.array([f[2] for f in fits])
    costs = np.array([f[3] for f in fits])
    best = _rank(counts, rmss, costs, score)
    if fits[best][0] is None or counts[best] < min_inliers:
        raise SolverError(
            f"no candidate time offset in [{offsets.min():.3f}, {offsets.max():.3f}] s aligns the "
            f"IMU head to at least {min_inliers} of {n_used} camera localizations within "
            f"{threshold_m} m in XY (best: {int(counts[best])} at {offsets[best]:.3f} s)")
    return best, counts, rmss, costs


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
    to the camera XY by :func:`~hops_graph.reference.ransac_xy.ransac_rigid_2d`; every offset
    uses the same frames (those whose ``t_cam + offset`` lies on the body clock for *all*
    candidates, so that counts compare) and the same 2-point samples. Offsets are ranked by
    ``score`` (see :class:`~hops_graph.reference.registration_config.RegistrationConfig`).
    ``window_s`` keeps the frames within the first ``window_s`` s of the first usable one.
    ``z_mode="median"`` with ``head_z_imu`` (N,) and ``cam_z_world`` (M,) sets the z offset to the
    median over the inliers of (scene z - interpolated IMU z); otherwise it is 0.
    ``T_world_imu_fixed``: X^WZ is known; only the offset is searched and the inliers scored.

    Cost: one (H,6)x(6,K) product per offset; a few hundred offsets over a few thousand
    localizations take well under a second.
    """
    t0 = time.perf_counter()
    t_body, head_xy, t_cam, cam_xy, ok, offsets = _checked_inputs(t_body, head_xy_imu, t_cam,
                                                                  cam_xy_world, cam_ok, offsets_s)
    used = _frames_used(t_body, t_cam, ok & np.isfinite(cam_xy).all(axis=1), offsets, window_s,
                        min_inliers)
    n_used = int(used.sum())
    idx = np.flatnonzero(used)
    tc = t_cam[idx]
    T_fixed = None if T_world_imu_fixed is None else np.asarray(T_world_imu_fixed, np.float64)
    fits = _fit_offsets(offsets, tc, t_body, head_xy, cam_xy[idx], iterations, seed, threshold_m,
                        min_pair_distance_m, T_fixed)
    best, counts, rmss, costs = _choose_offset(fits, offsets, score, min_inliers, n_used, threshold_m)
    model, inl = fits[best][0], fits[best][1]
    off = float(offsets[best])
    if T_fixed is not None:
        z = float(T_fixed[2, 3])
    else:
        z = _z_offset(z_mode, head_z_imu, cam_z_world, tc[inl] + off, t_body, idx[inl])
    T_world_imu = T_fixed.copy() if T_fixed is not None else model.as_pose(z)
    inliers = np.zeros(len(t_cam), bool)
    inliers[idx[inl]] = True
    dt = time.perf_counter() - t0
    log.info("XY registration: offset %.4f s (grid of %d), %d/%d inliers within %.2f m, "
             "rms %.4f m, yaw %.3f deg, t (%.3f, %.3f, %.3f) m, %.3f s",
             off, len(offsets), counts[best], n_used, threshold_m, rmss[best], np.degrees(model.yaw),
             T_world_imu[0, 3], T_world_imu[1, 3], T_world_imu[2, 3], dt)
    return Registration(T_world_imu, model.yaw, T_world_imu[:2, 3].copy(), z, off, used, inliers,
                        float(rmss[best]), offsets, counts, rmss, costs, dt)


def body_frame_step(t_body: np.ndarray) -> float:
    """The body clock's median frame step, s: the default time-offset grid step."""
    if len(t_body) < 2:
        raise SolverError("body.npz holds a single frame: the time-offset grid needs a body frame "
                          "step (set offset_step_s)")
    return float(np.median(np.diff(t_body)))

