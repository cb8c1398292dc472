"""X^IC = T_head_camera of Step 2 (supp. 7.2): the camera's mount on the head joint.

Per camera frame ``X_k = (X^WZ H^Z_k)^-1 C~_k``; the K=5 frames where the registered IMU head and
the camera agree best in position are kept, their rotations averaged with the chordal mean
(:func:`~hops_graph.core.geometry.chordal_mean_rotation`) and their translations with the
arithmetic mean.
"""
from __future__ import annotations

import numpy as np

from ..core.geometry import chordal_mean_rotation, invert_pose, make_pose
from ..errors import SolverError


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
    return mean_head_camera(np.asarray(T_world_head, np.float64)[sel],
                            np.asarray(T_world_camera, np.float64)[sel])


def mean_head_camera(T_world_head: np.ndarray, T_world_camera: np.ndarray) -> np.ndarray:
    """Chordal-mean rotation and mean translation of ``(T_world_head_k)^-1 T_world_camera_k``."""
    X = invert_pose(T_world_head) @ T_world_camera
    return make_pose(chordal_mean_rotation(X[:, :3, :3]), X[:, :3, 3].mean(axis=0))


def head_from_camera(T_world_camera: np.ndarray, T_head_camera: np.ndarray) -> np.ndarray:
    """Head joint positions (M,3) in W implied by the camera poses: translation of C~_t (X^IC)^-1."""
    return (T_world_camera @ invert_pose(T_head_camera))[:, :3, 3]

