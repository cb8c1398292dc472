"""The pure measures of :mod:`hops_graph.evaluation.metrics`, one function each, on arrays (no
capture, no result), so they can be tested on their own. Units: m and rad in, m and rad out
(the report converts to cm, mm and deg)."""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from ..core.capture import Hinge
from ..core.geometry import invert_pose, rotation_angle, transform_points

#: Query points per KD-tree call (bounds the memory of the Chamfer measures).
_CHUNK_POINTS = 400_000


def frame_stride(n_frames: int, max_frames: int, stride: int | None = None) -> int:
    """The stride that evaluates at most ``max_frames`` of ``n_frames`` (or ``stride`` if given)."""
    if stride is not None:
        return int(stride)
    return max(1, math.ceil(n_frames / max_frames))


def position_rmse(p_est: np.ndarray, p_gt: np.ndarray) -> float:
    """RMSE (m) of positions (N,3) against (N,3): the absolute trajectory error, no alignment."""
    return float(np.sqrt(np.mean(np.sum((p_est - p_gt) ** 2, axis=-1))))


def mean_joint_error(x_est: np.ndarray, x_gt: np.ndarray) -> float:
    """Mean over frames and joints of ``||x_est - x_gt||`` (m), for (N,J,3) each."""
    return float(np.mean(np.linalg.norm(x_est - x_gt, axis=-1)))


def one_sided_chamfer(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Per frame, the mean over ``src`` points (F,A,3) of the distance to the nearest ``dst``
    point (F,B,3), brute force (for small sets such as joints); returns (F,) m."""
    out = np.empty(src.shape[0])
    step = max(1, _CHUNK_POINTS // max(1, src.shape[1] * dst.shape[1]))
    for i in range(0, src.shape[0], step):
        d = np.linalg.norm(src[i:i + step, :, None, :] - dst[i:i + step, None, :, :], axis=-1)
        out[i:i + step] = d.min(axis=2).mean(axis=1)
    return out


def object_chamfer(p_object: np.ndarray, T_world_est: np.ndarray, T_world_gt: np.ndarray,
                   tree_object: cKDTree) -> np.ndarray:
    """E_obj per frame (F,) m: the model points ``p_object`` (M,3, object frame) carried by the
    estimated poses (F,4,4), expressed in the true object frame ``inv(T_gt) T_est``, against a
    KD-tree of the true object's points in its own frame (so the tree is built once)."""
    D = invert_pose(T_world_gt) @ T_world_est
    out = np.empty(D.shape[0])
    step = max(1, _CHUNK_POINTS // len(p_object))
    for i in range(0, D.shape[0], step):
        Di = D[i:i + step]
        q = p_object[None] @ np.swapaxes(Di[:, :3, :3], 1, 2) + Di[:, None, :3, 3]
        d, _ = tree_object.query(q.reshape(-1, 3), workers=-1)
        out[i:i + step] = d.reshape(q.shape[:2]).mean(axis=1)
    return out


def pose_error(T_est: np.ndarray, T_gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position error (m) of the frame origin and rotation angle (rad) of R_gt^T R_est, (...)."""
    pos = np.linalg.norm(T_est[..., :3, 3] - T_gt[..., :3, 3], axis=-1)
    rot = rotation_angle(np.swapaxes(T_gt[..., :3, :3], -1, -2) @ T_est[..., :3, :3])
    return pos, rot


def contact_point_in_object(T_world_object: np.ndarray, p_world_hand: np.ndarray) -> np.ndarray:
    """``p_object_contact`` (3,) m: the mean over frames of ``inv(T_world_object) p_world_hand``
    for poses (F,4,4) and hand positions (F,3)."""
    return transform_points(invert_pose(T_world_object), p_world_hand).mean(axis=0)


def contact_gaps(p_world_hand: np.ndarray, T_world_object: np.ndarray,
                 p_object_contact: np.ndarray) -> np.ndarray:
    """``||hand - T_world_object p_object_contact||`` per frame (F,) m."""
    return np.linalg.norm(p_world_hand - transform_points(T_world_object, p_object_contact), axis=-1)


def hinge_violation(T_world_object: np.ndarray, hinge: Hinge) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: distance (m) of the carried hinge point from the hinge axis line, and tilt (rad)
    of the carried axis. The hinge point and axis are fixed in the object frame of the first pose."""
    a = np.asarray(hinge.axis, np.float64)
    a = a / np.linalg.norm(a)
    h = np.asarray(hinge.point, np.float64)
    T0_inv = invert_pose(T_world_object[0])
    v = transform_points(T_world_object, transform_points(T0_inv, h)) - h
    dist = np.linalg.norm(v - (v @ a)[:, None] * a, axis=-1)
    a_t = T_world_object[:, :3, :3] @ (T0_inv[:3, :3] @ a)
    tilt = np.arccos(np.clip(a_t @ a, -1.0, 1.0))
    return dist, tilt


def drag_violation(T_world_object: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: height change (m, signed) of the object origin against the first frame, and the
    roll/pitch change (rad): the tilt of world z by R_t R_0^T (zero for a pure yaw)."""
    dz = T_world_object[:, 2, 3] - T_world_object[0, 2, 3]
    c = T_world_object[:, 2, :3] @ T_world_object[0, 2, :3]  # (R_t R_0^T)[2, 2]
    return dz, np.arccos(np.clip(c, -1.0, 1.0))


def static_violation(T_world_object: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame: translation (m) and rotation (rad) change against the first frame."""
    return pose_error(T_world_object, T_world_object[:1])


def mean_jerk(p: np.ndarray, dt: float) -> float:
    """Mean over frames of ``||third difference of p / dt^3||`` (m/s^3) for positions (N,3), N>=4."""
    return float(np.mean(np.linalg.norm(np.diff(p, n=3, axis=0), axis=-1)) / dt ** 3)
