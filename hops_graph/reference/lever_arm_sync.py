"""The lever-arm time sync of Step 2 (an addition; not in the paper): the camera-IMU time offset
refined jointly with the camera's lever arm on the head (see :func:`sync_time_offset_and_lever_arm`).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..core.geometry import interpolate_poses
from ..errors import SolverError

log = logging.getLogger(__name__)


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
        T_q = interpolate_poses(t_body, T_imu_head, tq[use], outside="nan")
        v = np.column_stack([np.interp(tq[use], t_body, vel[:, i]) for i in range(3)])
        A = np.concatenate([v[:, :, None], T_q[:, :3, :3]], axis=2).reshape(-1, 4)
        b = (q_all[use] - T_q[:, :3, 3]).reshape(-1)
        x, std = _trimmed_lstsq(A, b, n)
        e = float(np.clip(x[0], -max_step_s, max_step_s))
        d += e
        lever = x[1:].copy()
        if abs(e) < tol_s:
            break
    log.info("lever-arm time sync: offset %.4f s (from %.4f s, +- %.4f s), lever arm (%.3f, %.3f, "
             "%.3f) m in the head frame, %d frames, %d iterations",
             d, offset_s, std, lever[0], lever[1], lever[2], n, it)
    return LeverArmSync(d, lever, std, n, it)


def _trimmed_lstsq(A: np.ndarray, b: np.ndarray, n: int) -> tuple[np.ndarray, float]:
    """``x = (e, l)`` (4,) of the stacked 3-row blocks ``A x = b`` (A (3n,4), b (3n,)) by linear
    least squares with one 3-sigma trim of the frames (sigma from the median absolute residual),
    and the standard error (s) of ``e`` from the kept rows (inf when singular)."""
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
    return x, std
