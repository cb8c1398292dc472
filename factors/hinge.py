"""Hinge family: a hinged object's pose is a rotation about the hinge axis of its resting pose.

Keys: the resting pose ``S`` before the interaction and the pose ``O`` at a contact keyframe
(both Pose3, W). The hinge, a point ``p_h`` on the axis and its unit direction ``a`` in W, is
known from the scene. ``O S^-1`` must fix the hinge point and the axis:

    r = [R_O u + p_O - p_h,  R_O b - a],   u = R_S^T (p_h - p_S),  b = R_S^T a

(m, and the dimensionless change of the axis direction; 6 rows of rank 5).
"""
from __future__ import annotations

import numpy as np

from ._custom import custom_factor
from ._lie import skew


def hinge_residual(S, O, p_h: np.ndarray, a: np.ndarray, *, jac: bool = True):
    """Residual (6,) and Jacobians w.r.t. S (6x6) and O (6x6) (None when ``jac`` is false). S, O:
    gtsam.Pose3; ``p_h`` (3,) a point on the axis (m, W), ``a`` (3,) its unit direction."""
    R_S, p_S = S.rotation().matrix(), np.asarray(S.translation())
    R_O, p_O = O.rotation().matrix(), np.asarray(O.translation())
    u = R_S.T @ (p_h - p_S)
    b = R_S.T @ a
    r = np.concatenate([R_O @ u + p_O - p_h, R_O @ b - a])
    if not jac:
        return r, None
    J_S = np.zeros((6, 6))
    J_S[:3, :3] = R_O @ skew(u)
    J_S[:3, 3:] = -R_O
    J_S[3:, :3] = R_O @ skew(b)
    J_O = np.zeros((6, 6))
    J_O[:3, :3] = -R_O @ skew(u)
    J_O[:3, 3:] = R_O
    J_O[3:, :3] = -R_O @ skew(b)
    return r, [J_S, J_O]


def hinge_factor(key_rest: int, key_object: int, point: np.ndarray, axis: np.ndarray, noise):
    p_h = np.asarray(point, np.float64).copy()
    a = np.asarray(axis, np.float64)
    a = a / np.linalg.norm(a)

    def residual(S, O, *, jac=True):
        return hinge_residual(S, O, p_h, a, jac=jac)

    return custom_factor(noise, [key_rest, key_object], ("pose", "pose"), residual)
