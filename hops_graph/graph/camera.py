"""The camera family of a problem: one factor per gated localization, at a given time offset.

The camera's localizations are not part of :func:`hops_graph.graph.problem.build_problem`'s
factors: they depend on the camera-IMU time offset (a variable), so the batch solver attaches them
at its current estimate between stages and the window as its clock reaches them. Each attaches to
the nearest keyframe by ``D0`` (the IMU head's motion from the keyframe to the localization's body
time) and ``xi`` (the head's body twist there, for the offset's Jacobian), see
:mod:`factors.camera`.
"""
from __future__ import annotations

import numpy as np

from factors import camera as f_camera
from factors.noise import diagonal, pose_sigmas, robust

from ..core.geometry import interpolate_poses, nearest_index
from .problem import DEG, Factor, Problem


def body_twist(t: np.ndarray, T: np.ndarray, tq: np.ndarray) -> np.ndarray:
    """Body twists (M,6) (rad/s, m/s; rotation first) of the pose track T(t) at times tq, by a
    central difference of one body frame."""
    import gtsam

    h = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    lo = interpolate_poses(t, T, tq - 0.5 * h, outside="clip")
    hi = interpolate_poses(t, T, tq + 0.5 * h, outside="clip")
    dt = np.clip(tq + 0.5 * h, t[0], t[-1]) - np.clip(tq - 0.5 * h, t[0], t[-1])
    out = np.zeros((len(tq), 6))
    for i in range(len(tq)):
        if dt[i] > 0:
            out[i] = gtsam.Pose3.Logmap(gtsam.Pose3(lo[i]).between(gtsam.Pose3(hi[i]))) / dt[i]
    return out


def gated_inside(p: Problem, tau0: float, frames: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The camera frames (indices) that pass the gate and fall inside the body's time span at the
    time offset ``tau0`` (only among ``frames`` if given), and their body times (s)."""
    cam, t = p.capture.camera, p.capture.body.t
    gated = cam.gated(p.cfg.camera.gate)
    if frames is not None:
        sel = np.zeros(len(gated), bool)
        sel[np.asarray(frames, np.int64)] = True
        gated &= sel
    ok = np.flatnonzero(gated)
    tb = cam.t[ok] + tau0
    inside = (tb >= t[0]) & (tb <= t[-1])
    return ok[inside], tb[inside]


def camera_factors(p: Problem, tau0: float, kernel: str, per_keyframe: int | None = None,
                   frames: np.ndarray | None = None) -> list[Factor]:
    """One camera factor per gated localization inside the body's time span, attached to the
    nearest keyframe at the time offset ``tau0``; at most ``per_keyframe`` per keyframe (the most
    confident; default ``camera.max_per_keyframe``, 0 = all); only the camera ``frames`` given
    (indices), if any. Each factor's ``frame`` is its camera frame."""
    cap, cc = p.capture, p.cfg.camera
    limit = cc.max_per_keyframe if per_keyframe is None else per_keyframe
    cam = cap.camera
    t = cap.body.t
    ok, tb = gated_inside(p, tau0, frames)
    if len(ok) == 0:
        return []
    k = nearest_index(p.kt, tb)
    if limit > 0:
        keep = np.zeros(len(ok), bool)
        conf = cam.confidence[ok]
        for kk in np.unique(k):
            idx = np.flatnonzero(k == kk)
            keep[idx[np.argsort(-conf[idx], kind="stable")[:limit]]] = True
        ok, tb, k = ok[keep], tb[keep], k[keep]
    # only the body frames around the queries (a stream asks for a few at a time)
    a = max(0, int(np.searchsorted(t, tb.min())) - 3)
    b = min(len(t), int(np.searchsorted(t, tb.max())) + 3)
    T_head_t = interpolate_poses(t[a:b], p.Tz_head[a:b], tb, outside="clip")
    D0 = np.linalg.solve(p.Tz_head[p.kf[k]], T_head_t)
    xi = body_twist(t[a:b], p.Tz_head[a:b], tb)
    base = pose_sigmas(cc.rot_deg * DEG, cc.pos_m)
    out = []
    for m, j in enumerate(ok):
        scale = 1.0 / max(float(cam.confidence[j]), 1e-3) if cc.scale_with_confidence else 1.0
        noise = robust(diagonal(base * scale), kernel, cc.kernel_width)
        out.append(Factor("camera", f_camera.camera_factor(int(p.head_keys[k[m]]), p.key_head_camera, p.key_offset,
                                                            cam.T_world_camera[j], D0[m], xi[m], tau0, noise),
                          float(p.kt[k[m]]), base * scale, int(j)))
    return out
