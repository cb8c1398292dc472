"""Small SO(3)/SE(3) helpers shared by the factor modules (numpy, 3x3 and 3-vectors).

Conventions (GTSAM's): a Pose3 is perturbed on the right, ``T' = T Exp([w, v])``, so to first
order ``R' = R (I + [w]x)`` and ``p' = p + R v``; Jacobians of every factor are taken with
respect to these local coordinates, rotation first.
"""
from __future__ import annotations

import numpy as np


def skew(w: np.ndarray) -> np.ndarray:
    """[w]x, so that ``skew(a) @ b == cross(a, b)``."""
    x, y, z = float(w[0]), float(w[1]), float(w[2])
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def so3_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector of R (angle in [0, pi])."""
    c = np.clip((np.trace(R) - 1.0) * 0.5, -1.0, 1.0)
    th = float(np.arccos(c))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-7:
        return 0.5 * w
    if th > np.pi - 1e-5:  # near pi: from the symmetric part
        B = 0.5 * (R + np.eye(3))
        k = int(np.argmax(np.diag(B)))
        axis = B[:, k] / np.sqrt(max(B[k, k], 1e-300))
        axis = axis if axis @ w >= 0 else -axis
        return th * axis / np.linalg.norm(axis)
    return th / (2.0 * np.sin(th)) * w


def so3_exp(w: np.ndarray) -> np.ndarray:
    th = float(np.linalg.norm(w))
    K = skew(w)
    if th < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + np.sin(th) / th * K + (1.0 - np.cos(th)) / th ** 2 * K @ K


def so3_jr_inv(phi: np.ndarray) -> np.ndarray:
    """Inverse right Jacobian of SO(3) at phi: ``Log(Exp(phi) Exp(d)) ~ phi + jr_inv(phi) d``."""
    x, y, z = float(phi[0]), float(phi[1]), float(phi[2])
    th2 = x * x + y * y + z * z
    if th2 < 1e-12:
        c = 1.0 / 12.0
    else:
        th = th2 ** 0.5
        c = 1.0 / th2 - (1.0 + np.cos(th)) / (2.0 * th * np.sin(th))
    # I + K/2 + c K^2, K = [phi]x, K^2 = phi phi^T - th2 I
    return np.array([[1.0 + c * (x * x - th2), -0.5 * z + c * x * y, 0.5 * y + c * x * z],
                     [0.5 * z + c * x * y, 1.0 + c * (y * y - th2), -0.5 * x + c * y * z],
                     [-0.5 * y + c * x * z, 0.5 * x + c * y * z, 1.0 + c * (z * z - th2)]])


def yaw_and_gradient(R: np.ndarray) -> tuple[float, np.ndarray]:
    """Heading psi = atan2(R[1,0], R[0,0]) of R's x axis, and d psi / d w for ``R Exp(w)``."""
    a, b = R[0, 0], R[1, 0]
    da = np.array([0.0, -R[0, 2], R[0, 1]])
    db = np.array([0.0, -R[1, 2], R[1, 1]])
    n = a * a + b * b
    return float(np.arctan2(b, a)), (a * db - b * da) / max(n, 1e-300)


def rot2(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


def pose_parts(pose) -> tuple[np.ndarray, np.ndarray]:
    """(R, p) of a gtsam.Pose3."""
    return pose.rotation().matrix(), np.asarray(pose.translation())
