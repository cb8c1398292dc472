"""Small rigid-body helpers on 4x4 homogeneous poses, vectorized over leading axes.

Conventions (see ``docs/format.md``): ``T_a_b`` maps points from frame b into frame a,
``x_a = T_a_b @ x_b``. Rotations go through :mod:`scipy.spatial.transform`.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def make_pose(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Stack rotations (...,3,3) and translations (...,3) into poses (...,4,4)."""
    R = np.asarray(R, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    shape = np.broadcast_shapes(R.shape[:-2], t.shape[:-1])
    T = np.zeros(shape + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def invert_pose(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid poses (...,4,4), using R^T rather than a general inverse."""
    T = np.asarray(T, dtype=np.float64)
    R = T[..., :3, :3]
    Rt = np.swapaxes(R, -1, -2)
    t = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    return make_pose(Rt, t)


def transform_points(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Apply poses (...,4,4) to points (...,3) with broadcasting."""
    T = np.asarray(T)
    return np.einsum("...ij,...j->...i", T[..., :3, :3], p) + T[..., :3, 3]


def rotvec_to_matrix(rv: np.ndarray) -> np.ndarray:
    """Axis-angle (...,3) to rotation matrices (...,3,3)."""
    rv = np.asarray(rv, dtype=np.float64)
    flat = rv.reshape(-1, 3)
    return Rotation.from_rotvec(flat).as_matrix().reshape(rv.shape[:-1] + (3, 3))


def matrix_to_rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation matrices (...,3,3) to axis-angle (...,3)."""
    R = np.asarray(R, dtype=np.float64)
    flat = R.reshape(-1, 3, 3)
    return Rotation.from_matrix(flat).as_rotvec().reshape(R.shape[:-2] + (3,))


def rot_z(yaw: np.ndarray | float) -> np.ndarray:
    """Rotation(s) about +z by ``yaw`` radians, shape (...,3,3)."""
    yaw = np.asarray(yaw, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros(yaw.shape + (3, 3))
    R[..., 0, 0] = c
    R[..., 0, 1] = -s
    R[..., 1, 0] = s
    R[..., 1, 1] = c
    R[..., 2, 2] = 1.0
    return R


def yaw_of(R: np.ndarray) -> np.ndarray:
    """Heading (rotation about z) of rotations (...,3,3): the angle of the rotated x axis in XY."""
    R = np.asarray(R)
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Angle in radians of rotations (...,3,3), robust near 0 and pi."""
    R = np.asarray(R)
    tr = np.trace(R, axis1=-2, axis2=-1)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def relative_angle(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angles (P,) rad of ``Ra^T Rb`` for rotation stacks (P,3,3), without forming the product."""
    c = (np.einsum("pij,pij->p", Ra, Rb) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


def pose_to_tum(t: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Rows ``timestamp tx ty tz qx qy qz qw`` (K,8) for poses (K,4,4); NaN poses are dropped."""
    T = np.asarray(T, dtype=np.float64)
    ok = np.isfinite(T).all(axis=(1, 2))
    q = Rotation.from_matrix(T[ok, :3, :3]).as_quat()  # x, y, z, w
    return np.column_stack([np.asarray(t)[ok], T[ok, :3, 3], q])


def tum_to_pose(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`pose_to_tum`: (K,8) rows to times (K,) and poses (K,4,4)."""
    rows = np.asarray(rows, dtype=np.float64)
    R = Rotation.from_quat(rows[:, 4:8]).as_matrix()
    return rows[:, 0].copy(), make_pose(R, rows[:, 1:4])


def interpolate_poses(t: np.ndarray, T: np.ndarray, tq: np.ndarray, outside: str = "nan") -> np.ndarray:
    """Poses (N,4,4) sampled at times ``t`` resampled at ``tq``: positions linearly, rotations by
    slerp. Query times outside ``[t[0], t[-1]]`` give NaN poses (``outside="nan"``) or the end
    poses (``outside="clip"``)."""
    from scipy.spatial.transform import Slerp

    t = np.asarray(t, np.float64)
    tq = np.asarray(tq, np.float64)
    if outside == "clip":
        tq, inside = np.clip(tq, t[0], t[-1]), np.ones(len(tq), bool)
    elif outside == "nan":
        inside = (tq >= t[0]) & (tq <= t[-1])
    else:
        raise ValueError(f"outside must be 'nan' or 'clip', got {outside!r}")
    out = np.full((len(tq), 4, 4), np.nan)
    if not inside.any():
        return out
    q = tq[inside]
    p = np.column_stack([np.interp(q, t, T[:, i, 3]) for i in range(3)])
    if len(t) == 1:
        R = np.broadcast_to(T[0, :3, :3], (len(q), 3, 3))
    else:
        R = Slerp(t, Rotation.from_matrix(T[:, :3, :3]))(q).as_matrix()
    out[inside] = make_pose(R, p)
    return out


def sample_triangles(tri: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points (n,3) uniformly on triangles (F,3,3), area-weighted, drawn from ``rng``."""
    if n <= 0:
        return np.zeros((0, 3))
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    which = rng.choice(len(tri), size=n, p=area / area.sum())
    u, v = rng.random((2, n))
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    t = tri[which]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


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


def nearest_index(grid: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Index (...) of the sample of the sorted ``grid`` (N,) nearest to each query ``q`` (...);
    a query half-way between two samples takes the later one."""
    k = np.clip(np.searchsorted(grid, q), 0, len(grid) - 1)
    prev = np.clip(k - 1, 0, len(grid) - 1)
    return np.where(np.abs(grid[prev] - q) < np.abs(grid[k] - q), prev, k)
