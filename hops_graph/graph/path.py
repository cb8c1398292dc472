"""The factor graph on a path alone: correct a drifting XY path with noisy positions.

The head-path part of :mod:`hops_graph.graph.batch`, for the drift-correction cases of the benchmark
(:mod:`hops_graph.bench.drift`), where a real head trajectory is given as XY points only: the
drifting path becomes Pose3 keyframes (heading along the smoothed path tangent: any frame
assignment reproduces the path, the IMU factors only hold its relative motion), consecutive
keyframes are tied by the IMU family (sigma growing with the step), three consecutive ones by the
curvature family, and each control point is a robust position prior (GTSAM's C++ ``GPSFactor``)
on its nearest keyframe, offset by the path's own motion to its frame. Solved as the graph is:
Huber, then Cauchy, by :func:`hops_graph.graph.lm.levenberg_marquardt`; the keyframe corrections are
interpolated back onto every point.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from factors import curvature as f_curvature
from factors import imu as f_imu
from factors import priors as f_priors
from factors.noise import diagonal, robust

from ..core.geometry import interpolate_poses, make_pose, nearest_index, rot_z
from .config import CurvatureConfig, ImuConfig
from .keys import ROOT, symbol
from .lm import LMConfig, levenberg_marquardt


@dataclass(frozen=True)
class PathGraphConfig:
    """``rate_hz``: sample rate of the points (Hz); ``keyframe_hz``; ``imu``, ``curvature``: as in
    the graph; ``pos_m``: sigma of a control point per axis (m); ``kernel_width`` (sigmas) of the
    Huber, then Cauchy, stages; ``heading_smooth_s``: the tangent heading is smoothed over this
    long (s)."""

    rate_hz: float = 60.0
    keyframe_hz: float = 10.0
    imu: ImuConfig = field(default_factory=ImuConfig)
    curvature: CurvatureConfig = field(default_factory=CurvatureConfig)
    pos_m: float = 0.05
    kernel_width: float = 2.0
    heading_smooth_s: float = 0.5
    lm: LMConfig = field(default_factory=lambda: LMConfig(max_iterations=50, relative_error_tol=1e-4))


def path_poses(points_xy: np.ndarray, rate_hz: float, smooth_s: float) -> np.ndarray:
    """Poses (N,4,4) on the XY path (z = 0), heading along the smoothed tangent."""
    p = np.asarray(points_xy, np.float64)
    v = np.gradient(p, axis=0)
    w = max(1, int(round(smooth_s * rate_hz)))
    kernel = np.ones(w) / w
    vs = np.column_stack([np.convolve(v[:, i], kernel, mode="same") for i in range(2)])
    psi = np.arctan2(vs[:, 1], vs[:, 0])
    return make_pose(rot_z(psi), np.column_stack([p, np.zeros(len(p))]))


def bend_path_graph(points_xy: np.ndarray, control_xy: np.ndarray, cfg: PathGraphConfig | None = None) -> np.ndarray:
    """The path (N,2) corrected towards the control points (N,2, NaN where none)."""
    import gtsam

    cfg = cfg or PathGraphConfig()
    p = np.asarray(points_xy, np.float64)
    ctrl = np.asarray(control_xy, np.float64)
    n = len(p)
    if n < 3 or not np.isfinite(ctrl).all(axis=1).any():
        return p.copy()
    T = path_poses(p, cfg.rate_hz, cfg.heading_smooth_s)
    t = np.arange(n) / cfg.rate_hz
    stride = max(1, int(round(cfg.rate_hz / cfg.keyframe_hz)))
    kf = np.union1d(np.arange(0, n, stride), [n - 1])
    kt = t[kf]
    rate_rot, rate_pos, floor_rot, floor_pos = cfg.imu.step_sigma_rates()
    keys = [symbol(ROOT, k) for k in range(len(kf))]
    base = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    for k, f in enumerate(kf):
        values.insert(keys[k], gtsam.Pose3(T[f]))
        if k:
            sig = f_imu.step_sigmas(kt[k] - kt[k - 1], rate_rot, rate_pos, floor_rot, floor_pos)
            base.add(f_imu.imu_between_factor(keys[k - 1], keys[k], T[kf[k - 1]], T[f], sig))
    # the plane: height, roll and pitch of the first keyframe (the path is 2D)
    base.add(f_priors.pose_prior(keys[0], T[kf[0]], [1e-3, 1e-3, 10.0, 100.0, 100.0, 1e-3]))
    if cfg.curvature.enabled and len(kf) >= 3:
        noise = diagonal([cfg.curvature.sigma_m] * 2)
        psi = np.arctan2(T[kf, 1, 0], T[kf, 0, 0])
        for k in range(1, len(kf) - 1):
            base.add(f_curvature.curvature_factor(keys[k - 1], keys[k], keys[k + 1], T[kf[k - 1:k + 2], :3, 3],
                                                  float(psi[k]), noise))
    rows = np.flatnonzero(np.isfinite(ctrl).all(axis=1))
    near = nearest_index(kf, rows)

    def graph(kernel: str):
        g = gtsam.NonlinearFactorGraph(base)
        for r, k in zip(rows, near):
            # the control point seen from the keyframe: shifted by the path's motion from it to r
            offset = np.linalg.solve(T[kf[k]], np.append(np.append(p[r], 0.0), 1.0))[:3]
            g.add(f_priors.position_prior(keys[k], offset, np.append(ctrl[r], 0.0),
                                  robust(diagonal([cfg.pos_m] * 3), kernel, cfg.kernel_width)))
        return g

    v = levenberg_marquardt(graph("huber"), values, cfg.lm).values
    v = levenberg_marquardt(graph("cauchy"), v, cfg.lm).values
    est = np.stack([v.atPose3(k).matrix() for k in keys])
    G = est @ np.linalg.inv(T[kf])
    Gt = interpolate_poses(kt, G, t, outside="clip")
    return (Gt @ T)[:, :2, 3]

